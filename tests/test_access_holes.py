"""The holes an attacker or a careless client found, each closed, against the real server."""

import json
import socket
import subprocess
import sys
import time

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from gcs.offline.bench.launch import ROOT, StationProcess
from gcs.server.api.json_limits import MAX_DEPTH
from tests.stations import running
from tests.waiting import recv_type, wait_until

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0)


def wrong(station, **headers):
    return httpx.Client(base_url=station.url, timeout=5,
                        headers={"Authorization": "Bearer guess-guess-guess-0", **headers})


# --- the lockout ---------------------------------------------------------------------------------

def test_forwarded_for_is_ignored_and_the_pilot_is_never_locked_out():
    s = StationProcess(time_scale=10.0)
    try:
        for i in range(10):  # ten addresses claimed, one real: the real one is counted
            with wrong(s, **{"X-Forwarded-For": f"10.9.9.{i}"}) as c:
                assert c.get("/api/v1/status").status_code == 401
        with wrong(s, **{"X-Forwarded-For": "10.9.9.200"}) as c:
            r = c.get("/api/v1/status")
        assert r.status_code == 429 and "127.0.0.1" in r.json()["detail"]
        # the pilot's valid token from the same locked-out address is served
        assert s.client.get("/api/v1/status").status_code == 200
        assert s.client.post("/api/v1/disarm").status_code == 200
        with connect(s.ws_url("observer")) as ws:
            assert json.loads(ws.recv(timeout=5))["type"] == "hello"
    finally:
        s.stop()


def test_a_named_trusted_proxy_gives_each_forwarded_address_its_own_count():
    s = StationProcess("--trusted-proxy", "127.0.0.1", time_scale=10.0)
    try:
        with wrong(s, **{"X-Forwarded-For": "10.9.9.9"}) as c:
            assert [c.get("/api/v1/status").status_code for _ in range(10)] == [401] * 10
            r = c.get("/api/v1/status")
            assert r.status_code == 429 and "10.9.9.9" in r.json()["detail"]
        with wrong(s, **{"X-Forwarded-For": "10.9.9.8"}) as c:
            assert c.get("/api/v1/status").status_code == 401  # another client behind the proxy
    finally:
        s.stop()


def test_weak_tokens_are_refused_at_start(tmp_path):
    for token, why in (("short-token", "at least 16"), ("abababababababababab", "different characters")):
        r = subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--no-view", "--token", token,
                            "--recordings", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and why in r.stderr, r.stderr


# --- the control lease -----------------------------------------------------------------------------

def test_the_lease_cannot_be_borrowed_with_the_public_id(station):
    c = station.client
    with connect(station.ws_url("pilot", name="alice")) as a:
        ha = json.loads(a.recv(timeout=5))
        assert ha["control"]["you_hold"] and ha["client_secret"] != ha["client_id"]
        public = c.get("/api/v1/control").json()
        assert public["holder"]["client_id"] == ha["client_id"]
        assert ha["client_secret"] not in json.dumps(public)
        assert ha["client_secret"] not in c.get("/api/v1/status").text
        with connect(station.ws_url("pilot", name="mallory")) as m:
            hm = json.loads(m.recv(timeout=5))
            assert "client_secret" in hm and hm["client_secret"] != ha["client_secret"]
            r = c.post("/api/v1/arm", headers={"X-GCS-Client": public["holder"]["client_id"]})
            assert r.status_code == 403 and "client secret" in r.json()["detail"]
            told = recv_type(a, "command")
            assert told["result"] == "refused" and "public client id" in told["detail"]
            assert c.get("/api/v1/status").json()["armed"] is False
            # with her own secret alice's REST command passes, and she is told of it
            r = c.post("/api/v1/arm", headers={"X-GCS-Client": ha["client_secret"]})
            assert r.status_code == 200 and r.json()["armed"] is True
            assert recv_type(a, "command") == {"type": "command", "via": "rest", "command": "arm",
                                               "result": "accepted", "detail": None}
            mallory = {"X-GCS-Client": hm["client_secret"]}
            assert c.post("/api/v1/control/take", headers=mallory).json()["you_hold"] is True
            r = c.put("/api/v1/modes", json={"auto_depth": True}, headers={"X-GCS-Client": ha["client_secret"]})
            assert r.status_code == 409
            told = recv_type(a, "command")
            assert (told["command"], told["result"]) == ("set_modes", "refused") and "mallory" in told["detail"]
            assert c.post("/api/v1/disarm", headers=mallory).status_code == 200
    # the secret died with its websocket (once the server has seen it close: the client's close
    # returns at the closing handshake, before the server's handler has let go)
    wait_until(lambda: c.get("/api/v1/status").json()["clients"] == 0, "the websockets closed on the server")
    r = c.post("/api/v1/disarm", headers={"X-GCS-Client": ha["client_secret"]})
    assert r.status_code == 403


# --- bad input ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("method,path", [("put", "/api/v1/setpoint"), ("post", "/api/v1/trajectory"),
                                         ("post", "/api/v1/sim/disturbance"), ("put", "/api/v1/modes"),
                                         ("post", "/api/v1/replay")])
def test_deep_nesting_is_a_422_in_any_field(station, method, path):
    for depth in (MAX_DEPTH + 1, 600, 1000):
        body = '{"depth_m": ' + "[" * (depth - 1) + "]" * (depth - 1) + "}"
        r = station.client.request(method, path, content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422, r.text
        (item,) = r.json()["detail"]
        assert item["field"] == "body" and f"nested {depth} levels deep" in item["msg"]
    # nesting inside a string is text, not nesting
    r = station.client.put("/api/v1/setpoint", json={"depth_m": 0.3, "yaw_deg": 0.0, "x": "[" * 2000})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "x"


def test_huge_numbers_and_wrong_shapes_are_422(station):
    c = station.client
    r = c.put("/api/v1/setpoint", content='{"depth_m": 1' + "0" * 309 + "}",
              headers={"content-type": "application/json"})
    assert r.status_code == 422 and "310 characters long" in r.json()["detail"][0]["msg"]
    r = c.put("/api/v1/setpoint", content="[0.5, 10]", headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["msg"] == "body must be a JSON object, not list"


def test_malformed_json_names_line_and_column(station):
    r = station.client.put("/api/v1/setpoint", content='{"depth_m": 0.5,\n  "yaw_deg": }',
                           headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert r.json() == {"detail": [{"field": "body", "value": '{"depth_m": 0.5,\n  "yaw_deg": }',
                                    "msg": "invalid JSON at line 2 column 14: Expecting value"}]}


@pytest.mark.parametrize("frame,code,field,words", [
    (b"\x01\x02binary", 1003, "message", "binary frames"),
    ("{not json", 1007, "message", "invalid JSON at line 1 column 2"),
    ('{"type": "input", "heave": ' + "[" * 500 + "]" * 500 + "}", 1008, "message", "nested 501 levels"),
    ('{"type": "input", "heave": 1' + "0" * 309 + "}", 1008, "message", "310 characters long"),
    ('{"type": "rate", "hz": 1' + "0" * 309 + "}", 1008, "message", "310 characters long"),
], ids=["binary", "not-json", "deep", "big-input", "big-rate"])
def test_websocket_frames_it_cannot_take_get_a_reason_and_a_close_code(station, frame, code, field, words):
    with connect(station.ws_url("pilot", name="fuzzer")) as ws:
        assert json.loads(ws.recv(timeout=5))["type"] == "hello"
        ws.send(frame)
        err = recv_type(ws, "error")
        assert err["detail"][0]["field"] == field and words in err["detail"][0]["msg"]
        with pytest.raises(ConnectionClosed):
            while True:
                ws.recv(timeout=5)
        assert ws.close_code == code
    deadline = time.monotonic() + 5
    while f"closed with {code}" not in station.output():
        assert time.monotonic() < deadline, station.output()[-2000:]
        time.sleep(0.05)
    # an ordinary out-of-range value is only answered
    with connect(station.ws_url("pilot", name="clumsy")) as ws:
        json.loads(ws.recv(timeout=5))
        ws.send(json.dumps({"type": "rate", "hz": 1e6}))
        assert recv_type(ws, "error")["detail"][0]["field"] == "hz"
        assert recv_type(ws, "telemetry")["type"] == "telemetry"


# --- slow clients and connection counts ----------------------------------------------------------------

def read_until_closed(sock) -> bytes:
    sock.settimeout(20)
    out = b""
    while True:
        chunk = sock.recv(4096)
        if not chunk:
            return out
        out += chunk


def test_slow_headers_and_slow_bodies_are_cut_off():
    s = StationProcess("--client-timeout", "0.5", time_scale=10.0)
    try:
        with socket.create_connection(("127.0.0.1", s.port)) as sock:
            sock.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n")  # never finishes its headers
            got = read_until_closed(sock)
        assert got.startswith(b"HTTP/1.1 408 ")
        with socket.create_connection(("127.0.0.1", s.port)) as sock:
            sock.sendall(f"PUT /api/v1/setpoint HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {s.token}\r\n"
                         "Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"depth_m\"".encode())
            got = read_until_closed(sock)
        assert got.startswith(b"HTTP/1.1 408 ")
        assert "request headers not complete within 0.5 s" in s.output()
        assert "request body not complete within 1.5 s" in s.output()
        assert s.client.get("/api/v1/health").status_code == 200
    finally:
        s.stop()


def test_one_address_holds_a_bounded_number_of_connections(station):
    from gcs.server.api.connection_guard import MAX_PER_ADDRESS

    socks = [socket.create_connection(("127.0.0.1", station.port)) for _ in range(MAX_PER_ADDRESS)]
    try:
        extra = socket.create_connection(("127.0.0.1", station.port))
        assert read_until_closed(extra) == b""  # closed at once, nothing served
        extra.close()
        socks[0].sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        assert read_until_closed(socks[0]).startswith(b"HTTP/1.1 200 ")
    finally:
        for sk in socks:
            sk.close()
    deadline = time.monotonic() + 10
    while True:  # the slots come back as the sockets close
        try:
            if station.client.get("/api/v1/health").status_code == 200:
                break
        except httpx.TransportError:
            pass
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert "at most 128 per address" in station.output()
