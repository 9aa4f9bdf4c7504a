"""Test support shared by the test packages: the throwaway PostgreSQL server
(postgres.py) and the database back ends the tests run on (database.py)."""
