"""Fixtures of the service tests (the harness lives in service_harness.py, a unique module name)."""

from service_harness import service  # noqa: F401  (the session fixture: API + worker on two backends)
