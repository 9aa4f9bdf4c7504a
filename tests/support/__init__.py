"""Helpers the tests, benchmarks and scripts share: free ports, the headless browser's
settings, the throwaway PostgreSQL server (postgres.py) and the database back ends the tests run
on (database.py). Nothing here is a fixture; conftest files build their fixtures from these."""
