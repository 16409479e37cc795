"""Harness of the service tests: a real service (API + Celery worker in subprocesses) on two backends.

* ``sqlite``: the embedded deployment — ``railcorr serve --no-worker`` on a
  temporary data folder (SQLite + the Celery filesystem transport) and the
  worker started by the same function ``railcorr serve`` uses.
* ``postgres``: the team deployment — a fresh PostgreSQL database on
  127.0.0.1:5432 (dropped afterwards) and Redis on 127.0.0.1:6379 (a
  private db number and queue name), running the very commands of
  ``docker-compose.yml`` (migrate, api, worker).

Timing settings are shortened so that a lost worker is noticed within
seconds (heartbeat 0.5 s, stale after 6 s, reaper every 1 s).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any, Callable

import httpx
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
PG_ADMIN_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/postgres"
REDIS_DB = 13

#: A small real solver study (coarse mesh, low fmax) — seconds on a laptop.
SMALL_MODAL = {"kind": "modal", "model": {"preset": "paper-rig", "constraint": 3, "element_length_m": 0.02}, "fmax_hz": 2000}
#: A small simulated hammer test (one impact, 0.1 s records at 8 kHz).
SMALL_HAMMER = {"kind": "hammer", "model": {"preset": "paper-rig", "constraint": 3, "element_length_m": 0.02},
                "direction": "z", "fmax_hz": 2000, "impact_count": 1, "sample_rate_hz": 8000, "record_duration_s": 0.1}
#: A short wheel run over a small track (8 spans, 0.3 m rolled).
SMALL_VEHICLE_TRACK = {"kind": "vehicle_track", "model": {"preset": "paper-track", "span_count": 8,
                       "longitudinal": "degraded"}, "run_length_m": 0.3, "mode_fmax_hz": 2000.0}
#: The same with an odd fmax_hz: the test runner (service_runners.py) waits RAILCORR_TEST_WAIT_S first.
SLOW_MODAL = {**SMALL_MODAL, "fmax_hz": 2001}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate: Callable[[], Any], timeout_s: float, what: str, every_s: float = 0.2) -> Any:
    """Poll until ``predicate()`` is truthy; fail the test after ``timeout_s`` seconds."""
    end = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < end:
        last = predicate()
        if last:
            return last
        time.sleep(every_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what} (last: {last!r})")


def compose_commands() -> dict[str, list[str]]:
    services = yaml.safe_load((ROOT / "docker-compose.yml").read_text())["services"]
    return {name: list(services[name]["command"]) for name in ("migrate", "api", "worker")}


def _local(cmd: list[str]) -> list[str]:
    """A compose command with its program taken from this virtual environment."""
    return [str(VENV_BIN / cmd[0]), *cmd[1:]]


class Service:
    """A running API and worker, with helpers to drive them over HTTP."""

    def __init__(self, backend: str, env: dict[str, str], logs: Path):
        self.backend, self.env, self.logs = backend, env, logs
        self.port = free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.api: subprocess.Popen | None = None
        self.worker: subprocess.Popen | None = None
        self.token = ""
        self.database_url = env.get("RAILCORR_DATABASE_URL") or f"sqlite:///{Path(env['RAILCORR_DATA_DIR']) / 'railcorr.db'}"

    def _popen(self, cmd: list[str], log: str) -> subprocess.Popen:
        out = open(self.logs / log, "ab")
        return subprocess.Popen(cmd, env=self.env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)

    def start_api(self) -> None:
        if self.backend == "sqlite":
            cmd = [str(VENV_BIN / "railcorr"), "serve", "--no-worker", "--port", str(self.port),
                   "--data-dir", self.env["RAILCORR_DATA_DIR"]]
        else:
            cmd = _local(compose_commands()["api"])
            cmd[cmd.index("--port") + 1] = str(self.port)
            cmd[cmd.index("--host") + 1] = "127.0.0.1"
        self.api = self._popen(cmd, "api.log")
        wait_for(self._healthy, 60, "the API to answer /api/health")

    def _healthy(self) -> bool:
        try:
            # The database answers (the worker starts after the API, so the status
            # itself is 'degraded' until it reports).
            return httpx.get(self.base_url + "/api/health", timeout=2).json().get("database") == "ok"
        except (httpx.HTTPError, ValueError):
            if self.api is not None and self.api.poll() is not None:
                raise AssertionError(f"API exited: {(self.logs / 'api.log').read_text()[-3000:]}")
            return False

    def start_worker(self) -> None:
        if self.backend == "sqlite":
            cmd = [sys.executable, "-m", "celery", "-A", "railcorr_worker.app", "worker", "--pool=prefork",
                   "--concurrency=1", "-Q", self.env["RAILCORR_QUEUE_NAME"], "--loglevel=INFO"]
        else:
            cmd = _local(compose_commands()["worker"])
            cmd[cmd.index("-Q") + 1] = self.env["RAILCORR_QUEUE_NAME"]
        cmd += ["-n", f"test-{uuid.uuid4().hex[:6]}@%h"]
        self.worker = self._popen(cmd, "worker.log")

    def kill_worker(self) -> None:
        """SIGKILL the worker's whole process group (main process and pool child), as a crash would."""
        assert self.worker is not None
        os.killpg(self.worker.pid, signal.SIGKILL)
        self.worker.wait(10)
        self.worker = None

    def stop(self) -> None:
        for proc in (self.worker, self.api):
            if proc is not None and proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(5)
                except ProcessLookupError:
                    pass

    # ---------------------------------------------------------------- http
    def client(self, token: str | None = None) -> httpx.Client:
        return httpx.Client(base_url=self.base_url, headers={"Authorization": f"Bearer {token or self.token}"},
                            timeout=60)

    def new_token(self, team: str) -> str:
        out = subprocess.run([str(VENV_BIN / "railcorr"), "admin", "create-token", "--team", team,
                              "--database-url", self.database_url], env=self.env, capture_output=True, text=True,
                             check=True)
        return out.stdout.strip()

    def run_state(self, run_id: str) -> dict[str, Any]:
        with self.client() as c:
            r = c.get(f"/api/runs/{run_id}")
            r.raise_for_status()
            return r.json()

    def wait_status(self, run_id: str, statuses: tuple[str, ...], timeout_s: float = 180) -> dict[str, Any]:
        def check():
            run = self.run_state(run_id)
            return run if run["status"] in statuses else None

        return wait_for(check, timeout_s, f"run {run_id} to reach {statuses}")

    def count_rows(self, table: str) -> int:
        from sqlalchemy import create_engine, text

        engine = create_engine(self.database_url)
        try:
            with engine.connect() as conn:
                return int(conn.execute(text(f"SELECT count(*) FROM {table}")).scalar())
        finally:
            engine.dispose()


def _base_env(data_dir: Path, queue: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update({
        "RAILCORR_DATA_DIR": str(data_dir),
        "RAILCORR_QUEUE_NAME": queue,
        "RAILCORR_HEARTBEAT_INTERVAL_S": "0.5",
        "RAILCORR_STALE_AFTER_S": "6",
        "RAILCORR_REAP_INTERVAL_S": "1",
        "RAILCORR_MAX_ATTEMPTS": "2",
        "RAILCORR_PROGRESS_INTERVAL_S": "0.2",
        "RAILCORR_RUN_TIME_LIMIT_S": "300",
        "RAILCORR_STUDY_RUNNER": "service_runners:slow_then_real",
        "RAILCORR_TEST_WAIT_S": "6",
        "PYTHONPATH": os.pathsep.join(p for p in (str(ROOT / "tests" / "service"), env.get("PYTHONPATH")) if p),
        "NUMBA_CACHE_DIR": env.get("NUMBA_CACHE_DIR", str(ROOT / ".cache" / "numba")),
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
    })
    for key in ("RAILCORR_DATABASE_URL", "RAILCORR_BROKER_URL"):
        env.pop(key, None)
    return env


def _pg_available() -> bool:
    try:
        import psycopg

        psycopg.connect("host=127.0.0.1 port=5432 user=postgres dbname=postgres", connect_timeout=3).close()
        import redis

        redis.Redis(host="127.0.0.1", port=6379, socket_connect_timeout=3).ping()
        return True
    except Exception:
        return False


def create_pg_database() -> tuple[str, Callable[[], None]]:
    """A fresh PostgreSQL database; returns its URL and a function that drops it."""
    import psycopg

    name = f"railcorr_test_{uuid.uuid4().hex[:10]}"
    with psycopg.connect("host=127.0.0.1 port=5432 user=postgres dbname=postgres", autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')

    def drop() -> None:
        with psycopg.connect("host=127.0.0.1 port=5432 user=postgres dbname=postgres", autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')

    return f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}", drop


@pytest.fixture(scope="session", params=["sqlite", pytest.param("postgres", marks=[pytest.mark.postgres, pytest.mark.redis])])
def service(request) -> Service:
    backend = request.param
    tmp = Path(tempfile.mkdtemp(prefix=f"railcorr-{backend}-"))
    queue = f"railcorr-test-{uuid.uuid4().hex[:8]}"
    env = _base_env(tmp / "data", queue)
    cleanups: list[Callable[[], None]] = []
    if backend == "postgres":
        if not _pg_available():
            pytest.skip("PostgreSQL at 127.0.0.1:5432 or Redis at 127.0.0.1:6379 is not running")
        url, drop = create_pg_database()
        cleanups.append(drop)
        env["RAILCORR_DATABASE_URL"] = url
        env["RAILCORR_BROKER_URL"] = f"redis://127.0.0.1:6379/{REDIS_DB}"
        env["RAILCORR_AUTO_MIGRATE"] = "false"  # as in docker-compose.yml: the migrate step does it
        subprocess.run(_local(compose_commands()["migrate"]), env=env, cwd=ROOT, check=True, capture_output=True)
    svc = Service(backend, env, tmp)
    try:
        svc.start_api()
        if backend == "sqlite":
            svc.token = (Path(env["RAILCORR_DATA_DIR"]) / "token").read_text().strip()
        else:
            svc.token = svc.new_token("team-a")
        svc.start_worker()
        yield svc
    finally:
        svc.stop()
        if backend == "postgres":
            import redis

            redis.Redis(host="127.0.0.1", port=6379, db=REDIS_DB).flushdb()
        for fn in cleanups:
            fn()
        if os.environ.get("RAILCORR_KEEP_TEST_LOGS"):
            print(f"service logs kept in {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
