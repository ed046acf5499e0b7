"""Plumbing every service shares: typed HTTP clients, the in-process transport, FastAPI error handling and
limits, and the Celery queue settings. Imports no service."""
