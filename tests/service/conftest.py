"""Fixtures of the service tests (the harness lives in service_harness.py, a unique module name)."""

import pytest

from railcorr_api import db
from service_harness import service  # noqa: F401  (the session fixture: API + worker on two backends)


@pytest.fixture()
def session(tmp_path):
    """A session on a fresh, migrated SQLite archive (in-process service-layer tests)."""
    url = f"sqlite:///{tmp_path / 'archive.db'}"
    db.migrate(url)
    with db.session_scope(url) as s:
        yield s
    db.dispose(url)
