"""GET /api/v1/schema: the station's definitions as data, checked against those definitions."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from gcs.control.gains import PAPER_CASE2, PRESETS, AxisGains, GainError
from gcs.control.reference import MinJerkTrajectory, moves
from gcs.flight.loop import RATE_RANGE_HZ
from gcs.server.api import schema as schema_api
from gcs.server.api.bodies import GainsIn, TrajectoryIn
from gcs.server.api.schema import paper_reference, schema_document
from gcs.server.auth import Tokens
from gcs.shared.telemetry import FIELDS, TelemetrySample

pytestmark = pytest.mark.station

PILOT, OBSERVER = "pilot-token-for-schema", "observer-token-for-schema"


@pytest.fixture(scope="module")
def doc():
    return schema_document()


def accepted(field: str, value) -> bool:
    """Whether PUT /api/v1/gains/{axis} would take ``value`` for ``field`` (types, then ranges)."""
    body = {**PAPER_CASE2.depth.to_json(), field: value}
    try:
        GainsIn.model_validate(body)
        AxisGains.from_json(body)
    except (GainError, ValueError):
        return False
    return True


def test_the_document_is_plain_json(doc):
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc
    assert doc["schema_version"] == schema_api.SCHEMA_VERSION


def test_every_gain_field_of_the_api_is_described_for_both_axes(doc):
    names = [f.name for f in dataclasses.fields(AxisGains)]
    assert doc["gains"]["fields"] == names
    assert set(GainsIn.model_fields) == set(names)
    for axis in ("depth", "yaw"):
        assert list(doc["gains"]["axes"][axis]["fields"]) == names


@pytest.mark.parametrize("axis", ["depth", "yaw"])
def test_each_range_is_what_the_station_enforces_at_its_boundaries(doc, axis):
    for name, spec in doc["gains"]["axes"][axis]["fields"].items():
        nullable = "null" in spec["type"]
        assert accepted(name, None) is nullable, name
        assert ("null for inf" in spec["allowed"]) is nullable
        assert accepted(name, math.nan) is False, name
        if "minimum" in spec:
            lo = spec["minimum"]
            assert accepted(name, lo) and not accepted(name, math.nextafter(lo, -math.inf)), name
        if "exclusiveMinimum" in spec:
            lo = spec["exclusiveMinimum"]
            assert not accepted(name, lo) and accepted(name, math.nextafter(lo, math.inf)), name
        if "maximum" in spec:
            hi = spec["maximum"]
            assert accepted(name, hi) and not accepted(name, math.nextafter(hi, math.inf)), name
        else:
            assert "exclusiveMaximum" not in spec  # no gain has one
            assert accepted(name, 1e12), name
        # the refusal names exactly the range the document gives
        with pytest.raises(GainError) as exc:
            dataclasses.replace(PAPER_CASE2.depth, **{name: -1.0})
        assert exc.value.allowed == spec["allowed"]
        assert spec["required"] is GainsIn.model_fields[name].is_required()


def test_units_follow_the_axis_quantities(doc):
    depth, yaw = doc["gains"]["axes"]["depth"], doc["gains"]["axes"]["yaw"]
    assert depth["units"] == {"error": FIELDS["depth_err_m"][0], "rate": FIELDS["depth_rate_mps"][0],
                              "output": FIELDS["tau_heave_n"][0]}
    # the yaw gains work on radians, the telemetry shows degrees
    assert yaw["units"]["error"] == "rad" and yaw["units"]["rate"] == "rad/s"
    assert yaw["units"]["output"] == FIELDS["tau_yaw_nm"][0]
    for ax in (depth, yaw):
        u = ax["units"]
        f = ax["fields"]
        assert f["d_p"]["unit"] == u["error"] and f["d_d"]["unit"] == u["rate"]
        assert f["mu_p"]["unit"] == f["mu_d"]["unit"] == ""
        assert f["b_p"]["unit"].startswith(u["output"] + "/") and u["error"] in f["b_p"]["unit"]
        assert f["i_limit"]["unit"] == u["output"]
        assert ax["terms"]["p"]["h_unit"] == u["error"] and ax["terms"]["d"]["h_unit"] == u["rate"]


def test_presets_are_the_stations(doc):
    presets = doc["gains"]["presets"]
    assert list(presets) == list(PRESETS)
    for name, gs in PRESETS.items():
        assert AxisGains.from_json(presets[name]["depth"]) == gs.depth
        assert AxisGains.from_json(presets[name]["yaw"]) == gs.yaw


def test_the_paper_reference_is_the_reproduction_runs_and_the_api_takes_it(doc, l2rov):
    from gcs.flight.core import StationCore
    from gcs.offline.paper import reproduce as rp

    ref = doc["trajectory"]["paper_reference"]
    assert ref == paper_reference()
    assert [tuple(r) for r in ref["depth_m"]] == moves(rp.DEPTH_MOVES, rp.DURATION_S)
    assert [tuple(r) for r in ref["yaw_deg"]] == moves(rp.YAW_MOVES, rp.DURATION_S)
    assert set(ref) == set(TrajectoryIn.model_fields) == set(doc["trajectory"]["axes"])
    TrajectoryIn.model_validate(ref)
    core = StationCore(l2rov, PAPER_CASE2)
    core.set_trajectory(**ref)  # the station accepts it as it stands
    # and it flies the reference the reproduction flies
    mine = MinJerkTrajectory(ref["depth_m"])
    theirs = MinJerkTrajectory(moves(rp.DEPTH_MOVES, rp.DURATION_S))
    for t in (0.0, 2.5, 13.0, 24.0, 30.0):
        assert mine.sample(t) == theirs.sample(t)
    assert doc["trajectory"]["axes"]["depth_m"]["unit"] == "m"
    assert doc["trajectory"]["axes"]["yaw_deg"]["unit"] == "deg"


def test_telemetry_fields_with_units_in_column_order(doc):
    fields = doc["telemetry"]["fields"]
    assert list(fields) == [f.name for f in dataclasses.fields(TelemetrySample)]
    for name, (unit, desc) in FIELDS.items():
        assert fields[name]["unit"] == unit and fields[name]["description"] == desc
    assert fields["thrust_n"]["type"] == "array" and fields["thrust_n"]["length"] == 6
    assert fields["armed"]["type"] == "boolean" and fields["seq"]["type"] == "integer"


def test_control_rate_range(doc):
    from gcs.server.config import StationConfig
    from sim.errors import RangeError

    r = doc["control_rate_hz"]
    assert (r["minimum"], r["maximum"]) == RATE_RANGE_HZ
    assert StationConfig().rate_hz == r["default"]
    for ok in (r["minimum"], r["maximum"]):
        StationConfig(rate_hz=ok)
    for bad in (math.nextafter(r["minimum"], 0.0), math.nextafter(r["maximum"], math.inf)):
        with pytest.raises(RangeError):
            StationConfig(rate_hz=bad)


def test_the_route_on_a_bare_app(doc):
    app = FastAPI()
    schema_api.install(app, station=None)
    with TestClient(app) as client:
        res = client.get("/api/v1/schema")
    assert res.status_code == 200
    assert res.json() == doc


@pytest.fixture(scope="module")
def station_app():
    """The station's own app (security middleware and all), which installs the schema route."""
    from gcs.server.api.app import create_app
    from gcs.server.station import Station

    return create_app(Station(tokens=Tokens.create(PILOT, OBSERVER)))


def test_the_route_in_the_station_app_needs_a_token_like_every_other(station_app, doc):
    client = TestClient(station_app)  # no lifespan: the loop is not needed to answer
    assert client.get("/api/v1/schema").status_code == 401
    assert client.get("/api/v1/schema", headers={"Authorization": "Bearer wrong-token-x"}).status_code == 401
    for token in (PILOT, OBSERVER):
        res = client.get("/api/v1/schema", headers={"Authorization": f"Bearer {token}"})
        assert res.status_code == 200, res.text
        assert res.json() == doc
    assert "/api/v1/schema" in client.get("/openapi.json").json()["paths"]


def test_a_real_station_serves_the_schema_and_takes_what_it_describes(doc):
    from gcs.offline.bench.launch import StationProcess

    s = StationProcess(time_scale=10.0)
    try:
        import httpx

        url = f"{s.url}/api/v1/schema"
        assert httpx.get(url).status_code == 401
        assert httpx.get(url, headers={"Authorization": f"Bearer {s.observer_token}"}).json() == doc
        res = s.client.get("/api/v1/schema")
        assert res.status_code == 200 and res.json() == doc
        # what it describes is what the station takes: a preset's values, the paper's reference
        for axis in ("depth", "yaw"):
            body = doc["gains"]["presets"]["paper-case1"][axis]
            put = s.client.put(f"/api/v1/gains/{axis}", json=body)
            assert put.status_code == 200, put.text
            assert put.json()[axis] == body
        res = s.client.post("/api/v1/trajectory", json=doc["trajectory"]["paper_reference"])
        assert res.status_code == 200, res.text
        # and what it refuses, it refuses naming the range the schema gives
        spec = doc["gains"]["axes"]["depth"]["fields"]["mu_p"]
        bad = {**doc["gains"]["presets"]["paper-case2"]["depth"], "mu_p": spec["maximum"] + 0.5}
        res = s.client.put("/api/v1/gains/depth", json=bad)
        assert res.status_code == 422
        assert res.json()["detail"][0]["field"] == "mu_p"
        assert spec["allowed"] in res.json()["detail"][0]["msg"]
    finally:
        s.stop()
