"""Component uploads: the form, staging, preview, mesh probe and parse pool."""
