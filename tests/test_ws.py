"""The telemetry websocket against a real server: stream, decimation, pilot input, fan-out."""

import base64
import json
import os
import socket
import time

import pytest
from websockets.sync.client import connect

from gcs.offline.bench.launch import StationProcess
from tests.stations import running

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=20.0)


def ws_url(station, role="observer"):
    return station.ws_url(role)


def telemetry(ws, n, timeout=10.0):
    out = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=timeout))
        if msg["type"] == "telemetry":
            out.append(msg["data"])
    return out


def test_first_message_is_hello_with_role_and_control(station):
    with connect(ws_url(station)) as ws:
        hello = json.loads(ws.recv(timeout=5))
    assert hello["type"] == "hello" and hello["role"] == "observer"
    assert hello["client_id"].startswith("ws-") and set(hello["control"]) == {"holder", "you_hold"}


def dropped(status) -> int:
    """Telemetry counted as dropped on its way to the websocket clients connected now: by the
    control process (the server did not read in time) and by the hub (a client did not)."""
    return status["telemetry_dropped"] + status["control_process"]["telemetry_dropped"]


def test_stream_carries_every_tick_in_order_and_counts_what_it_drops(station):
    # 400 ticks/s on a shared 2-core machine: a sample may be dropped (never delayed, never
    # reordered), and then it is counted
    with connect(ws_url(station)) as ws:
        telemetry(ws, 1)
        before = dropped(station.client.get("/api/v1/status").json())
        samples = telemetry(ws, 100)
        after = dropped(station.client.get("/api/v1/status").json())
    seqs = [s["seq"] for s in samples]
    assert all(b > a for a, b in zip(seqs, seqs[1:], strict=False)), "in tick order, no repeats"
    missing = seqs[-1] - seqs[0] + 1 - len(seqs)
    assert missing <= after - before, f"{missing} samples missing, {after - before} counted as dropped"
    for a, b in zip(samples, samples[1:], strict=False):  # on the 20 Hz vehicle grid
        assert round(b["t"] - a["t"], 9) == pytest.approx(0.05 * (b["seq"] - a["seq"]))
    assert all(s["wall_time"] > 1e9 for s in samples)


def test_client_may_ask_for_a_lower_rate(station):
    with connect(ws_url(station)) as ws:
        ws.send(json.dumps({"type": "rate", "hz": 5}))
        # samples sent before the request landed come at the full rate (how many depends on how
        # busy the machine is): the request has landed once two samples are 0.2 s apart
        prev = telemetry(ws, 1)[0]
        for _ in range(400):
            (nxt,) = telemetry(ws, 1)
            if round(nxt["t"] - prev["t"], 6) == 0.2:
                break
            prev = nxt
        samples = [nxt, *telemetry(ws, 20)]
    dts = [round(b["t"] - a["t"], 6) for a, b in zip(samples, samples[1:], strict=False)]
    assert set(dts) == {0.2}


def test_status_arrives_about_once_a_second(station):
    with connect(ws_url(station)) as ws:
        t0 = time.monotonic()
        while True:
            msg = json.loads(ws.recv(timeout=5))
            if msg["type"] == "status":
                break
        assert time.monotonic() - t0 < 2.5
        assert msg["data"]["link"]["kind"] == "sim"


def test_pilot_input_flies_and_goes_neutral_when_it_stops(station):
    c = station.client
    c.post("/api/v1/arm")
    c.put("/api/v1/modes", json={"auto_depth": False, "auto_heading": False})
    try:
        with connect(ws_url(station, "pilot")) as ws:
            hello = json.loads(ws.recv(timeout=5))
            assert hello["type"] == "hello" and hello["role"] == "pilot"
            # the REST client took the lease when it armed: this pilot must take over
            assert hello["control"]["you_hold"] is False
            r = c.post("/api/v1/control/take", headers={"X-GCS-Client": hello["client_secret"]})
            assert r.json()["you_hold"] is True
            for _ in range(10):
                sent_at = time.time()
                ws.send(json.dumps({"type": "input", "surge": 0.0, "sway": 0.0, "heave": 1.0, "yaw": 0.25}))
                time.sleep(0.05)
            s = station.client.get("/api/v1/telemetry").json()
            assert s["tau_heave_n"] == pytest.approx(64.8)
            assert s["tau_yaw_nm"] == pytest.approx(0.25 * 8.64)
            # no more input: the manual axes go neutral, and not before the 0.5 s pilot timeout
            # has run from when the loop applied the last input (which is after it was sent)
            s = station.wait_for(lambda s: s["tau_heave_n"] == 0.0, timeout=5)
            assert s["wall_time"] - sent_at >= 0.5 - 1e-3
            ws.send(json.dumps({"type": "input", "heave": 3.0}))
            err = None
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:  # past the telemetry buffered while we waited
                msg = json.loads(ws.recv(timeout=5))
                if msg["type"] == "error":
                    err = msg
                    break
            assert err["detail"][0]["field"] == "heave" and "[-1.0, 1.0]" in err["detail"][0]["msg"]
    finally:
        c.post("/api/v1/disarm")


def stalled_client(port: int, token: str) -> socket.socket:
    """A websocket client that completes the handshake and then never reads again."""
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (f"GET /api/v1/ws?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
         f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(1)
    assert head.startswith(b"HTTP/1.1 101")
    return s


def test_a_stalled_client_does_not_slow_the_others():
    # 1000 ticks/s: the stalled sockets' kernel buffers (a few MB on loopback) fill in seconds
    station = StationProcess(time_scale=50.0)
    stalled = [stalled_client(station.port, station.observer_token) for _ in range(3)]
    try:
        deadline = time.monotonic() + 30
        while station.client.get("/api/v1/status").json()["telemetry_dropped"] == 0:
            assert time.monotonic() < deadline, "the stalled clients never filled their queues"
            time.sleep(0.2)
        with connect(ws_url(station)) as ws:
            before = station.client.get("/api/v1/status").json()
            samples = telemetry(ws, 2000, timeout=30)
    finally:
        for s in stalled:
            s.close()
        station.stop()
    seqs = [s["seq"] for s in samples]
    assert len(seqs) == 2000  # the live client was served all along
    assert all(b > a for a, b in zip(seqs, seqs[1:], strict=False))
    # while the stalled ones were connected, dropping their oldest (the server's websocket
    # ping closes them about 10 s after they stopped answering)
    assert before["clients"] == 4 and before["telemetry_dropped"] > 0
