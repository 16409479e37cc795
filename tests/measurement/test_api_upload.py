"""POST /api/measurements on the real app (temporary SQLite archive, no worker)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from _meas_common import RIG_MODEL


@pytest.fixture()
def client(tmp_path):
    from fastapi.testclient import TestClient

    from railcorr_api import db
    from railcorr_api.api import create_app
    from railcorr_api.security import create_token
    from railcorr_api.settings import Settings

    settings = Settings(data_dir=tmp_path, reaper_in_api=False)
    app = create_app(settings, enqueue=lambda run_id, attempt: None)
    with TestClient(app) as c:
        with db.session_scope(settings.effective_database_url) as s:
            token = create_token(s, "team-a", "alice")
        c.headers["Authorization"] = f"Bearer {token}"
        yield c
    db.dispose(settings.effective_database_url)


def test_upload_stores_a_measurement_run(client, simulated_test):
    uff = simulated_test["uff"]
    with open(uff, "rb") as fh:
        r = client.post("/api/measurements", files=[("files", ("rig-test.uff", fh, "application/octet-stream"))],
                        data={"name": "rig test", "spec": json.dumps(RIG_MODEL), "tags": "lab,rig"})
    assert r.status_code == 201, r.text
    run = r.json()
    assert run["kind"] == "measurement" and run["status"] == "succeeded"
    summary = client.get(f"/api/runs/{run['id']}/results/summary").json()
    assert summary["impacts_used"] == [1, 2, 3] and summary["kind"] == "measurement"
    assert run["spec"]["files"] == ["rig-test.uff"] and run["spec"]["name"] == "rig test"
    items = client.get(f"/api/runs/{run['id']}/results").json()
    names = {i["name"] for i in (items["items"] if isinstance(items, dict) else items)}
    assert {"frf", "ods", "time_signals", "peaks", "impacts"} <= names
    frf = client.get(f"/api/runs/{run['id']}/results/frf", params={"format": "json"}).json()
    local = np.load(simulated_test["imported"] / "frf.npz")
    re = np.asarray(frf["arrays"]["receptance_m_per_n"]["re"])
    np.testing.assert_allclose(re, local["receptance_m_per_n"].real, rtol=1e-12, atol=1e-20)


def test_bad_upload_is_422_and_writes_nothing(client, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time [s],force 1+x,acceleration 1+x [m/s^2]\n0,0,0\n")
    before = client.get("/api/runs").json()["total"]
    with open(bad, "rb") as fh:
        r = client.post("/api/measurements", files=[("files", ("bad.csv", fh, "text/csv"))])
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["field"] == "bad.csv column 2 'force 1+x': unit" and "unit in brackets" in err["message"]
    assert client.get("/api/runs").json()["total"] == before
    r = client.post("/api/measurements", files=[("files", ("x.txt", b"hello", "text/plain"))])
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "files.0"
