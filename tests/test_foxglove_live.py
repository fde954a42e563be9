"""The Foxglove port of a real `gcs run`, driven by Foxglove's own protocol client
(@foxglove/ws-protocol, web/tests/foxglove/client.mjs): what is advertised and decoded, the
parameters a pilot sets and an observer cannot, the tokens, and the scene recorded in a dive."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from websockets.sync.client import connect as ws_connect

from gcs.recording import schemas
from gcs.shared.telemetry import FIELDS
from tests.foxglove_decode import message_class, schema_problems
from tests.stations import reset, running

pytestmark = pytest.mark.station
ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "web" / "tests" / "foxglove" / "client.mjs"
SCENE_TOPICS = {"/tf": "foxglove.FrameTransforms", "/scene": "foxglove.SceneUpdate", "/log": "foxglove.Log"}


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rec")
    for s in running("--recordings", str(folder), foxglove=True, time_scale=2.0):
        s.recordings = folder
        yield s


@pytest.fixture(autouse=True)
def clean(station):
    reset(station.client)
    release(station)
    yield


def release(station) -> None:
    """A REST command holds the lease for 10 s (a script's): let it go for the Foxglove client."""
    assert station.client.post("/api/v1/control/release").status_code == 200


def foxglove(station, plan: dict, token: str | None = "pilot") -> dict:
    """Run the protocol client with ``plan``; ``token``: pilot, observer, None or a literal."""
    tok = {"pilot": station.token, "observer": station.observer_token}.get(token, token) if token else None
    url = f"ws://127.0.0.1:{station.foxglove_port}/" + (f"?token={tok}" if tok else "")
    r = subprocess.run(["node", str(CLIENT), url, json.dumps(plan)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert not out.get("timeout"), out
    return out


def test_a_client_is_advertised_every_dive_channel_and_the_scene_and_decodes_them(station):
    out = foxglove(station, {"subscribe": ["/telemetry", "/tf", "/scene"], "count": 12})  # 12 scenes: 1.2 s
    assert out["serverInfo"]["capabilities"] == ["parameters", "parametersSubscribe"]
    channels = {c["topic"]: c for c in out["channels"]}
    assert set(channels) == set(schemas.SCHEMAS) | set(SCENE_TOPICS)
    for topic, schema in schemas.SCHEMAS.items():
        assert (channels[topic]["encoding"], channels[topic]["schemaName"], channels[topic]["schemaEncoding"]) == (
            "json", schema["title"], "jsonschema")
    for topic, name in SCENE_TOPICS.items():
        assert (channels[topic]["encoding"], channels[topic]["schemaName"]) == ("protobuf", name)
    tel = out["messages"]["/telemetry"]
    assert [set(m) for m in tel] == [set(FIELDS)] * 12
    assert tel[1]["seq"] > tel[0]["seq"]
    # the scene decoded from its own descriptor passes Foxglove's published schemas
    assert out["problems"] == {"/tf": [], "/scene": []}
    tf = out["messages"]["/tf"][0]["transforms"]
    assert [(t["parent_frame_id"], t["child_frame_id"]) for t in tf] == [
        ("world", "ned"), ("ned", "vehicle"), ("ned", "reference")]
    scenes = [{e["id"]: e for e in m["entities"]} for m in out["messages"]["/scene"]]
    # the vehicle and its reference in every scene, the pool (which never moves) once a second
    assert all({"vehicle", "reference"} <= set(s) for s in scenes)
    assert 1 <= sum("pool" in s for s in scenes) <= 2
    assert len(scenes[0]["vehicle"]["cylinders"]) == 6  # the L2ROV's six thrusters


def test_the_pilot_sets_a_gain_as_a_parameter_and_rest_reads_it(station):
    out = foxglove(station, {"set": [{"name": "gains.depth.b_p", "value": 1e9, "id": "too-big"},
                                     {"name": "gains.depth.b_p", "value": 25.0, "id": "ok"},
                                     {"name": "gains.heave.b_p", "value": 1.0, "id": "unknown"}],
                             "get": ["gains.depth.b_p", "gains.depth.d_p", "modes.auto_depth"]})
    status = {s.get("id"): s for s in out["statuses"]}
    assert status["too-big"]["level"] == 2
    assert "gains.depth.b_p = 1000000000.0 is outside the allowed range [0.001, 10000]" in status["too-big"]["message"]
    assert "'gains.heave.b_p' is no parameter of the station" in status["unknown"]["message"]
    answers = {v["id"]: {p["name"]: p["value"] for p in v["parameters"]} for v in out["parameterValues"]}
    assert answers["ok"] == {"gains.depth.b_p": 25.0}
    assert answers["get"] == {"gains.depth.b_p": 25.0, "gains.depth.d_p": 0.05, "modes.auto_depth": False}
    g = station.client.get("/api/v1/gains").json()["depth"]
    assert (g["b_p"], g["d_p"], g["b_d"]) == (25.0, 0.05, 13.0)  # only b_p changed (Case 2 otherwise)
    # the lease went with the client when it disconnected
    deadline = time.monotonic() + 10
    while (holder := station.client.get("/api/v1/control").json()["holder"]) is not None:
        assert holder["via"] == "foxglove" and time.monotonic() < deadline, holder
        time.sleep(0.05)


def test_modes_and_set_points_follow_what_rest_commands(station):
    station.client.put("/api/v1/modes", json={"auto_depth": True})
    station.client.put("/api/v1/setpoint", json={"depth_m": 0.4})
    release(station)
    out = foxglove(station, {"get": ["modes.auto_depth", "modes.auto_heading", "setpoint.depth_m"]})
    assert {p["name"]: p["value"] for p in out["parameterValues"][0]["parameters"]} == {
        "modes.auto_depth": True, "modes.auto_heading": False, "setpoint.depth_m": 0.4}


def test_an_observer_reads_but_cannot_set(station):
    out = foxglove(station, {"subscribe": ["/telemetry"], "set": [{"name": "gains.depth.b_p", "value": 30.0,
                                                                    "id": "s"}]}, token="observer")
    assert len(out["messages"]["/telemetry"]) == 1
    assert out["statuses"] == [{"op": "status", "level": 2, "id": "s",
                                "message": "an observer cannot set parameters: connect with the pilot token"}]
    assert station.client.get("/api/v1/gains").json()["depth"]["b_p"] == 20.0


def test_a_pilot_holding_control_elsewhere_keeps_it(station):
    with ws_connect(station.ws_url("pilot", name="helm")) as dash:
        hello = json.loads(dash.recv(timeout=5))
        assert hello["type"] == "hello"
        out = foxglove(station, {"set": [{"name": "modes.auto_depth", "value": True, "id": "m"}]})
        assert out["statuses"][0]["id"] == "m"
        assert out["statuses"][0]["message"].startswith("control is held by helm (websocket) since ")
        assert station.client.get("/api/v1/modes").json()["auto_depth"] is False


@pytest.mark.parametrize("token", [None, "not-the-token-at-all"])
def test_no_token_no_foxglove(station, token):
    out = foxglove(station, {}, token=token)
    assert out["http_status"] == 401 and out["serverInfo"] is None


def test_a_dive_carries_the_scene_in_foxglove_s_types(station):
    before = set(station.recordings.glob("*.mcap"))
    t0 = station.client.post("/api/v1/arm").json()["t"]
    station.client.put("/api/v1/modes", json={"auto_depth": True})
    station.client.put("/api/v1/setpoint", json={"depth_m": 0.3})
    station.client.post("/api/v1/control/take")  # an event of the dive: control_taken
    station.wait_for(lambda s: s["depth_m"] > 0.1 and s["t"] > t0 + 3.0, timeout=20)  # 3 s: three pools
    station.client.post("/api/v1/control/release")
    station.client.post("/api/v1/disarm")
    deadline = time.monotonic() + 30
    while True:  # the dive closed and compacted: listed, no longer the one being written
        dives = station.client.get("/api/v1/recordings").json()
        new = [p for p in station.recordings.glob("*.mcap") if p not in before]
        if new and dives and not any(d.get("recording") for d in dives):
            break
        assert time.monotonic() < deadline, dives
        time.sleep(0.2)
    path = new[0]
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: (c.message_encoding, summary.schemas[c.schema_id].name) for c in summary.channels.values()}
        assert {t: topics[t] for t in SCENE_TOPICS} == {t: ("protobuf", n) for t, n in SCENE_TOPICS.items()}
        depth_at, tf_at, scenes, logs, raw = {}, {}, [], [], []
        for schema, channel, message in reader.iter_messages():
            if channel.topic in SCENE_TOPICS:
                decoded = message_class(schema.name, schema.data).FromString(message.data)
            if channel.topic == schemas.TELEMETRY:
                depth_at[message.log_time] = json.loads(message.data)["depth_m"]
            elif channel.topic == "/tf":
                tf_at[message.log_time] = {t.child_frame_id: t for t in decoded.transforms}
            elif channel.topic == "/scene":
                scenes.append((message.log_time, {e.id for e in decoded.entities}))
            elif channel.topic == "/log":
                logs.append(decoded)
            if channel.topic in SCENE_TOPICS and len(raw) < 40:
                raw.append((schema.name, schema.data, message.data))
    # a frame tree at every tick, the vehicle at the tick's own depth
    assert set(tf_at) == set(depth_at)
    assert all(tf_at[ns]["vehicle"].translation.z == depth_at[ns] for ns in depth_at)
    # the drawn scene every 0.1 s of vehicle time: one tick in two at 20 Hz
    assert len(scenes) == pytest.approx(len(depth_at) / 2, abs=2)
    times = [ns for ns, _ in scenes]
    assert all(b - a >= 99_000_000 for a, b in zip(times, times[1:], strict=False))
    assert all({"vehicle", "reference"} <= ids for _, ids in scenes)
    # the pool with the first and then every 1 s of vehicle time (20 ticks)
    pools = [ns for ns, ids in scenes if "pool" in ids]
    assert pools[0] == times[0] and len(pools) >= 2
    assert all(b - a == pytest.approx(1e9, abs=1e6) for a, b in zip(pools, pools[1:], strict=False))
    assert "control_taken" in [line.name for line in logs]
    assert schema_problems(raw) == [[]] * len(raw)
