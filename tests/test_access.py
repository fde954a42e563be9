"""Access control against the real server: tokens, roles, the control lease, Origin, limits."""

import json
import re
import subprocess
import sys
import time

import httpx
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from gcs.offline.bench.launch import ROOT, StationProcess, free_port
from tests.stations import running
from tests.waiting import recv_type

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0)


def anon(station, token=None, **headers):
    h = dict(headers)
    if token:
        h["Authorization"] = f"Bearer {token}"
    return httpx.Client(base_url=station.url, timeout=5, headers=h)


@pytest.mark.parametrize("method,path", [
    ("get", "/api/v1/status"), ("get", "/api/v1/telemetry"), ("get", "/api/v1/gains"),
    ("post", "/api/v1/arm"), ("put", "/api/v1/setpoint"), ("get", "/api/v1/recordings"),
    ("get", "/api/v1/events"), ("get", "/api/v1/control"),
])
def test_every_endpoint_needs_a_token(station, method, path):
    with anon(station) as c:
        r = getattr(c, method)(path)
    assert r.status_code == 401
    assert "missing token" in r.json()["detail"]
    assert r.headers["www-authenticate"].startswith("Bearer")
    with anon(station, "not-the-token-xyz") as c:
        r = getattr(c, method)(path)
    assert r.status_code == 401 and r.json()["detail"] == "wrong token"


def test_health_and_the_dashboard_files_need_none(station):
    with anon(station) as c:
        assert c.get("/api/v1/health").json() == {"ok": True}
        assert "<html" in c.get("/").text.lower()
        assert c.get("/vendor/uplot/dist/uPlot.esm.js").status_code == 200


def test_the_token_may_come_as_a_query_parameter(station):
    with anon(station) as c:
        assert c.get("/api/v1/status", params={"token": station.token}).status_code == 200


def test_the_websocket_refuses_a_missing_or_wrong_token_with_401(station):
    for url in (f"ws://127.0.0.1:{station.port}/api/v1/ws",
                f"ws://127.0.0.1:{station.port}/api/v1/ws?token=wrong-token-123"):
        with pytest.raises(InvalidStatus) as info:
            connect(url)
        assert info.value.response.status_code == 401
    # and takes it in the Authorization header too
    with connect(f"ws://127.0.0.1:{station.port}/api/v1/ws",
                 additional_headers={"Authorization": f"Bearer {station.observer_token}"}) as ws:
        assert json.loads(ws.recv(timeout=5))["role"] == "observer"


def test_observers_see_everything_and_command_nothing(station):
    with anon(station, station.observer_token) as c:
        assert c.get("/api/v1/telemetry").status_code == 200
        assert c.get("/api/v1/gains").status_code == 200
        for method, path, body in (("post", "/api/v1/arm", None), ("put", "/api/v1/modes", {"auto_depth": True}),
                                   ("post", "/api/v1/gains/preset", {"name": "paper-case1"}),
                                   ("post", "/api/v1/control/take", None)):
            r = getattr(c, method)(path, **({"json": body} if body is not None else {}))
            assert r.status_code == 403 and "observer" in r.json()["detail"]
    assert station.client.get("/api/v1/status").json()["armed"] is False
    with connect(station.ws_url("observer")) as ws:
        ws.send(json.dumps({"type": "input", "heave": 0.5}))
        err = recv_type(ws, "error")
    assert err["detail"][0]["field"] == "role"


def test_a_dashboard_without_a_name_is_named_by_its_role_and_told_apart(station):
    c = station.client
    c.post("/api/v1/control/release")
    deadline = time.monotonic() + 10
    while c.get("/api/v1/control").json()["holder"] is not None:  # earlier tests' sockets closing
        assert time.monotonic() < deadline, "the lease never came free"
        time.sleep(0.05)
    with connect(station.ws_url("pilot")) as p1, connect(station.ws_url("pilot")) as p2, \
            connect(station.ws_url("observer")) as o:
        h1, h2, ho = (json.loads(w.recv(timeout=5)) for w in (p1, p2, o))
        holder = c.get("/api/v1/control").json()["holder"]
    assert re.fullmatch(r"pilot-[0-9a-f]{4}@127\.0\.0\.1", h1["name"]), h1["name"]
    assert re.fullmatch(r"pilot-[0-9a-f]{4}@127\.0\.0\.1", h2["name"]), h2["name"]
    assert re.fullmatch(r"observer-[0-9a-f]{4}@127\.0\.0\.1", ho["name"]), ho["name"]
    assert h1["name"] != h2["name"]  # two tabs of one laptop are two names
    # the first pilot took the free lease: everyone sees its default name as the holder's
    assert holder["client_id"] == h1["client_id"] and holder["name"] == h1["name"]


def test_one_pilot_in_command(station):
    c = station.client
    with connect(station.ws_url("pilot", name="alice")) as a:
        ha = json.loads(a.recv(timeout=5))
        assert ha["control"]["you_hold"] is True and ha["control"]["holder"]["name"] == "alice"
        with connect(station.ws_url("pilot", name="bob")) as b:
            hb = json.loads(b.recv(timeout=5))
            assert hb["control"]["you_hold"] is False
            bob = {"X-GCS-Client": hb["client_secret"]}
            r = c.post("/api/v1/arm", headers=bob)
            assert r.status_code == 409 and "held by alice" in r.json()["detail"]
            assert r.json()["holder"]["name"] == "alice"
            b.send(json.dumps({"type": "input", "heave": 0.2}))
            assert recv_type(b, "error")["detail"][0]["field"] == "control"
            # bob takes over explicitly; alice is told at once
            r = c.post("/api/v1/control/take", headers=bob, json={"name": "bob"})
            assert r.json()["you_hold"] is True
            msg = recv_type(a, "control")
            assert msg["you_hold"] is False and msg["holder"]["name"] == "bob"
            assert c.post("/api/v1/arm", headers=bob).status_code == 200
            r = c.post("/api/v1/disarm", headers={"X-GCS-Client": ha["client_secret"]})
            assert r.status_code == 409 and "held by bob" in r.json()["detail"]
            st = c.get("/api/v1/status").json()
            assert st["control"]["holder"]["name"] == "bob" and st["pilot_connected"] is True
        # bob's websocket closed: the lease ended with it, alice is told
        msg = recv_type(a, "control")
        assert msg["holder"] is None
    assert c.get("/api/v1/control").json()["holder"] is None
    codes = [e["code"] for e in c.get("/api/v1/events").json()]
    assert codes.count("control_taken") >= 2 and "control_released" in codes
    c.post("/api/v1/disarm")


def test_a_foreign_origin_may_not_open_the_websocket(station):
    with pytest.raises(InvalidStatus) as info:
        connect(station.ws_url(), origin="http://evil.example")
    assert info.value.response.status_code == 403
    with connect(station.ws_url(), origin=f"http://127.0.0.1:{station.port}") as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "hello"


def test_websocket_message_flood_is_answered_not_fatal(station):
    with connect(station.ws_url("observer")) as ws:
        for _ in range(400):
            ws.send(json.dumps({"type": "rate", "hz": 5}))
        err = recv_type(ws, "error")
        assert err["detail"][0]["field"] == "rate" and "messages/s" in err["detail"][0]["msg"]
        # the connection and the station are fine
        assert recv_type(ws, "telemetry")["data"]["seq"] > 0
    assert station.client.get("/api/v1/health").status_code == 200


def test_oversized_bodies_are_refused_with_413(station):
    big = b'{"depth_m": 0.5, "pad": "' + b"x" * 400_000 + b'"}'
    r = station.client.put("/api/v1/setpoint", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "larger than the allowed" in r.json()["detail"]

    def chunks():
        for _ in range(40):
            yield b"x" * 10_000

    r = station.client.put("/api/v1/setpoint", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert station.client.get("/api/v1/status").status_code == 200


def test_wrong_tokens_lock_an_address_out():
    s = StationProcess(time_scale=10.0)
    try:
        with anon(s, "guess-000000") as c:
            for _ in range(10):
                assert c.get("/api/v1/status").status_code == 401
            r = c.get("/api/v1/status")
        assert r.status_code == 429 and int(r.headers["retry-after"]) > 0
        assert "too many wrong tokens" in r.json()["detail"]
        # the right token is served from the locked-out address: the lockout stops guessing only
        r = s.client.get("/api/v1/status")
        assert r.status_code == 200
        assert s.client.get("/api/v1/health").status_code == 200
    finally:
        s.stop()


def test_gcs_run_prints_login_urls_and_warns_off_loopback(tmp_path):
    port = free_port()
    log = tmp_path / "run.log"
    env = {"GCS_TOKEN": "env-pilot-token-42", "PATH": "/usr/bin:/bin"}
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", "run", "--host", "127.0.0.2", "--port",
                                 str(port), "--no-view", "--no-foxglove", "--recordings", str(tmp_path / "rec")],
                                cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, env={**env, "HOME": str(tmp_path)})
        try:
            deadline = time.monotonic() + 30
            while "observer login" not in log.read_text():
                assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
                time.sleep(0.05)
            text = log.read_text()
            assert f"http://127.0.0.2:{port}/?token=env-pilot-token-42" in text
            assert "without TLS" in text
            deadline = time.monotonic() + 10
            while True:
                try:
                    r = httpx.get(f"http://127.0.0.2:{port}/api/v1/status",
                                  headers={"Authorization": "Bearer env-pilot-token-42"})
                    break
                except httpx.TransportError:
                    assert time.monotonic() < deadline
                    time.sleep(0.05)
            assert r.status_code == 200
        finally:
            proc.terminate()
            proc.wait(timeout=10)
