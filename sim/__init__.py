"""atconsole sim package."""
