"""The HTTP edge: the FastAPI app, its middleware, dependencies and routes."""
