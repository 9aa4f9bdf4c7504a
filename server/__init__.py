"""atconsole server package."""
