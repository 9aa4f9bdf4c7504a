"""Deployment settings, origins, exposure, logging and the process guard."""
