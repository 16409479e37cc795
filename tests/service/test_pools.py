"""Pools and SQLite settings: the database pool is larger than the route concurrency, SQLite runs in WAL.

The load figures (50 clients, both deployments) are in bench/bench_load.py;
these pin down the configuration that makes them hold.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from sqlalchemy import text

from inproc import app_client
from railcorr_api import db
from service_harness import SMALL_MODAL


def test_db_pool_is_larger_than_route_concurrency_and_nothing_waits(tmp_path):
    with app_client(tmp_path, route_threads=6, pool_timeout_s=1.0) as c:
        import anyio

        engine = db.engine_for(c.settings.effective_database_url)
        assert engine.pool.size() >= 6 + 8  # every route thread + the background readers
        assert anyio.to_thread.current_default_thread_limiter  # the limiter is set at start-up (lifespan)
        ids = [c.post("/api/runs", json={"spec": {**SMALL_MODAL, "fmax_hz": 1000 + i}}).json()["id"] for i in range(8)]

        def hit(i: int) -> int:
            if i % 4 == 0:
                return c.post("/api/runs", json={"spec": SMALL_MODAL, "fresh": True}).status_code
            return c.get(f"/api/runs/{ids[i % len(ids)]}").status_code

        # Far more requests at once than route threads: they queue for a thread,
        # never for a connection (a pool timeout would answer 503).
        with ThreadPoolExecutor(24) as pool:
            codes = list(pool.map(hit, range(120)))
        assert set(codes) <= {200, 202}, sorted(set(codes))


def test_sqlite_runs_in_wal_with_a_busy_timeout(tmp_path):
    url = f"sqlite:///{tmp_path / 'w.db'}"
    db.migrate(url)
    with db.session_scope(url, read_only=True) as s:
        assert s.execute(text("PRAGMA journal_mode")).scalar().lower() == "wal"
        assert int(s.execute(text("PRAGMA busy_timeout")).scalar()) >= 10_000
    db.dispose(url)


def test_sqlite_writers_do_not_fail_with_database_is_locked(tmp_path):
    """Read-then-write transactions from many threads at once (the old "database is locked")."""
    from railcorr_api.models import Team

    url = f"sqlite:///{tmp_path / 'l.db'}"
    db.migrate(url)
    with db.session_scope(url) as s:
        s.add(Team(name="t"))

    def bump(i: int) -> None:
        with db.session_scope(url) as s:
            team = s.query(Team).filter_by(name="t").one()  # read first ...
            team.name = "t"  # ... then write in the same transaction
            s.add(Team(name=f"t{i}"))

    with ThreadPoolExecutor(16) as pool:
        list(pool.map(bump, range(80)))
    with db.session_scope(url, read_only=True) as s:
        assert s.query(Team).count() == 81
    db.dispose(url)
