"""API and queue benchmark: latency of listing 1,000 runs and of fetching an FRF, and jobs per minute.

For each deployment (embedded: SQLite + filesystem transport; team:
PostgreSQL + Redis when they run on 127.0.0.1) this script

1. creates a fresh archive, fills it with 1,000 queued runs (inserted through
   the service layer, as the API would) and one real simulated hammer test
   (computed by a worker) whose ``frf`` item is fetched;
2. starts the API (uvicorn, one process) and measures, over repeated
   requests from one client, p50/p95 latency of ``GET /api/runs`` (a page of
   50, and all 1,000 as two pages of 500) and of the FRF item as JSON and
   ``.npy``;
3. pushes ``JOBS`` small modal studies (``fresh``: no cache) through one
   worker and reports jobs per minute from the first submission to the last
   success.

Baselines measured in the same run:

* request latency: ``GET /api/health`` (no database work) over the same
  client and connection; every latency is also given as p50 / health p50,
  so the figure is the cost of the work behind the endpoint in units of the
  bare HTTP round trip (comparable across machines);
* queue: the same ``JOBS`` studies run in-process, back to back, with
  :func:`railcorr.studies.run_study` in one warm Python process (no HTTP, no
  broker, no archive); ``queue_overhead_ratio`` = queue elapsed time /
  in-process elapsed time (1 would be a free queue). The queue figure
  includes the submissions over HTTP, the worker storing results in the
  archive, and the 0.2 s polling granularity of this client;
* machine: the machine baseline of ``bench/_common.py``, for normalised times.

Writes ``bench/results/api.json``. Run: ``.venv/bin/python bench/bench_api.py``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Report, ratio, run_child  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
RUNS = 1000
REPEATS = 60
JOBS = 20
SMALL_MODAL = {"kind": "modal", "model": {"preset": "paper-rig", "constraint": 3, "element_length_m": 0.02}, "fmax_hz": 2000}
HAMMER = {"kind": "hammer", "model": {"preset": "paper-rig", "constraint": 3, "element_length_m": 0.01},
          "direction": "x", "fmax_hz": 5000, "impact_count": 5, "sample_rate_hz": 25600, "record_duration_s": 0.32}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def percentiles(samples_s: list[float]) -> dict[str, float]:
    ordered = sorted(samples_s)
    def pick(q: float) -> float:
        return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]
    return {"p50_ms": round(1000 * pick(0.50), 2), "p95_ms": round(1000 * pick(0.95), 2),
            "mean_ms": round(1000 * statistics.fmean(ordered), 2), "requests": len(ordered)}


def timed(fn, repeats: int = REPEATS) -> dict[str, float]:
    fn()  # warm-up (connection, caches)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return percentiles(samples)


def wait(predicate, timeout_s: float, what: str):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise TimeoutError(what)


class Deployment:
    """One throw-away deployment of the service for a benchmark: data folder, environment, token.

    ``procs`` are the processes :meth:`start` starts (each in its own session);
    :func:`deployment` stops them, drops the PostgreSQL database and the Redis
    database it used, and removes the data folder.
    """

    def __init__(self, tmp: Path, env: dict[str, str], token: str):
        self.tmp, self.env, self.token = tmp, env, token
        self.procs: list[subprocess.Popen] = []

    def start(self, log_name: str) -> str:
        """Start the API (uvicorn, on a free port) and one Celery worker; returns the base URL."""
        port = free_port()
        log = open(self.tmp / log_name, "ab")
        self.procs.append(subprocess.Popen([str(BIN / "uvicorn"), "railcorr_api.api:app", "--port", str(port),
                                            "--log-level", "warning"], env=self.env, stdout=log, stderr=log,
                                           start_new_session=True))
        self.procs.append(subprocess.Popen([sys.executable, "-m", "celery", "-A", "railcorr_worker.app", "worker",
                                            "--pool=prefork", "--concurrency=1", "-Q", self.env["RAILCORR_QUEUE_NAME"],
                                            "--loglevel=WARNING"], env=self.env, stdout=log, stderr=log,
                                           start_new_session=True))
        return f"http://127.0.0.1:{port}"


@contextlib.contextmanager
def deployment(backend: str, prefix: str, redis_db: int):
    """A fresh SQLite + filesystem (``backend="sqlite"``) or PostgreSQL + Redis deployment."""
    tmp = Path(tempfile.mkdtemp(prefix=f"railcorr-{prefix}-{backend}-"))
    env = dict(os.environ, RAILCORR_DATA_DIR=str(tmp), RAILCORR_QUEUE_NAME=f"{prefix}-{uuid.uuid4().hex[:6]}",
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               NUMBA_CACHE_DIR=os.environ.get("NUMBA_CACHE_DIR", str(ROOT / ".cache" / "numba")))
    name = None
    if backend == "postgres":
        import psycopg

        name = f"railcorr_{prefix}_{uuid.uuid4().hex[:8]}"
        with psycopg.connect("host=127.0.0.1 user=postgres dbname=postgres", autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        env["RAILCORR_DATABASE_URL"] = f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
        env["RAILCORR_BROKER_URL"] = f"redis://127.0.0.1:6379/{redis_db}"
    else:
        env.pop("RAILCORR_DATABASE_URL", None)
        env.pop("RAILCORR_BROKER_URL", None)
    d = None
    try:
        token = subprocess.run([str(BIN / "railcorr"), "admin", "create-token", "--team", "bench", *(
            ["--database-url", env["RAILCORR_DATABASE_URL"]] if name else ["--data-dir", str(tmp)])],
            env=env, check=True, capture_output=True, text=True).stdout.strip()
        d = Deployment(tmp, env, token)
        yield d
    finally:
        for p in (d.procs if d else []):
            try:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(15)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(p.pid, signal.SIGKILL)
        if name:
            import psycopg
            import redis

            with psycopg.connect("host=127.0.0.1 user=postgres dbname=postgres", autocommit=True) as conn:
                conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
            redis.Redis(host="127.0.0.1", port=6379, db=redis_db).flushdb()
        shutil.rmtree(tmp, ignore_errors=True)


def bench(backend: str) -> dict:
    with deployment(backend, "bench", 14) as d:
        env, token = d.env, d.token
        fill = subprocess.run([sys.executable, "-c", FILL, str(RUNS)], env=env, check=True, capture_output=True, text=True)
        fill_s = float(fill.stdout.strip())
        base = d.start("bench.log")
        c = httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"}, timeout=120)
        wait(lambda: _ok(c), 60, "API")
        hammer = c.post("/api/runs", json={"spec": HAMMER, "fresh": True}).json()["id"]
        wait(lambda: c.get(f"/api/runs/{hammer}").json()["status"] in ("succeeded", "failed"), 600, "hammer run")
        results = {r["name"]: r for r in c.get(f"/api/runs/{hammer}/results").json()}
        frf = results["frf"]
        assert c.get("/api/runs", params={"limit": 1}).json()["total"] >= RUNS

        health = timed(lambda: c.get("/api/health").raise_for_status())
        out = {
            "health": health,
            "backend": "SQLite + filesystem transport" if backend == "sqlite" else "PostgreSQL + Redis",
            "runs_in_archive": RUNS + 1,
            "insert_1000_runs_s": round(fill_s, 3),
            "list_runs_page_of_50": timed(lambda: c.get("/api/runs").raise_for_status()),
            "list_1000_runs_in_2_pages_of_500": timed(lambda: [c.get("/api/runs", params={"limit": 500, "offset": o})
                                                              .raise_for_status() for o in (0, 500)], 20),
            "list_runs_filtered_by_param": timed(lambda: c.get("/api/runs", params={"param": "model.constraint=3"})
                                                 .raise_for_status()),
            "frf_item": {"arrays": frf["arrays"]},
            "get_frf_json": timed(lambda: c.get(f"/api/runs/{hammer}/results/frf").raise_for_status()),
            "get_frf_npy": timed(lambda: c.get(f"/api/runs/{hammer}/results/frf",
                                               params={"format": "npy", "array": "receptance_m_per_n"}).raise_for_status()),
            "get_run": timed(lambda: c.get(f"/api/runs/{hammer}").raise_for_status()),
        }
        # Latency in units of the bare round trip (p50 over p50 of /api/health).
        out["latency_ratio_to_health_p50"] = {
            key: ratio(out[key]["p50_ms"], health["p50_ms"], 2)
            for key in ("list_runs_page_of_50", "list_1000_runs_in_2_pages_of_500", "list_runs_filtered_by_param",
                        "get_frf_json", "get_frf_npy", "get_run")
        }
        started = time.perf_counter()
        ids = [c.post("/api/runs", json={"spec": SMALL_MODAL, "fresh": True}).json()["id"] for _ in range(JOBS)]
        def all_done():
            states = [r["status"] for r in c.get("/api/runs", params={"status": "succeeded,failed,cancelled",
                                                                       "limit": 500}).json()["items"] if r["id"] in ids]
            return len(states) == JOBS and states
        states = wait(all_done, 900, "queue jobs")
        elapsed = time.perf_counter() - started
        out["queue"] = {"jobs": JOBS, "workers": 1, "study": SMALL_MODAL, "succeeded": states.count("succeeded"),
                        "elapsed_s": round(elapsed, 2), "jobs_per_minute": round(60.0 * JOBS / elapsed, 1)}
        return out


# The queue's baseline: the same studies in one warm process, back to back.
IN_PROCESS = r"""
import json, sys, time
from railcorr.schema import parse_study
from railcorr.studies import run_study
spec, jobs = json.loads(sys.argv[1]), int(sys.argv[2])
run_study(parse_study(spec))  # warm-up, untimed
t0 = time.perf_counter()
for _ in range(jobs):
    run_study(parse_study(spec))
elapsed = time.perf_counter() - t0
print(json.dumps({"jobs": jobs, "elapsed_s": round(elapsed, 3), "jobs_per_minute": round(60.0 * jobs / elapsed, 1)}))
"""


def _ok(c: httpx.Client) -> bool:
    try:
        return c.get("/api/health").json()["status"] == "ok"
    except (httpx.HTTPError, ValueError, KeyError):
        return False


# Inserts the runs through the service layer in one process (the API path
# minus HTTP): varied constraints and tags so that filters have work to do.
FILL = r"""
import sys, time
from railcorr.schema import parse_study
from railcorr_api import db, service
from railcorr_api.models import Team
from railcorr_api.settings import get_settings
from sqlalchemy import select
n = int(sys.argv[1]); url = get_settings().effective_database_url
t0 = time.perf_counter()
with db.session_scope(url) as s:
    team = s.scalar(select(Team).where(Team.name == "bench"))
    for i in range(n):
        study = parse_study({"kind": "modal", "model": {"preset": "paper-rig", "constraint": 1 + i % 5}, "fmax_hz": 1000 + i})
        run, _ = service.create_run(s, team.id, study, tags=[f"batch-{i % 10}"], notes=f"bench run {i}")
        run.status = ("queued", "succeeded", "failed", "cancelled")[i % 4]
print(time.perf_counter() - t0)
"""


def _pg_up() -> bool:
    try:
        import psycopg
        import redis

        psycopg.connect("host=127.0.0.1 user=postgres dbname=postgres", connect_timeout=3).close()
        redis.Redis(host="127.0.0.1", socket_connect_timeout=3).ping()
        return True
    except Exception:
        return False


def main() -> int:
    report = Report("api", "latency of listing 1,000 runs and fetching an FRF; jobs per minute through the queue")
    in_process = run_child(IN_PROCESS, json.dumps(SMALL_MODAL), str(JOBS))
    report.data["in_process"] = {"study": SMALL_MODAL, **in_process}
    print("in-process:", in_process, flush=True)
    failed = "error" in in_process
    backends = [("embedded", "sqlite")] + ([("team", "postgres")] if _pg_up() else [])
    for key, backend in backends:
        out = bench(backend)
        queue = out["queue"]
        queue["in_process_elapsed_s"] = in_process.get("elapsed_s")
        queue["queue_overhead_ratio"] = ratio(queue["elapsed_s"], in_process.get("elapsed_s"), 2)
        queue["normalised_elapsed"] = report.normalised(queue["elapsed_s"])
        failed |= queue["succeeded"] != JOBS
        report.data[key] = out
        print(json.dumps(out, indent=2), flush=True)
    report.data["goal_met"] = not failed
    report.write()
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
