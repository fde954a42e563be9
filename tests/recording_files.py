"""Helpers of the recording tests: read a dive file back with the mcap library, drive a dive."""

from __future__ import annotations

import json
import time
from pathlib import Path

import jsonschema
from mcap.reader import make_reader

from gcs.shared.telemetry import TelemetrySample


def read_dive(path: Path) -> dict:
    """Everything in a dive file, read with the mcap library's seeking reader (which needs the
    summary section, so this also checks that the file is complete and indexed). JSON channels
    are decoded; the scene's protobuf channels (/tf, /scene, /log) are kept as bytes, their
    schema as its name (tests/test_foxglove_live.py decodes them)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, f"{path.name} has no index"
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        messages: dict[str, list] = {}
        schemas = {}
        for schema, channel, m in reader.iter_messages():
            is_json = channel.message_encoding == "json"
            messages.setdefault(channel.topic, []).append(
                (m.log_time, m.publish_time, json.loads(m.data) if is_json else m.data))
            schemas[channel.topic] = (channel.message_encoding, schema.encoding,
                                      json.loads(schema.data) if is_json else schema.name)
    return {"metadata": metadata, "messages": messages, "schemas": schemas, "summary": summary}


def _nullable_to_standard(node):
    """The schemas mark numbers that may be null (non-finite) with ``nullable`` (Foxglove reads
    one type per property); for a standard validator that is ``["number", "null"]``."""
    if isinstance(node, dict):
        out = {k: _nullable_to_standard(v) for k, v in node.items() if k != "nullable"}
        if node.get("nullable"):
            out["type"] = [node["type"], "null"]
        return out
    if isinstance(node, list):
        return [_nullable_to_standard(v) for v in node]
    return node


def validator(schema: dict) -> jsonschema.Draft202012Validator:
    s = _nullable_to_standard(schema)
    jsonschema.Draft202012Validator.check_schema(s)
    return jsonschema.Draft202012Validator(s)


def foxglove_compatible(schema: dict, where: str = "") -> None:
    """What Foxglove's JSON Schema reader needs: every object has ``properties``, every property
    one ``type`` string (no lists)."""
    assert schema.get("type") == "object", where
    assert isinstance(schema.get("properties"), dict), f"{where}: an object needs properties"
    for name, prop in schema["properties"].items():
        assert isinstance(prop.get("type"), str), f"{where}.{name}: type must be one string"
        if prop["type"] == "object":
            foxglove_compatible(prop, f"{where}.{name}")
        if prop["type"] == "array":
            assert isinstance(prop["items"].get("type"), str), f"{where}.{name}[]"


def wait_for_dives(client, predicate, timeout: float = 20.0) -> list[dict]:
    deadline = time.monotonic() + timeout
    rows = None
    while time.monotonic() < deadline:
        rows = client.get("/api/v1/recordings").json()
        if predicate(rows):
            return rows
        time.sleep(0.05)
    raise AssertionError(f"dive list never matched; last {rows}")


def fly_a_dive(station, vehicle_seconds: float = 3.0) -> str:
    """Arm, hold a depth, disarm; returns the id of the dive, once its file is complete."""
    c = station.client
    before = {r["id"] for r in c.get("/api/v1/recordings").json()}
    c.post("/api/v1/arm")
    c.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    c.put("/api/v1/setpoint", json={"depth_m": 0.4, "yaw_deg": 20.0})
    t0 = c.get("/api/v1/telemetry").json()["t"]
    station.wait_for(lambda s: s["t"] >= t0 + vehicle_seconds)
    c.post("/api/v1/disarm")
    rows = wait_for_dives(c, lambda rows: any(r["id"] not in before and r["complete"] for r in rows))
    return next(r["id"] for r in rows if r["id"] not in before)


def sample(i: int, armed: bool = True) -> TelemetrySample:
    """A synthetic tick i (t = i / 20 Hz) for in-process recorder tests."""
    return TelemetrySample(t=i * 0.05, wall_time=time.time(), seq=i, depth_m=0.01 * i, depth_ref_m=0.5,
                           depth_err_m=0.01 * i - 0.5, depth_rate_mps=0.0, depth_rate_ref_mps=0.0, yaw_deg=0.0,
                           yaw_ref_deg=0.0, yaw_err_deg=0.0, yaw_rate_dps=0.0, yaw_rate_ref_dps=0.0, roll_deg=0.0,
                           pitch_deg=0.0, tau_surge_n=0.0, tau_sway_n=0.0, tau_heave_n=1.0, tau_roll_nm=0.0,
                           tau_pitch_nm=0.0, tau_yaw_nm=0.0, armed=armed, auto_depth=True)


def synthetic_dive(folder, ticks: int, *, note_every: int = 0, note=None):
    """A dive of ``ticks`` armed ticks (1 .. ticks, 20 Hz) recorded into ``folder`` as the live
    recorder writes one (a chunk per 0.25 s flush), between two disarmed ticks; ``note(i)`` is
    called every ``note_every`` ticks with the recorder and i (an event to record, say). Its path."""
    from gcs.recording.writer import Recorder

    rec = Recorder(folder, lambda: {"vehicle": "l2rov", "link": "sim", "rate_hz": 20.0}, thread=False,
                   compact=False)
    rec.on_tick(sample(0, armed=False))
    for i in range(1, ticks + 1):
        rec.on_tick(sample(i))
        if note_every and i % note_every == 0:
            note(rec, i)
        rec.pump(now=i * 0.05)
    rec.on_tick(sample(ticks + 1, armed=False))
    rec.close()
    (path,) = folder.glob("*.mcap")
    return path
