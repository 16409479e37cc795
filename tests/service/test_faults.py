"""Fault injection against real processes: nothing lost, nothing stuck.

Each scenario runs on the embedded deployment (SQLite + filesystem
transport) and on the team deployment (PostgreSQL + a private Redis), with
the timings of fault_harness.py (lost worker noticed after 3 s). "Lost" = a
submitted run missing from the archive; "stuck" = a run not final within
the stated time. Every run here is a real (small) solver study.
"""

from __future__ import annotations

import random
import re
import subprocess
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from fault_harness import FINAL, elapsed, post_and_forget, start_fault_service
from service_harness import SLOW_MODAL, SMALL_MODAL, VENV_BIN, _base_env, _pg_available, free_port, wait_for

#: Every run of a scenario must be final within this long after the last fault, s
#: (3 s to notice a dead worker, a few s for a worker to boot, 2 s per slow run).
SETTLE_S = 60


@pytest.fixture(scope="module", params=["sqlite", pytest.param("postgres", marks=[pytest.mark.postgres, pytest.mark.redis])])
def fsvc(request):
    if request.param == "postgres" and not _pg_available():
        pytest.skip("PostgreSQL at 127.0.0.1:5432 is not running")
    svc, cleanups = start_fault_service(request.param)
    try:
        yield svc
    finally:
        svc.stop()
        for fn in cleanups:
            fn()


def _spec(i: int, slow: bool = False) -> dict:
    base = SLOW_MODAL if slow else SMALL_MODAL
    return {**base, "model": {**base["model"], "constraint": 1 + i % 3}}


def _submit(svc, spec: dict, tag: str) -> dict:
    with svc.client() as c:
        r = c.post("/api/runs", json={"spec": spec, "fresh": True, "tags": [tag]})
        assert r.status_code == 202, r.text
        return r.json()


def _health(svc) -> dict:
    return httpx.get(svc.base_url + "/api/health", timeout=10).json()


def test_worker_sigkill_repeated_loses_no_run_and_health_says_degraded(fsvc):
    tag = f"wkill-{uuid.uuid4().hex[:6]}"
    for i in range(3):
        _submit(fsvc, _spec(i, slow=True), tag)
    killed: set[tuple[str, int]] = set()
    for kill in range(3):
        # A run running on the live worker (not the attempt the last kill left behind).
        running = wait_for(lambda: [(r["id"], r["attempts"]) for r in fsvc.runs_with_tag(tag)
                                    if r["status"] == "running" and (r["id"], r["attempts"]) not in killed], 60,
                           f"a run to be running before kill {kill + 1}")
        fsvc.kill_worker()
        killed.update(running)
        # No worker alive: health says so within the stale window (3 s) plus a poll.
        health = wait_for(lambda: (h := _health(fsvc))["status"] == "degraded" and h, 15, "health to say degraded")
        assert health["workers"] == 0 and health["database"] == "ok", health
        fsvc.start_worker()
    start = time.monotonic()
    runs = fsvc.wait_all_final(tag, 3, SETTLE_S)
    assert [r["status"] for r in runs] == ["succeeded"] * 3, runs
    assert sum(r["attempts"] for r in runs) >= 3 + 3, [r["attempts"] for r in runs]  # each kill cost one attempt
    print(f"[{fsvc.backend}] worker SIGKILL x3: 3/3 runs succeeded, settled {elapsed(start):.1f} s after the last kill")
    wait_for(lambda: _health(fsvc)["status"] == "ok", 20, "health to be ok again")


def test_api_killed_between_commit_and_send_loses_no_run(fsvc):
    tag = f"akill-{uuid.uuid4().hex[:6]}"
    for i in range(3):
        fsvc.kill_api()
        fsvc.start_api(fault="kill-after-commit")
        # The API commits the run, then SIGKILLs itself before the broker send:
        # the client sees the connection drop.
        assert post_and_forget(fsvc, {"spec": _spec(i), "fresh": True, "tags": [tag]}) is None
        wait_for(fsvc.api_dead, 10, "the API to be dead")
    fsvc.start_api()
    start = time.monotonic()
    runs = fsvc.wait_all_final(tag, 3, SETTLE_S)  # committed, so present; sent by a reaper, so final
    assert [r["status"] for r in runs] == ["succeeded"] * 3, runs
    print(f"[{fsvc.backend}] API SIGKILL between commit and send x3: 3/3 runs succeeded, "
          f"settled {elapsed(start):.1f} s after the restart")


def test_broker_outage_loses_no_run(fsvc):
    if fsvc.backend != "postgres":
        pytest.skip("the filesystem transport has no broker process to kill")
    tag = f"bdown-{uuid.uuid4().hex[:6]}"
    count = 0
    for outage in range(2):
        for i in range(2):  # sent just before the crash: their messages die with Redis
            _submit(fsvc, _spec(count), tag)
            count += 1
        fsvc.kill_redis()
        for i in range(2):  # submitted during the outage: 202 queued (never 'failed')
            accepted = _submit(fsvc, _spec(count), tag)
            count += 1
            assert accepted["status"] == "queued", accepted
        health = _health(fsvc)
        assert health["status"] == "degraded" and health["broker"].startswith("error"), health
        time.sleep(1.0)
        fsvc.start_redis()
    start = time.monotonic()
    runs = fsvc.wait_all_final(tag, count, SETTLE_S)
    assert [r["status"] for r in runs] == ["succeeded"] * count, runs
    print(f"[{fsvc.backend}] broker SIGKILL x2: {count}/{count} runs succeeded, settled {elapsed(start):.1f} s "
          "after the broker came back")


def test_acknowledged_cancel_always_ends_cancelled(fsvc):
    """104 submit-then-cancel with random delays: the cancel lands on queued, running and finishing runs."""
    tag = f"cancel-{uuid.uuid4().hex[:6]}"
    n = 104
    rng = random.Random(1234)
    delays = [rng.uniform(0.0, 0.4) for _ in range(n)]

    def one(i: int) -> tuple[str, dict]:
        with fsvc.client() as c:
            rid = c.post("/api/runs", json={"spec": _spec(i), "fresh": True, "tags": [tag]}).json()["id"]
            time.sleep(delays[i])
            answer = c.post(f"/api/runs/{rid}/cancel")
            assert answer.status_code == 200, answer.text
            return rid, answer.json()

    with ThreadPoolExecutor(4) as pool:
        answers = dict(pool.map(one, range(n)))
    acked = {rid for rid, a in answers.items() if a["status"] == "cancelled" or a["cancel_requested"]}
    # Not acknowledged only when the run had already finished.
    assert all(answers[rid]["status"] in FINAL for rid in answers if rid not in acked)
    runs = {r["id"]: r for r in fsvc.wait_all_final(tag, n, SETTLE_S)}
    wrong = [(rid, runs[rid]["status"]) for rid in acked if runs[rid]["status"] != "cancelled"]
    assert not wrong, wrong
    while_running = sum(1 for rid in acked if answers[rid]["status"] == "running")
    print(f"[{fsvc.backend}] cancel race: {n} runs, {len(acked)} acknowledged ({while_running} while running), "
          f"{n - len(acked)} finished first; every acknowledged one ended cancelled")


def test_serve_restarts_a_killed_embedded_worker(tmp_path):
    """``railcorr serve``: SIGKILL of its worker -> restarted with back-off, and a run submitted after is done."""
    import os
    import signal

    port = free_port()
    env = _base_env(tmp_path / "data", "railcorr")
    env.update({"RAILCORR_STUDY_RUNNER": "railcorr.studies:run_study", "RAILCORR_HEARTBEAT_INTERVAL_S": "0.5",
                "RAILCORR_STALE_AFTER_HEARTBEATS": "6", "RAILCORR_REAP_INTERVAL_S": "0.5"})
    env.pop("RAILCORR_STALE_AFTER_S", None)
    proc = subprocess.Popen([str(VENV_BIN / "railcorr"), "serve", "--port", str(port), "--data-dir",
                             str(tmp_path / "data")], env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: [lines.append(line) for line in proc.stdout], daemon=True)
    reader.start()
    base = f"http://127.0.0.1:{port}"
    pids: list[int] = []
    try:
        def pids_seen() -> list[int]:
            return [int(m.group(1)) for line in list(lines) if (m := re.search(r"worker pid (\d+)", line))
                    and "exited" not in line]

        first = wait_for(lambda: pids_seen()[:1], 60, "the worker pid line")[0]
        pids.append(first)
        wait_for(lambda: _get_json(base + "/api/health").get("workers", 0) >= 1, 60, "the worker to report")
        token = (tmp_path / "data" / "token").read_text().strip()
        h = {"Authorization": f"Bearer {token}"}
        for kill in range(2):
            current = pids_seen()[-1]
            os.killpg(current, signal.SIGKILL)
            new = wait_for(lambda: (p := pids_seen()) and p[-1] != current and p[-1], 30,
                           f"serve to restart the worker (kill {kill + 1})")
            pids.append(new)
        assert any("restarting in 0.5 s" in line for line in lines) and any("restarting in 1 s" in line for line in lines), lines
        run = httpx.post(base + "/api/runs", json={"spec": SMALL_MODAL, "fresh": True}, headers=h).json()
        wait_for(lambda: httpx.get(f"{base}/api/runs/{run['id']}", headers=h).json()["status"] == "succeeded",
                 90, "the restarted worker to run a study")
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
        # serve stops its worker on SIGTERM (and a worker whose server died
        # kills itself within a second): no pid is signalled here, since a
        # dead worker's pid may already belong to another process.


def _get_json(url: str) -> dict:
    try:
        return httpx.get(url, timeout=2).json()
    except (httpx.HTTPError, ValueError):
        return {}
