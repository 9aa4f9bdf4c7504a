"""hand drivers."""
