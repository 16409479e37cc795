"""End to end through HTTP: real API, real Celery worker, real (small) solver studies.

Every test runs on both deployments (see service_harness.py): SQLite + filesystem
transport, and PostgreSQL + Redis with the docker-compose commands.
"""

from __future__ import annotations

import io
import json
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from service_harness import SLOW_MODAL, SMALL_HAMMER, SMALL_MODAL, SMALL_VEHICLE_TRACK, wait_for


def submit(svc, spec, **extra) -> dict:
    with svc.client() as c:
        r = c.post("/api/runs", json={"spec": spec, **extra})
        assert r.status_code == 202, r.text
        return r.json()


def sse_events(svc, path: str, timeout_s: float = 180) -> list[dict]:
    """Every 'run' event of a run's stream until the server ends it (after a final state)."""
    events = []
    with svc.client() as c:
        # A signed link, as a script that cannot set headers would use (no token in the URL).
        link = c.post(path + "/link")
        assert link.status_code == 200, link.text
        url = link.json()["url"]
        assert svc.token not in url
        with c.stream("GET", url, headers={"Authorization": ""}, timeout=timeout_s) as r:
            assert r.status_code == 200, r.read()
            kind = None
            for line in r.iter_lines():
                if line.startswith("event:"):
                    kind = line.split(":", 1)[1].strip()
                elif line.startswith("data:") and kind == "run":
                    events.append(json.loads(line.split(":", 1)[1]))
    return events


def test_submit_progress_results_and_exports(service):
    accepted = submit(service, SMALL_MODAL, tags=["e2e"], fresh=True)
    assert accepted["status"] == "queued" and accepted["cached"] is False
    events = sse_events(service, f"/api/runs/{accepted['id']}/events")
    progress = [e["progress"] for e in events]
    assert events[-1]["status"] == "succeeded", events[-1]
    # Progress only goes forward and ends at exactly 1 (the final write sets it).
    assert progress == sorted(progress) and progress[-1] == 1.0
    run = service.run_state(accepted["id"])
    assert run["solver_version"] and run["started_at"] and run["finished_at"] and run["elapsed_s"] > 0
    assert run["spec"]["model"]["element_length_m"] == 0.02

    with service.client() as c:
        listing = c.get(f"/api/runs/{run['id']}/results").json()
        names = {item["name"]: item for item in listing}
        assert "summary" in names
        summary = c.get(f"/api/runs/{run['id']}/results/summary").json()
        assert summary["kind"] == "modal" and summary["solver_version"] == run["solver_version"]
        modes = [item for item in listing if item["type"] == "modes"]
        assert modes, listing
        name = modes[0]["name"]
        assert set(modes[0]["formats"]) >= {"json", "csv", "npy", "uff"}
        as_json = c.get(f"/api/runs/{run['id']}/results/{name}", params={"format": "json"}).json()
        freq = np.asarray(as_json["arrays"]["frequency_hz"])
        assert freq.size > 0 and np.all(np.diff(freq) >= 0) and freq[-1] <= 2000.0

        # .npy: bit-identical to the JSON numbers (both come from the same float64 array).
        npy = c.get(f"/api/runs/{run['id']}/results/{name}", params={"format": "npy", "array": "frequency_hz"})
        np.testing.assert_array_equal(np.load(io.BytesIO(npy.content), allow_pickle=False), freq)
        npz = c.get(f"/api/runs/{run['id']}/results/{name}", params={"format": "npy"})
        with np.load(io.BytesIO(npz.content), allow_pickle=False) as z:
            shapes = np.asarray(as_json["arrays"]["shapes"])
            np.testing.assert_array_equal(z["shapes"], shapes)

        # CSV (one row per mode, headers "name [unit]", railcorr.export_files):
        # repr() of each float64 round-trips exactly.
        import csv as csv_module

        from railcorr.export_files import header as csv_header

        csv_text = c.get(f"/api/runs/{run['id']}/results/{name}", params={"format": "csv"}).text
        rows = list(csv_module.DictReader(io.StringIO(csv_text)))
        np.testing.assert_array_equal([float(r[csv_header("frequency_hz")]) for r in rows], freq)

        # UFF 55 read back by pyuff: frequencies and shapes equal to the stored
        # arrays within the 6 significant digits of the UFF 55 E13.5 fields.
        import pyuff

        uff = c.get(f"/api/runs/{run['id']}/results/{name}", params={"format": "uff"})
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "modes.uff"
            path.write_bytes(uff.content)
            sets = pyuff.UFF(str(path)).read_sets()
        sets = sets if isinstance(sets, list) else [sets]
        modal = [s for s in sets if s["type"] == 55]
        assert len(modal) == freq.size
        np.testing.assert_allclose([s["freq"] for s in modal], freq, rtol=1e-5)
        scale = np.max(np.abs(shapes))
        for m, s in enumerate(modal):
            np.testing.assert_allclose(s["r3"], shapes[m, :, 2], rtol=1e-5, atol=1e-5 * scale)


def test_hammer_frf_exports_as_uff58(service):
    accepted = submit(service, SMALL_HAMMER, fresh=True)
    run = service.wait_status(accepted["id"], ("succeeded", "failed"))
    assert run["status"] == "succeeded", run["error"]
    import pyuff

    with service.client() as c:
        listing = c.get(f"/api/runs/{run['id']}/results").json()
        frfs = [item for item in listing if item["type"] == "frf"]
        assert frfs and all("uff" in item["formats"] for item in frfs)
        name = frfs[0]["name"]
        item = c.get(f"/api/runs/{run['id']}/results/{name}").json()
        rec = np.asarray(item["arrays"]["receptance_m_per_n"]["re"]) + 1j * np.asarray(item["arrays"]["receptance_m_per_n"]["im"])
        freq = np.asarray(item["arrays"]["frequency_hz"])
        # The dashboard's way: the session cookie alone (no header, no token in the URL).
        with httpx.Client(base_url=service.base_url, timeout=60) as browser:
            assert browser.post("/api/session", json={"token": service.token}).status_code == 200
            uff = browser.get(f"/api/runs/{run['id']}/results/{name}", params={"format": "uff"})
            assert uff.status_code == 200
            # ?token= is not accepted any more: tokens stay out of URLs and access logs.
            browser.cookies.clear()
            assert browser.get(f"/api/runs/{run['id']}/results/{name}",
                               params={"format": "uff", "token": service.token}).status_code == 401
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "frf.uff"
        path.write_bytes(uff.content)
        sets = pyuff.UFF(str(path)).read_sets()
    sets = sets if isinstance(sets, list) else [sets]
    assert all(s["type"] == 58 for s in sets)
    sets = [s for s in sets if s["func_type"] == 4]  # the FRFs (coherence, function type 6, comes too)
    assert len(sets) == rec.shape[0]
    for row, s in zip(item["meta"]["rows"], sets):
        assert s["rsp_node"] == row["position"] and s["rsp_dir"] == {"x": 1, "y": 2, "z": 3}[row["direction"]]
    # UFF 58 written in double precision (ord_data_type 6): equal to ~1e-10 relative.
    for i, s in enumerate(sets):
        np.testing.assert_allclose(s["x"], freq, rtol=1e-10)
        np.testing.assert_allclose(s["data"], rec[i], rtol=1e-9, atol=1e-9 * np.abs(rec[i]).max())


def test_vehicle_track_signals_and_spectrum_as_csv(service):
    accepted = submit(service, SMALL_VEHICLE_TRACK, fresh=True)
    run = service.wait_status(accepted["id"], ("succeeded", "failed"))
    assert run["status"] == "succeeded", run["error"]
    with service.client() as c:
        listing = c.get(f"/api/runs/{run['id']}/results").json()
        by_type = {}
        for item in listing:
            by_type.setdefault(item["type"], []).append(item)
        assert {"signals", "spectrum", "table"} <= set(by_type), listing
        from railcorr.export_files import header as csv_header

        for item in by_type["signals"] + by_type["spectrum"]:
            as_json = c.get(f"/api/runs/{run['id']}/results/{item['name']}").json()
            axis = as_json["meta"]["axis"]
            text = c.get(f"/api/runs/{run['id']}/results/{item['name']}", params={"format": "csv"}).text
            header = text.splitlines()[0].split(",")
            table = np.genfromtxt(io.StringIO(text), delimiter=",", skip_header=1, ndmin=2)
            # Every 1D column aligned with the axis is in the CSV, equal to the JSON numbers.
            for name, values in as_json["arrays"].items():
                values = np.asarray(values, dtype=float)
                if values.ndim == 1 and values.size == len(as_json["arrays"][axis]):
                    np.testing.assert_array_equal(table[:, header.index(csv_header(name))], values)


def test_cache_hit_and_fresh(service):
    first = submit(service, SMALL_MODAL, fresh=True)
    service.wait_status(first["id"], ("succeeded",))
    # Same study written differently (defaults spelled out, other key order): same canonical spec.
    spelled = {"fmax_hz": 2000.0, "model": {"element_length_m": 0.02, "constraint": 3, "preset": "paper-rig",
                                            "rail_length_m": 1.6}, "kind": "modal"}
    hit = submit(service, spelled)
    assert hit == {"id": hit["id"], "status": "succeeded", "cached": True, "cached_from": first["id"]}
    run = service.run_state(hit["id"])
    assert run["cached"] and run["cached_from"] and run["progress"] == 1.0
    with service.client() as c:
        a = c.get(f"/api/runs/{run['cached_from']}/results/summary").json()
        b = c.get(f"/api/runs/{hit['id']}/results/summary").json()
        assert a == b
    again = submit(service, SMALL_MODAL, fresh=True)
    assert again["status"] == "queued" and again["cached"] is False
    service.wait_status(again["id"], ("succeeded",))


def test_cancel_a_running_run(service):
    accepted = submit(service, SLOW_MODAL, fresh=True)
    wait_for(lambda: service.run_state(accepted["id"])["status"] == "running", 120, "the run to start")
    with service.client() as c:
        r = c.post(f"/api/runs/{accepted['id']}/cancel")
        assert r.status_code == 200
    run = service.wait_status(accepted["id"], ("cancelled", "succeeded", "failed"), 60)
    assert run["status"] == "cancelled" and run["finished_at"]
    with service.client() as c:
        assert c.get(f"/api/runs/{accepted['id']}/results").json() == []
        # A cancelled run can be retried: same id, next attempt, and it then finishes.
        retried = c.post(f"/api/runs/{accepted['id']}/retry").json()
        # The answer reports the state after the message is sent: an idle worker may already
        # have claimed the run by then (seen on PostgreSQL + Redis), so "running" is right too.
        assert retried["status"] in ("queued", "running") and retried["attempts"] == 2, retried
    assert service.wait_status(accepted["id"], ("succeeded", "failed"), 180)["status"] == "succeeded"


def test_worker_killed_requeues_then_fails_then_retry(service):
    """SIGKILL the worker mid-run: requeued (attempt 2); again: failed with a reason; retry: done."""
    accepted = submit(service, SLOW_MODAL, fresh=True, tags=["kill"])
    run_id = accepted["id"]
    for attempt in (1, 2):
        wait_for(lambda: (r := service.run_state(run_id))["status"] == "running" and r["attempts"] == attempt,
                 120, f"attempt {attempt} to run")
        service.kill_worker()
        expected = "queued" if attempt == 1 else "failed"
        run = wait_for(lambda: (r := service.run_state(run_id))["status"] != "running" and r, 30,
                       "the reaper to notice the dead worker")
        assert run["status"] == expected, run
        service.start_worker()
    assert "stopped answering" in run["error"] and "2 attempts" in run["error"]
    with service.client() as c:
        assert c.post(f"/api/runs/{run_id}/retry").json()["attempts"] == 3
    assert service.wait_status(run_id, ("succeeded", "failed"), 180)["status"] == "succeeded"


def test_sweep_one_run_per_point(service):
    spec = {"kind": "sweep", "base": SMALL_MODAL, "grid": {"model.constraint": [1, 5]}}
    with service.client() as c:
        r = c.post("/api/sweeps", json={"spec": spec, "tags": ["sweep"]})
        assert r.status_code == 202, r.text
        sweep = r.json()
        assert len(sweep["run_ids"]) == 2

        def done():
            s = c.get(f"/api/sweeps/{sweep['id']}").json()
            return s if s["status"] in ("succeeded", "failed") else None

        state = wait_for(done, 240, "the sweep to finish")
        assert state["status"] == "succeeded"
        assert [p["assignment"] for p in state["points"]] == [{"model.constraint": 1}, {"model.constraint": 5}]
        assert [row["grid.model.constraint"] for row in state["table"]] == [1, 5]
        # Every row carries the scalar results of its run's summary.
        for row, run_id in zip(state["table"], sweep["run_ids"]):
            summary = c.get(f"/api/runs/{run_id}/results/summary").json()
            assert row["run_id"] == run_id and row["wall_time_s"] == summary["wall_time_s"]
        assert c.get("/api/runs", params={"sweep_id": sweep["id"]}).json()["total"] == 2
        assert any(s["id"] == sweep["id"] for s in c.get("/api/sweeps").json())


INVALID = [
    ({"kind": "modal", "model": {"preset": "paper-rig"}, "fmax_hz": 30000}, "fmax_hz", "20000"),
    ({"kind": "modal", "model": {"preset": "paper-rig", "constraint": 7}}, "model.constraint", "1"),
    ({"kind": "modal", "model": {"preset": "paper-rig", "element_length_m": 0.5}}, "model.element_length_m", "0.05"),
    ({"kind": "hammer", "model": {"preset": "paper-rig"}, "excitation_position": 15}, "excitation_position", "10"),
    ({"kind": "modal", "model": {"preset": "paper-track", "span_count": 2}}, "model.span_count", ">= 4"),
    ({"kind": "nonsense"}, "", ""),
]


def test_invalid_studies_get_422_and_write_nothing(service):
    before = {t: service.count_rows(t) for t in ("runs", "run_params", "run_tags", "sweeps")}
    with service.client() as c:
        for spec, field, allowed in INVALID:
            r = c.post("/api/runs", json={"spec": spec, "tags": ["bad"]})
            assert r.status_code == 422, (spec, r.text)
            detail = r.json()["detail"]
            assert isinstance(detail, list) and detail, detail
            if field:
                match = [d for d in detail if d["field"] == field]
                assert match, (field, detail)
                assert allowed in match[0]["message"], match
        bad_sweep = {"kind": "sweep", "base": SMALL_MODAL, "grid": {"fmax_hz": [1000, 50000]}}
        r = c.post("/api/sweeps", json={"spec": bad_sweep})
        assert r.status_code == 422 and "grid" in r.json()["detail"][0]["field"], r.text
        assert c.post("/api/runs", json={"spec": SMALL_MODAL, "unknown": 1}).status_code == 422
    assert {t: service.count_rows(t) for t in before} == before


def test_other_team_gets_404_and_bad_token_401(service):
    mine = submit(service, SMALL_MODAL)
    other = service.new_token(f"team-b-{time.monotonic_ns()}")
    rid = mine["id"]
    with service.client(other) as c:
        assert c.get(f"/api/runs/{rid}").status_code == 404
        assert c.get(f"/api/runs/{rid}/results").status_code == 404
        assert c.get(f"/api/runs/{rid}/results/summary").status_code == 404
        assert c.post(f"/api/runs/{rid}/cancel").status_code == 404
        assert c.post(f"/api/runs/{rid}/retry").status_code == 404
        assert c.patch(f"/api/runs/{rid}", json={"notes": "x"}).status_code == 404
        assert c.get(f"/api/runs/{rid}/events").status_code == 404
        assert c.get("/api/runs").json()["total"] == 0
        # The other team's identical study is not served from this team's archive.
        assert c.post("/api/runs", json={"spec": SMALL_MODAL}).json()["cached"] is False
    with service.client("rc_not-a-token") as c:
        assert c.get("/api/runs").status_code == 401
    # Tokens are stored as SHA-256 only: the secret itself is nowhere in the table.
    from sqlalchemy import create_engine, text

    engine = create_engine(service.database_url)
    with engine.connect() as conn:
        stored = [row[0] for row in conn.execute(text("SELECT token_sha256 FROM api_tokens"))]
    engine.dispose()
    assert other not in stored and service.token not in stored
    import hashlib

    assert hashlib.sha256(other.encode()).hexdigest() in stored


def test_search_filters_tags_notes_and_pages(service):
    tag = f"filter-{time.monotonic_ns()}"
    # fresh: the two identical studies are two runs (without it the second is
    # answered with the first while that one is in flight).
    ids = [submit(service, {**SMALL_MODAL, "model": {**SMALL_MODAL["model"], "constraint": k}}, tags=[tag],
                  fresh=True)["id"] for k in (1, 2, 2)]
    with service.client() as c:
        page = c.get("/api/runs", params={"tag": tag, "limit": 2}).json()
        assert page["total"] == 3 and [r["id"] for r in page["items"]] == ids[::-1][:2]
        rest = c.get("/api/runs", params={"tag": tag, "limit": 2, "offset": 2}).json()
        assert [r["id"] for r in rest["items"]] == [ids[0]]
        hits = c.get("/api/runs", params={"tag": tag, "param": "model.constraint=2"}).json()
        assert sorted(r["id"] for r in hits["items"]) == sorted(ids[1:])
        assert c.get("/api/runs", params={"tag": tag, "param": ["fmax_hz=2000", "model.constraint=1"]}).json()["total"] == 1
        assert c.get("/api/runs", params={"tag": tag, "kind": "hammer"}).json()["total"] == 0
        patched = c.patch(f"/api/runs/{ids[0]}", json={"tags": [tag, "golden"], "notes": "Reference RUN"}).json()
        assert patched["tags"] == [tag, "golden"] and patched["notes"] == "Reference RUN"
        assert [r["id"] for r in c.get("/api/runs", params={"q": "reference run"}).json()["items"]] == [ids[0]]
        assert c.get("/api/runs", params={"param": "nonsense"}).status_code == 422


def test_queue_event_stream_reports_a_run_to_its_end(service):
    import threading

    seen: list[dict] = []
    ready = threading.Event()
    target: dict = {}

    def listen():
        with service.client() as c:
            with c.stream("GET", "/api/events", timeout=120) as r:
                ready.set()
                kind = None
                for line in r.iter_lines():
                    if line.startswith("event:"):
                        kind = line.split(":", 1)[1].strip()
                    elif line.startswith("data:") and kind == "run":
                        event = json.loads(line.split(":", 1)[1])
                        seen.append(event)
                        if event["id"] == target.get("id") and event["status"] == "succeeded":
                            return

    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    assert ready.wait(30)
    time.sleep(0.6)  # one poll period, so that the stream's start precedes the submission
    # A slow run (a few seconds in 'running'): the stream polls the archive
    # every 0.5 s, so it must show the run running with growing progress.
    target.update(submit(service, SLOW_MODAL, fresh=True))
    thread.join(120)
    mine = [e for e in seen if e["id"] == target["id"]]
    assert mine and mine[-1]["status"] == "succeeded", mine
    running = [e["progress"] for e in mine if e["status"] == "running"]
    assert len(running) >= 3 and running == sorted(running), running
