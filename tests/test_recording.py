"""Dive recording through a real `gcs run`: the files read back with the mcap library, the REST
API over them, a `kill -9` mid-dive and the recovery on the next start, an unusable folder."""

import csv
import io
import json
import math
import signal
import time

import pytest
from websockets.sync.client import connect

from gcs.offline.bench.launch import StationProcess
from gcs.recording import schemas
from gcs.shared.telemetry import FIELDS
from tests.recording_files import fly_a_dive, foxglove_compatible, read_dive, validator, wait_for_dives

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station(recording_station):
    return recording_station


@pytest.fixture(scope="module")
def dive(station, folder):
    """One dive with every kind of command in it; returns (id, what the file holds)."""
    c = station.client
    c.post("/api/v1/arm")
    c.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    c.put("/api/v1/setpoint", json={"depth_m": 0.3})
    c.post("/api/v1/trajectory", json={"yaw_deg": [[1.0, 0.0], [3.0, 25.0]]})
    c.put("/api/v1/gains/depth", json={"b_p": 30.0, "d_p": None, "mu_p": 1.0, "b_d": 6.0, "d_d": 0.3, "mu_d": 0.5})
    c.post("/api/v1/sim/disturbance", json={"buoyancy_n": 2.0})
    with connect(station.ws_url("pilot")) as ws:
        hello = json.loads(ws.recv(timeout=5))  # a pilot's dashboard takes control to fly by hand
        c.post("/api/v1/control/take", headers={"X-GCS-Client": hello["client_secret"]})
        ws.send(json.dumps({"type": "rate", "hz": 1}))  # this client does not read the stream
        ws.send(json.dumps({"type": "input", "surge": 0.5}))
        time.sleep(0.1)
    t0 = c.get("/api/v1/telemetry").json()["t"]
    active = wait_for_dives(c, lambda rows: any(r["active"] for r in rows))
    rid = next(r["id"] for r in active if r["active"])
    assert c.delete(f"/api/v1/recordings/{rid}").status_code == 409  # being recorded
    assert c.get(f"/api/v1/recordings/{rid}/mcap").status_code == 409
    station.wait_for(lambda s: s["t"] >= t0 + 4.0)
    c.post("/api/v1/disarm")
    wait_for_dives(c, lambda rows: any(r["id"] == rid and r["complete"] for r in rows))
    c.post("/api/v1/sim/disturbance", json={})
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    return rid, read_dive(folder / f"{rid}.mcap")


def test_every_armed_tick_is_recorded_once(dive):
    rid, d = dive
    tel = [m for _, _, m in d["messages"][schemas.TELEMETRY]]
    rate = float(d["metadata"]["dive"]["rate_hz"])
    duration = tel[-1]["t"] - tel[0]["t"]
    # the simulator advances exactly one period per tick, so a dive without gaps holds
    # duration x rate + 1 samples (both ends included)
    assert len(tel) == round(duration * rate) + 1
    assert [m["seq"] for m in tel] == list(range(tel[0]["seq"], tel[0]["seq"] + len(tel)))
    assert all(m["armed"] for m in tel)  # the dive is the armed period, no more, no less
    assert d["summary"].statistics.channel_message_counts  # indexed, with statistics
    # log_time is vehicle time placed at the first tick's wall clock
    log0 = d["messages"][schemas.TELEMETRY][0][0]
    assert log0 == pytest.approx(tel[0]["wall_time"] * 1e9, abs=1e3)
    for (log, _, m) in d["messages"][schemas.TELEMETRY]:
        assert log - log0 == pytest.approx((m["t"] - tel[0]["t"]) * 1e9, abs=1e3)


def test_schemas_describe_every_message_and_foxglove_can_read_them(dive):
    _, d = dive
    # no mission flew in this dive; the scene's channels beside the dive's own (their own test:
    # tests/test_foxglove_live.py)
    scene = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate", "/log": "foxglove.Log"}
    assert set(d["schemas"]) == set(schemas.TOPICS) - {schemas.MISSION} | set(scene)
    for topic, name in scene.items():
        assert d["schemas"].pop(topic) == ("protobuf", "protobuf", name)
    for topic, (msg_enc, schema_enc, schema) in d["schemas"].items():
        assert (msg_enc, schema_enc) == ("json", "jsonschema")
        foxglove_compatible(schema, topic)
        v = validator(schema)
        for _, _, m in d["messages"][topic]:
            v.validate(m)
    tel_schema = d["schemas"][schemas.TELEMETRY][2]
    assert list(tel_schema["properties"]) == list(FIELDS)  # generated from gcs/shared/telemetry.py
    assert "[m]" in tel_schema["properties"]["depth_m"]["description"]
    # and the check bites: a wrong type is refused
    bad = dict(d["messages"][schemas.TELEMETRY][0][2], depth_m="deep")
    with pytest.raises(Exception, match="deep"):
        validator(tel_schema).validate(bad)


def test_commands_gains_and_disturbances_are_in_the_dive(dive):
    _, d = dive
    cmds = [m["command"] for _, _, m in d["messages"][schemas.COMMANDS]]
    assert cmds[0] == "arm" and cmds[-1] == "disarm"
    for name in ("set_modes", "set_setpoint", "set_trajectory", "set_pilot_input"):
        assert name in cmds
    setpoint = next(m for _, _, m in d["messages"][schemas.COMMANDS] if m["command"] == "set_setpoint")
    assert setpoint["args"]["depth_m"] == 0.3
    traj = next(m for _, _, m in d["messages"][schemas.COMMANDS] if m["command"] == "set_trajectory")
    assert traj["args"]["yaw_deg"] == [[1.0, 0.0], [3.0, 25.0]]
    gains = [m for _, _, m in d["messages"][schemas.GAINS]]
    assert gains[0]["source"] == "dive start" and gains[-1]["source"] == "command"
    assert gains[-1]["depth"]["b_p"] == 30.0 and gains[-1]["depth"]["d_p"] is None
    dist = [m for _, _, m in d["messages"][schemas.DISTURBANCE]]
    assert dist[0]["source"] == "dive start" and dist[-1]["buoyancy_n"] == 2.0
    # every message lies within the dive, in the same time base
    start = d["messages"][schemas.TELEMETRY][0][0]
    end = d["messages"][schemas.TELEMETRY][-1][0]
    for topic, msgs in d["messages"].items():
        assert all(start <= log <= end for log, _, _ in msgs), topic
    meta = d["metadata"]["dive"]
    for key in ("vehicle", "link", "software_version", "start", "rate_hz", "time_scale"):
        assert meta[key], key
    assert meta["vehicle"] == "l2rov" and meta["link"] == "sim"


def test_list_and_details(station, dive):
    rid, d = dive
    c = station.client
    row = next(r for r in c.get("/api/v1/recordings").json() if r["id"] == rid)
    assert {"id", "start", "duration_s", "max_depth_m", "size_bytes", "recovered"} <= set(row)
    tel = [m for _, _, m in d["messages"][schemas.TELEMETRY]]
    assert row["duration_s"] == pytest.approx(tel[-1]["t"] - tel[0]["t"])
    assert row["max_depth_m"] == pytest.approx(max(m["depth_m"] for m in tel))
    assert row["recovered"] is False and row["active"] is False
    assert row["size_bytes"] == (station.client.get(f"/api/v1/recordings/{rid}/mcap").num_bytes_downloaded)
    info = c.get(f"/api/v1/recordings/{rid}").json()
    s = info["summary"]
    assert s["mean_depth_m"] == pytest.approx(sum(m["depth_m"] for m in tel) / len(tel))
    on = [m for m in tel if m["auto_depth"]]
    assert s["rmse"]["depth_m"] == pytest.approx(math.sqrt(sum(m["depth_err_m"] ** 2 for m in on) / len(on)))
    assert s["int"]["depth"]["samples"] == pytest.approx(sum(abs(m["tau_heave_n"]) for m in on))
    assert info["metadata"]["vehicle"] == "l2rov" and info["recovery"] is None
    prof = c.get(f"/api/v1/recordings/{rid}/profile", params={"points": 20}).json()
    assert 2 <= prof["points"] <= 20 and max(prof["max_depth_m"]) == pytest.approx(row["max_depth_m"])


def test_mcap_download_is_the_file(station, dive, folder):
    rid, _ = dive
    r = station.client.get(f"/api/v1/recordings/{rid}/mcap")
    assert r.status_code == 200 and r.content == (folder / f"{rid}.mcap").read_bytes()


def test_csv_round_trips(station, dive):
    rid, d = dive
    r = station.client.get(f"/api/v1/recordings/{rid}/csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(r.text)))
    head, body = rows[0], rows[1:]
    assert head[:4] == ["t [s]", "wall_time [s]", "seq", "depth_m [m]"]
    assert [h for h in head if h.startswith("thrust_n")] == [f"thrust_n_{i} [N]" for i in range(6)]
    props = d["schemas"][schemas.TELEMETRY][2]["properties"]
    recorded = [m for _, _, m in d["messages"][schemas.TELEMETRY]]
    assert len(body) == len(recorded)
    for line, m in zip(body, recorded, strict=True):
        cells = dict(zip(head, line, strict=True))
        for name, (unit, _) in FIELDS.items():
            col = f"{name} [{unit}]" if unit else name
            kind = props[name]["type"]
            if kind == "array":
                got = [float(cells[f"{name}_{i} [{unit}]"]) for i in range(6)]
            elif kind == "boolean":
                got = cells[col] == "1"
            elif kind == "integer":
                got = int(cells[col])
            else:
                got = float(cells[col])
            assert got == m[name], name  # exact: floats are written to round-trip


def test_bad_ids_are_refused_by_name_and_unknown_ones_are_404(station):
    c = station.client
    for bad in ("%2E%2E", "..x", "dive.mcap", "a b", "x" * 101):
        r = c.get(f"/api/v1/recordings/{bad}")
        assert r.status_code == 422, bad
        assert r.json()["detail"][0]["field"] == "id"
    assert c.get("/api/v1/recordings/%2E%2E%2Fetc%2Fpasswd").status_code in (404, 422)
    for path in ("", "/mcap", "/csv", "/profile"):
        assert c.get(f"/api/v1/recordings/no-such-dive{path}").status_code == 404
    assert c.delete("/api/v1/recordings/no-such-dive").status_code == 404
    r = c.post("/api/v1/replay", json={"recording": "../x"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "recording"


def test_delete(station, folder):
    rid = fly_a_dive(station, vehicle_seconds=0.5)
    assert (folder / f"{rid}.mcap").exists()
    assert station.client.delete(f"/api/v1/recordings/{rid}").json() == {"deleted": rid}
    assert not (folder / f"{rid}.mcap").exists()
    assert station.client.get(f"/api/v1/recordings/{rid}").status_code == 404


def test_kill_9_mid_dive_loses_at_most_half_a_second(tmp_path):
    s = StationProcess("--recordings", str(tmp_path), "--orphan-timeout", "2", time_scale=1.0)
    try:
        c = s.client
        c.post("/api/v1/arm")
        c.put("/api/v1/modes", json={"auto_depth": True})
        c.put("/api/v1/setpoint", json={"depth_m": 0.3})
        rid = next(r["id"] for r in wait_for_dives(c, lambda rows: any(r["active"] for r in rows)))
        deadline = time.monotonic() + 2.6  # not a multiple of the flush period
        last = None
        while time.monotonic() < deadline:
            last = c.get("/api/v1/telemetry").json()
            time.sleep(0.02)
        killed_at = time.time()
        s.proc.send_signal(signal.SIGKILL)
        s.proc.wait(5)
    finally:
        s.stop()
    assert not (tmp_path / f"{rid}.mcap").read_bytes().endswith(b"\x89MCAP0\r\n")  # truncated
    s = StationProcess("--recordings", str(tmp_path), time_scale=1.0)
    try:
        row = next(r for r in s.client.get("/api/v1/recordings").json() if r["id"] == rid)
        info = s.client.get(f"/api/v1/recordings/{rid}").json()
    finally:
        s.stop()
    assert row["recovered"] is True and row["complete"] is True
    assert info["recovery"]["recovered"] is True
    d = read_dive(tmp_path / f"{rid}.mcap")  # complete and indexed again
    assert "recovery" in d["metadata"]
    tel = [m for _, _, m in d["messages"][schemas.TELEMETRY]]
    assert tel[-1]["t"] >= last["t"] - 0.5, (tel[-1]["t"], last["t"])  # vehicle time
    assert tel[-1]["wall_time"] >= killed_at - 0.5, (tel[-1]["wall_time"], killed_at)  # wall time
    assert [m["seq"] for m in tel] == list(range(tel[0]["seq"], tel[0]["seq"] + len(tel)))  # no hole
    assert d["messages"][schemas.COMMANDS][0][2]["command"] == "arm"
    assert row["duration_s"] == pytest.approx(tel[-1]["t"] - tel[0]["t"])


def test_an_unusable_folder_is_an_alarm_and_the_loop_keeps_flying(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    s = StationProcess("--recordings", str(blocker / "recordings"), time_scale=10.0)
    try:
        c = s.client
        deadline = time.monotonic() + 10
        while True:
            st = c.get("/api/v1/status").json()
            codes = {a["code"] for a in st["alarms"]}
            if "recording_failed" in codes:
                break
            assert time.monotonic() < deadline, st["alarms"]
            time.sleep(0.05)
        assert st["recording"]["ok"] is False and "not writable" in st["recording"]["error"]
        c.post("/api/v1/arm")
        t0 = c.get("/api/v1/telemetry").json()["t"]
        s.wait_for(lambda x: x["t"] >= t0 + 2.0 and x["armed"])
        st = c.get("/api/v1/status").json()
        assert "recording_failed" in {a["code"] for a in st["alarms"]}
        assert st["armed"] is True and st["loop"]["ticks"] > 0
        assert c.get("/api/v1/recordings").json() == []
        c.post("/api/v1/disarm")
    finally:
        s.stop()
