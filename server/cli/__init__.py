"""The `atconsole` command line: one module per command."""
