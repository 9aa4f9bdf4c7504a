"""arm drivers."""
