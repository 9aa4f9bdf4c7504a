"""atconsole operator_ui package."""
