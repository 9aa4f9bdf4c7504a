"""camera drivers."""
