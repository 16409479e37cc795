"""Celery worker of RailCorr."""
