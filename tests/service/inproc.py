"""In-process app for fast tests: the real FastAPI app on a temporary SQLite archive, no worker.

``sent`` records every (run_id, attempt) the app hands to the broker;
``broker_down`` makes the next sends raise as a dead broker would.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

from fastapi.testclient import TestClient

from railcorr_api import db
from railcorr_api.api import create_app
from railcorr_api.security import create_token
from railcorr_api.settings import Settings


class Broker:
    def __init__(self):
        self.sent: list[tuple[str, int]] = []
        self.down = False

    def __call__(self, run_id: str, attempt: int) -> None:
        if self.down:
            raise ConnectionRefusedError("broker down (test)")
        self.sent.append((run_id, attempt))


@contextmanager
def app_client(tmp_path: Path, **overrides):
    settings = Settings(data_dir=tmp_path, reaper_in_api=False, **overrides)
    broker = Broker()
    app = create_app(settings, enqueue=broker)
    with TestClient(app) as client:
        with db.session_scope(settings.effective_database_url) as s:
            token = create_token(s, "team-a", "alice")
        client.headers["Authorization"] = f"Bearer {token}"
        client.token, client.broker, client.settings, client.app_ = token, broker, settings, app
        yield client
    db.dispose(settings.effective_database_url)
