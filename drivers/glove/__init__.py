"""glove drivers."""
