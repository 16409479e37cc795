"""Hostile and malformed input gets a 4xx naming the problem, never a 500 and never a silent change.

In process (TestClient over the real app, SQLite). The same checks run over
HTTP on PostgreSQL in the schemathesis test (test_api_fuzz.py).
"""

from __future__ import annotations

import json

import pytest

from inproc import app_client
from service_harness import SMALL_MODAL


@pytest.fixture()
def c(tmp_path):
    with app_client(tmp_path, max_body_bytes=64 * 1024) as client:
        yield client


def fields(r) -> list[str]:
    body = r.json()
    assert isinstance(body["detail"], list), body
    return [d["field"] for d in body["detail"]]


def test_nul_in_body_strings_path_and_query_is_422_not_500(c):
    r = c.post("/api/runs", json={"spec": SMALL_MODAL, "notes": "a\x00b"})
    assert r.status_code == 422 and fields(r) == ["notes"], r.text
    r = c.post("/api/runs", json={"spec": SMALL_MODAL, "tags": ["ok", "x\x00"]})
    assert r.status_code == 422 and fields(r) == ["tags.1"], r.text
    r = c.post("/api/runs", json={"spec": {**SMALL_MODAL, "model": {**SMALL_MODAL["model"], "preset": "paper\x00rig"}}})
    assert r.status_code == 422, r.text
    r = c.post("/api/studies", json={"name": "n\x00"})
    assert r.status_code == 422 and fields(r) == ["name"]
    r = c.get("/api/runs/abc%00def")
    assert r.status_code == 422 and fields(r) == ["(path)"], r.text
    r = c.get("/api/runs", params={"q": "x\x00"})
    assert r.status_code == 422 and fields(r) == ["q"], r.text
    # Without a token too (the guard runs before authentication).
    assert c.get("/static/x%00", headers={"Authorization": ""}).status_code == 422
    assert c.get("/api/runs").json()["total"] == 0  # nothing was written


def test_integer_query_bounds(c):
    assert c.get("/api/runs", params={"offset": 2**63}).status_code == 422
    assert c.get("/api/runs", params={"offset": -1}).status_code == 422
    assert c.get("/api/runs", params={"limit": 501}).status_code == 422
    assert c.get("/api/runs", params={"offset": 2**31 - 1}).status_code == 200
    r = c.get("/api/runs", params={"status": "queued,nonsense"})
    assert r.status_code == 422 and fields(r) == ["status"] and "nonsense" in r.json()["detail"][0]["message"]


def test_body_over_the_limit_is_413_before_it_is_read(c):
    big = b'{"spec": {}, "notes": "' + b"x" * (200 * 1024) + b'"}'
    # No token at all: refused for its size before authentication is looked at.
    r = c.post("/api/runs", content=big, headers={"Authorization": "", "Content-Type": "application/json"})
    assert r.status_code == 413, r.text
    # A chunked body (no Content-Length) is cut off once it passes the limit.
    def chunks():
        for _ in range(50):
            yield b"x" * 8192

    r = c.post("/api/runs", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413, r.text


def test_parse_errors_use_the_422_list_shape_with_the_byte_position(c):
    r = c.post("/api/runs", content=b'{"spec": {"kind": "modal"', headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    (item,) = r.json()["detail"]
    assert item["field"] == "(body)" and "byte" in item["message"], item
    r = c.post("/api/runs", content=b"not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and fields(r) == ["(body)"]


def test_strict_types_no_bool_for_number_no_string_for_bool(c):
    r = c.post("/api/runs", json={"spec": {**SMALL_MODAL, "fmax_hz": True}})
    assert r.status_code == 422 and fields(r) == ["fmax_hz"], r.text
    r = c.post("/api/runs", json={"spec": SMALL_MODAL, "fresh": "yes"})
    assert r.status_code == 422 and fields(r) == ["fresh"], r.text
    r = c.post("/api/runs", json={"spec": SMALL_MODAL, "notes": 5})
    assert r.status_code == 422 and fields(r) == ["notes"], r.text
    assert c.get("/api/runs").json()["total"] == 0


def test_over_long_strings_are_refused_never_cut(c):
    r = c.post("/api/runs", json={"spec": SMALL_MODAL, "tags": ["t" * 101]})
    assert r.status_code == 422 and fields(r) == ["tags.0"] and "100" in r.json()["detail"][0]["message"], r.text
    r = c.post("/api/studies", json={"name": "n" * 201})
    assert r.status_code == 422 and fields(r) == ["name"]
    ok = c.post("/api/runs", json={"spec": SMALL_MODAL, "tags": ["t" * 100]})
    assert ok.status_code == 202
    assert c.get(f"/api/runs/{ok.json()['id']}").json()["tags"] == ["t" * 100]


def test_like_wildcards_in_q_match_themselves(c):
    a = c.post("/api/runs", json={"spec": SMALL_MODAL, "notes": "plain note", "fresh": True}).json()["id"]
    b = c.post("/api/runs", json={"spec": SMALL_MODAL, "notes": "100% load_case", "fresh": True}).json()["id"]
    assert [r["id"] for r in c.get("/api/runs", params={"q": "%"}).json()["items"]] == [b]
    assert [r["id"] for r in c.get("/api/runs", params={"q": "_"}).json()["items"]] == [b]
    assert c.get("/api/runs", params={"q": "plain"}).json()["items"][0]["id"] == a
    assert c.get("/api/runs", params={"q": "\\"}).json()["total"] == 0


def test_security_headers_on_pages_and_api(c):
    for path in ("/", "/api/health", "/api/runs"):
        h = c.get(path).headers
        assert "frame-ancestors 'none'" in h["content-security-policy"], path
        assert "script-src 'self'" in h["content-security-policy"]
        assert h["x-content-type-options"] == "nosniff"
        assert h["x-frame-options"] == "DENY"


def test_identical_submissions_in_flight_are_computed_once(c):
    first = c.post("/api/runs", json={"spec": SMALL_MODAL}).json()
    second = c.post("/api/runs", json={"spec": SMALL_MODAL, "tags": ["again"]}).json()
    assert second["id"] == first["id"] and second["cached_from"] == first["id"] and second["status"] == "queued"
    assert c.broker.sent == [(first["id"], 1)]
    # fresh asks for a new computation on purpose.
    third = c.post("/api/runs", json={"spec": SMALL_MODAL, "fresh": True}).json()
    assert third["id"] != first["id"] and third["cached_from"] is None
    # Once the first is final, an identical submission is a new run again.
    c.post(f"/api/runs/{first['id']}/cancel")
    fourth = c.post("/api/runs", json={"spec": SMALL_MODAL}).json()
    assert fourth["id"] not in (first["id"], third["id"])


def test_broker_down_answers_queued_and_the_run_stays_queued_until_sent(c):
    from railcorr_api.runtime import Runtime

    c.broker.down = True
    r = c.post("/api/runs", json={"spec": SMALL_MODAL, "fresh": True})
    assert r.status_code == 202 and r.json()["status"] == "queued"
    run = c.get(f"/api/runs/{r.json()['id']}").json()
    assert run["status"] == "queued" and "waiting for the broker" in run["phase"], run  # not failed
    # The reaper re-sends it once the broker is back (send grace 0 for the test).
    rt: Runtime = c.app_.state.runtime
    rt.settings.send_grace_s = 0.0
    assert rt.reap_and_send() == 0  # still down: nothing sent, still queued and unsent
    c.broker.down = False
    assert rt.reap_and_send() == 1 and c.broker.sent == [(run["id"], 1)]
    assert rt.reap_and_send() == 0  # known sent now: no duplicate
