"""atconsole mapping package."""
