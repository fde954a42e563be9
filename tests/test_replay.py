"""Replay through a real `gcs run`: the websocket carries the recorded samples (compared with the
file read back by the mcap library), seek and step land on the right sample, commands are
refused, and the live loop keeps flying and recording meanwhile. Also `gcs replay FILE`."""

import json
import subprocess
import sys
import time

import httpx
import pytest
from websockets.sync.client import connect

from gcs.offline.bench.launch import ROOT, free_port
from gcs.recording import schemas
from gcs.shared.telemetry import FIELDS
from tests.recording_files import fly_a_dive, read_dive, wait_for_dives

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station(recording_station):
    return recording_station


@pytest.fixture(scope="module")
def dive(station, folder):
    rid = fly_a_dive(station, vehicle_seconds=3.0)
    d = read_dive(folder / f"{rid}.mcap")
    return rid, [m for _, _, m in d["messages"][schemas.TELEMETRY]]


@pytest.fixture()
def replaying(station, dive):
    rid, _ = dive
    r = station.client.post("/api/v1/replay", json={"recording": rid})
    assert r.status_code == 200, r.text
    yield r.json()["replay"]
    station.client.delete("/api/v1/replay")


def ws_url(station):
    return station.ws_url()


def replay_samples(ws, n, timeout=10.0, until=None):
    """The next n recorded samples the websocket carries (live ones are skipped)."""
    out = []
    deadline = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < deadline:
        msg = json.loads(ws.recv(timeout=timeout))
        if msg["type"] == "telemetry" and msg.get("mode") == "replay":
            if until is None or until(msg["data"]):
                out.append(msg["data"])
    assert len(out) == n, f"got {len(out)} of {n} replayed samples"
    return out


def recorded(sample: dict) -> dict:
    return {k: sample[k] for k in FIELDS}


def control(station, **body):
    r = station.client.post("/api/v1/replay/control", json=body)
    assert r.status_code == 200, r.text
    return r.json()["replay"]


def test_replay_streams_the_recorded_values_in_order(station, dive, replaying):
    _, tel = dive
    assert replaying["duration_s"] == pytest.approx(tel[-1]["t"] - tel[0]["t"])
    assert replaying["samples"] == len(tel) and replaying["playing"] is False
    with connect(ws_url(station)) as ws:
        control(station, action="speed", speed=8)
        control(station, action="seek", time_s=0.0)
        first = replay_samples(ws, 1)[0]
        assert recorded(first) == tel[0]
        assert first["replay"]["time_s"] == 0.0
        assert control(station, action="play")["playing"] is True
        got = replay_samples(ws, len(tel) - 1, until=lambda s: s["replay"]["playing"])
    assert [recorded(s) for s in got] == tel[1:]  # every sample, exactly as recorded
    st = station.client.get("/api/v1/replay").json()
    assert st["mode"] == "replay" and st["replay"]["ended"] is True and st["replay"]["playing"] is False
    status = station.client.get("/api/v1/status").json()
    assert status["mode"] == "replay" and status["replay"]["recording"] == replaying["recording"]


def test_seek_lands_on_the_sample_at_or_before_the_time(station, dive, replaying):
    _, tel = dive
    t0 = tel[0]["t"]
    with connect(ws_url(station)) as ws:
        for target in (1.234, 1.25, 0.0, tel[-1]["t"] - t0):
            state = control(station, action="seek", time_s=target)
            want = max((s for s in tel if s["t"] - t0 <= target + 1e-9), key=lambda s: s["t"])
            assert state["t"] == want["t"] and state["seq"] == want["seq"]
            assert state["time_s"] == pytest.approx(want["t"] - t0, abs=1e-6)
            shown = replay_samples(ws, 1, until=lambda s, w=want: s["seq"] == w["seq"])[0]
            assert recorded(shown) == want
    r = station.client.post("/api/v1/replay/control", json={"action": "seek", "time_s": 1e6})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "time_s"


def test_step_moves_exactly_one_sample(station, dive, replaying):
    _, tel = dive
    t0 = tel[0]["t"]
    start = control(station, action="seek", time_s=1.0)
    i = next(k for k, s in enumerate(tel) if s["seq"] == start["seq"])
    with connect(ws_url(station)) as ws:
        for k in (1, 2, 3):
            state = control(station, action="step", n=1)
            assert state["seq"] == tel[i + k]["seq"] and state["playing"] is False
            assert state["time_s"] == pytest.approx(tel[i + k]["t"] - t0, abs=1e-6)
            shown = replay_samples(ws, 1, until=lambda s, k=k: s["seq"] == tel[i + k]["seq"])[0]
            assert recorded(shown) == tel[i + k]
        assert control(station, action="step", n=-1)["seq"] == tel[i + 2]["seq"]
        assert control(station, action="step", n=-2)["seq"] == tel[i]["seq"]


def test_speed_and_actions_are_checked(station, replaying):
    for v in (0.25, 16):
        assert control(station, action="speed", speed=v)["speed"] == v
    for v in (0.2, 17, None):
        r = station.client.post("/api/v1/replay/control", json={"action": "speed", "speed": v})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "speed"
    r = station.client.post("/api/v1/replay/control", json={"action": "rewind"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "action"


def test_commands_are_refused_during_replay_but_disarm(station, replaying):
    c = station.client
    assert c.post("/api/v1/arm").status_code == 409
    assert c.put("/api/v1/setpoint", json={"depth_m": 0.2}).status_code == 409
    assert c.put("/api/v1/modes", json={"auto_depth": True}).status_code == 409
    assert c.post("/api/v1/sim/disturbance", json={}).status_code == 409
    assert c.post("/api/v1/disarm").status_code == 200  # stopping the thrusters always works
    assert c.get("/api/v1/status").json()["armed"] is False
    with connect(station.ws_url("pilot")) as ws:
        hello = json.loads(ws.recv(timeout=5))
        assert c.post("/api/v1/control/take", headers={"X-GCS-Client": hello["client_secret"]}).status_code == 200
        ws.send(json.dumps({"type": "input", "heave": 0.5}))
        deadline = time.monotonic() + 5
        while True:
            msg = json.loads(ws.recv(timeout=5))
            if msg["type"] == "error":
                break
            assert time.monotonic() < deadline
    assert "replay" in msg["detail"][0]["msg"]


def test_live_loop_keeps_flying_and_recording_during_replay(station, dive, folder):
    rid, _ = dive
    c = station.client
    c.post("/api/v1/arm")  # a live dive starts ...
    live_id = next(r["id"] for r in wait_for_dives(c, lambda rows: any(r["active"] for r in rows)) if r["active"])
    assert c.post("/api/v1/replay", json={"recording": rid}).status_code == 200  # ... and replay begins
    ticks0 = c.get("/api/v1/status").json()["loop"]["ticks"]
    control(station, action="speed", speed=16)
    control(station, action="play")
    with connect(ws_url(station)) as ws:
        replay_samples(ws, 20)
    deadline = time.monotonic() + 20  # the live loop goes on ticking behind the replay
    while (st := c.get("/api/v1/status").json())["loop"]["ticks"] <= ticks0 + 50:
        assert time.monotonic() < deadline, "the live loop stopped during replay"
        time.sleep(0.05)
    assert st["armed"] is True
    assert st["recording"]["active"] == live_id
    assert c.get("/api/v1/telemetry").json()["armed"] is True  # REST telemetry stays live
    assert c.delete("/api/v1/replay").json()["mode"] == "live"
    with connect(ws_url(station)) as ws:  # live again: the stream has no replay in it
        for _ in range(5):
            msg = json.loads(ws.recv(timeout=5))
            if msg["type"] == "telemetry":  # (status may be cached for up to 0.5 s)
                assert "replay" not in msg["data"] and msg.get("mode") != "replay"
    c.post("/api/v1/disarm")
    wait_for_dives(c, lambda rows: any(r["id"] == live_id and r["complete"] for r in rows))
    tel = [m for _, _, m in read_dive(folder / f"{live_id}.mcap")["messages"][schemas.TELEMETRY]]
    assert len(tel) == round((tel[-1]["t"] - tel[0]["t"]) * 20.0) + 1  # not a tick missing
    assert [m["seq"] for m in tel] == list(range(tel[0]["seq"], tel[0]["seq"] + len(tel)))


def test_replay_refuses_the_dive_being_recorded_and_unknown_dives(station):
    c = station.client
    c.post("/api/v1/arm")
    try:
        live_id = next(r["id"] for r in wait_for_dives(c, lambda rows: any(r["active"] for r in rows))
                       if r["active"])
        assert c.post("/api/v1/replay", json={"recording": live_id}).status_code == 409
    finally:
        c.post("/api/v1/disarm")
    assert c.post("/api/v1/replay", json={"recording": "no-such-dive"}).status_code == 404
    assert c.post("/api/v1/replay/control", json={"action": "play"}).status_code == 409  # live


def test_gcs_replay_opens_a_file_directly(dive, folder, tmp_path):
    rid, tel = dive
    copy = tmp_path / "elsewhere.mcap"
    copy.write_bytes((folder / f"{rid}.mcap").read_bytes())
    port = free_port()
    log = open(tmp_path / "replay.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", "replay", str(copy), "--port", str(port),
                             "--no-view", "--no-foxglove", "--token", "replay-pilot-token"], cwd=ROOT, stdout=log,
                            stderr=subprocess.STDOUT)
    try:
        c = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=5,
                         headers={"Authorization": "Bearer replay-pilot-token"})
        deadline = time.monotonic() + 30
        while True:
            assert proc.poll() is None, (tmp_path / "replay.log").read_text()
            try:
                if c.get("/api/v1/health").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline
            time.sleep(0.05)
        r = c.get("/api/v1/replay").json()
        assert r["mode"] == "replay" and r["replay"]["replay_only"] is True
        assert r["replay"]["file"] == "elsewhere.mcap" and r["replay"]["samples"] == len(tel)
        assert recorded(r["sample"]) == tel[0]
        assert c.delete("/api/v1/replay").status_code == 409  # nothing live to go back to
        assert c.post("/api/v1/arm").status_code == 409
        assert c.get("/api/v1/recordings").json() == []
        assert c.get("/api/v1/status").json()["recording"] is None
        state = c.post("/api/v1/replay/control", json={"action": "seek", "time_s": 2.0}).json()["replay"]
        assert state["t"] == max(s["t"] for s in tel if s["t"] - tel[0]["t"] <= 2.0 + 1e-9)
        c.close()
    finally:
        proc.terminate()
        proc.wait(10)
        log.close()
    assert "replaying" in (tmp_path / "replay.log").read_text()
