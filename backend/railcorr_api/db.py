"""Engine, sessions and migrations.

SQLite (embedded) is opened in WAL mode with a busy timeout, because the API
and the worker write the same file from different processes; PostgreSQL
needs nothing special.
"""

from __future__ import annotations

from contextlib import contextmanager
import threading
from pathlib import Path
from typing import Iterator

from sqlalchemy import create_engine, event
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker

PACKAGE_DIR = Path(__file__).resolve().parent


def make_engine(url: str) -> Engine:
    """An engine for ``url`` with the per-dialect settings the service needs."""
    if url.startswith("sqlite"):
        if url.startswith("sqlite:///") and url != "sqlite:///:memory:":
            Path(url[len("sqlite:///") :]).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"timeout": 30, "check_same_thread": False})

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):  # pragma: no cover - trivial
            cur = dbapi_conn.cursor()
            # WAL: readers (the API) do not block the writer (the worker).
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=20)


_ENGINES: dict[str, Engine] = {}
_LOCK = threading.Lock()


def engine_for(url: str) -> Engine:
    """One engine per URL per process."""
    with _LOCK:
        engine = _ENGINES.get(url)
        if engine is None:
            engine = _ENGINES[url] = make_engine(url)
        return engine


def session_factory(url: str) -> sessionmaker[Session]:
    """A session factory bound to the engine of ``url`` (objects stay usable after commit)."""
    return sessionmaker(bind=engine_for(url), expire_on_commit=False)


def dispose(url: str) -> None:
    """Close the pooled connections of ``url`` (e.g. before dropping a test database)."""
    with _LOCK:
        engine = _ENGINES.pop(url, None)
    if engine is not None:
        engine.dispose()


@contextmanager
def session_scope(url: str) -> Iterator[Session]:
    """A session that commits on success and rolls back on error."""
    session = session_factory(url)()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def alembic_config(url: str):
    """The Alembic configuration shipped inside the package, pointed at ``url``."""
    from alembic.config import Config

    cfg = Config(str(PACKAGE_DIR / "alembic.ini"))
    cfg.set_main_option("script_location", str(PACKAGE_DIR / "migrations"))
    # ConfigParser interpolates '%': escape it (URL-encoded passwords contain it).
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def migrate(url: str) -> None:
    """Bring the database at ``url`` to the newest schema (``alembic upgrade head``)."""
    from alembic import command

    command.upgrade(alembic_config(url), "head")


def reset_engines() -> None:
    """Forget every engine (after a fork: the child opens its own connections)."""
    try:
        # dispose(close=False): do not close the parent's sockets from the child.
        for engine in list(_ENGINES.values()):
            engine.dispose(close=False)
    finally:
        _ENGINES.clear()
