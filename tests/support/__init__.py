"""Helpers the tests, benchmarks and scripts share: free ports, the headless browser's
settings. Nothing here is a fixture; conftest files build their fixtures from these."""
