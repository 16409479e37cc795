"""Sign-in by session cookie, signed links, token revocation, and no token in a log line."""

from __future__ import annotations

import logging
import subprocess
import time

import pytest

from inproc import app_client
from service_harness import SMALL_MODAL, VENV_BIN


@pytest.fixture()
def c(tmp_path):
    with app_client(tmp_path) as client:
        yield client


def test_session_cookie_contract(c):
    token = c.token
    anon = {"Authorization": ""}
    assert c.get("/api/session", headers=anon).status_code == 401
    assert c.post("/api/session", json={"token": "rc_wrong"}, headers=anon).status_code == 401
    r = c.post("/api/session", json={"token": token}, headers=anon)
    assert r.status_code == 200 and r.json() == {"user": "alice", "team": "team-a"}
    cookie = r.headers["set-cookie"]
    assert cookie.startswith("railcorr_session=") and token not in cookie
    low = cookie.lower()
    assert "httponly" in low and "samesite=strict" in low and "path=/" in low
    # Every API route takes the cookie instead of the bearer header.
    assert c.get("/api/session", headers=anon).json()["team"] == "team-a"
    assert c.get("/api/runs", headers=anon).status_code == 200
    run = c.post("/api/runs", json={"spec": SMALL_MODAL}, headers=anon)
    assert run.status_code == 202
    assert c.get(f"/api/runs/{run.json()['id']}/results", headers=anon).status_code == 200
    # Sign out: 204, cookie cleared, the session is dead server-side even if replayed.
    value = cookie.split(";", 1)[0].split("=", 1)[1]
    out = c.delete("/api/session", headers=anon)
    cleared = out.headers["set-cookie"].lower()
    assert out.status_code == 204 and cleared.startswith("railcorr_session=") and "max-age=0" in cleared, cleared
    c.cookies.clear()
    assert c.get("/api/runs", headers=anon, cookies={"railcorr_session": value}).status_code == 401


def test_signed_link_downloads_without_token_and_expires(c):
    from datetime import datetime, timezone

    from railcorr_api import db, service
    from railcorr.results import ResultItem, StudyResult
    import numpy as np

    rid = c.post("/api/runs", json={"spec": SMALL_MODAL}).json()["id"]
    url = c.settings.effective_database_url
    with db.session_scope(url) as s:
        assert service.claim_run(s, rid, 1, "test")
        item = ResultItem(name="frf_x", type="frf", arrays={"frequency_hz": np.array([1.0, 2.0]),
                                                            "receptance_m_per_n": np.array([[1 + 1j, 2 + 0j]])},
                          meta={"axis": "frequency_hz", "rows": [{"position": 1, "direction": "x"}]})
        assert service.finish_run(s, rid, 1, status="succeeded", result=StudyResult(summary={"a": 1}, items=[item]))
    link = c.post(f"/api/runs/{rid}/results/frf_x/link", json={"format": "json"}).json()
    assert c.token not in link["url"] and "sig=" in link["url"]
    assert datetime.fromisoformat(link["expires_at"].replace("Z", "+00:00")) > datetime.now(timezone.utc)
    anon = {"Authorization": ""}
    ok = c.get(link["url"], headers=anon)
    assert ok.status_code == 200 and ok.json()["name"] == "frf_x"
    # Tampering with any part (here: the format) breaks the signature.
    assert c.get(link["url"].replace("format=json", "format=npy"), headers=anon).status_code == 401
    assert c.get(link["url"].replace("/frf_x", "/summary"), headers=anon).status_code == 401
    # The same link does not open other routes.
    assert c.get("/api/runs" + link["url"][link["url"].index("?"):], headers=anon).status_code == 401
    # Event-stream link: a run already final ends the stream after one event.
    ev = c.post(f"/api/runs/{rid}/events/link").json()
    with c.stream("GET", ev["url"], headers=anon) as r:
        assert r.status_code == 200
        assert any('"succeeded"' in line for line in r.iter_lines())
    # Expired: a link signed with a lifetime in the past.
    from railcorr_api.security import link_key, sign_link

    with db.session_scope(url) as s:
        old, _ = sign_link(link_key(s), f"/api/runs/{rid}/results/frf_x", [("format", "json")], 1, -5)
    assert c.get(old, headers=anon).status_code == 401


def test_revoke_token_ends_bearer_sessions_and_links(c):
    anon = {"Authorization": ""}
    c.post("/api/session", json={"token": c.token}, headers=anon)
    rid = c.post("/api/runs", json={"spec": SMALL_MODAL}).json()["id"]
    link = c.post(f"/api/runs/{rid}/events/link").json()["url"]
    url = c.settings.effective_database_url
    listed = subprocess.run([str(VENV_BIN / "railcorr"), "admin", "list-tokens", "--database-url", url],
                            capture_output=True, text=True, check=True).stdout
    assert "team-a" in listed and "alice" in listed and "active" in listed and c.token not in listed
    prefix = c.token[:10]
    out = subprocess.run([str(VENV_BIN / "railcorr"), "admin", "revoke-token", "--prefix", prefix,
                          "--database-url", url], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert c.get("/api/runs").status_code == 401  # bearer
    assert c.get("/api/runs", headers=anon).status_code == 401  # cookie
    assert c.get(link, headers=anon).status_code == 401  # signed link
    listed = subprocess.run([str(VENV_BIN / "railcorr"), "admin", "list-tokens", "--database-url", url],
                            capture_output=True, text=True, check=True).stdout
    assert "revoked" in listed
    again = subprocess.run([str(VENV_BIN / "railcorr"), "admin", "revoke-token", "--prefix", prefix,
                            "--database-url", url], capture_output=True, text=True)
    assert again.returncode == 1 and "no active token" in again.stderr


def test_no_token_in_any_log_line():
    from railcorr_api.middleware import RedactFilter, redact

    secret = "rc_" + "A1b2C3d4" * 5
    assert secret not in redact(f'127.0.0.1 - "GET /api/events?token={secret} HTTP/1.1" 200')
    assert secret not in redact(f"Authorization: Bearer {secret}")
    assert "sig=***" in redact("GET /api/runs/x/results/y?format=csv&exp=1&tid=2&sig=" + "f" * 64)
    record = logging.LogRecord("uvicorn.access", logging.INFO, __file__, 1, '%s - "%s %s HTTP/%s" %d',
                               ("127.0.0.1:1", "GET", f"/api/events?token={secret}", "1.1", 200), None)
    assert RedactFilter().filter(record) and secret not in record.getMessage()
