"""The scene in Foxglove's well-known types (gcs/scene/foxglove.py) and the parameters
(gcs/server/foxglove/parameters.py), worked out by hand, decoded from the bytes a client gets."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from gcs.control.gains import PAPER_CASE1, PAPER_CASE2
from gcs.flight import commands as cmd
from gcs.scene import foxglove as fx
from gcs.scene.geometry import ViewGeometry
from gcs.scene.style import GHOST_OPACITY
from gcs.server.foxglove import parameters
from sim.errors import RangeError
from sim.vehicle import load_vehicle
from tests.foxglove_decode import decode, schema_problems

ROOT = Path(__file__).resolve().parents[1]
GEOMETRY = ViewGeometry.from_vehicle(load_vehicle("l2rov"), 1.2)
LIMIT = GEOMETRY.thruster_limits_n[0]


def frames(msg) -> dict:
    return {(t.parent_frame_id, t.child_frame_id): t for t in decode(msg).transforms}


def test_the_frame_tree_puts_ned_under_a_z_up_world_and_the_vehicle_at_its_pose():
    f = frames(fx.transforms({"depth_m": 0.5, "yaw_deg": 90.0, "depth_ref_m": 0.8, "yaw_ref_deg": 30.0}, 12.25))
    assert set(f) == {("world", "ned"), ("ned", "vehicle"), ("ned", "reference")}
    w = f[("world", "ned")]
    # a half-turn about x: north stays x, down becomes -z
    assert (w.rotation.x, w.rotation.y, w.rotation.z, w.rotation.w) == (1.0, 0.0, 0.0, 0.0)
    v = f[("ned", "vehicle")]
    assert (v.translation.x, v.translation.y, v.translation.z) == (0.0, 0.0, 0.5)
    # yaw 90 deg about NED's z (down): q = (cos 45, 0, 0, sin 45)
    assert v.rotation.w == pytest.approx(math.sqrt(0.5)) and v.rotation.z == pytest.approx(math.sqrt(0.5))
    assert v.rotation.x == pytest.approx(0.0) and v.rotation.y == pytest.approx(0.0)
    r = f[("ned", "reference")]
    assert r.translation.z == 0.8
    assert r.rotation.z == pytest.approx(math.sin(math.radians(15.0))) and r.rotation.w == pytest.approx(
        math.cos(math.radians(15.0)))
    assert (v.timestamp.seconds, v.timestamp.nanos) == (12, 250_000_000)


def test_pitch_and_roll_follow_the_zyx_convention():
    # pitch 90 deg alone: q = (cos 45, 0, sin 45, 0); roll 90 deg alone: (cos 45, sin 45, 0, 0)
    p = frames(fx.transforms({"pitch_deg": 90.0}, 0.0))[("ned", "vehicle")].rotation
    assert (p.w, p.x, p.y, p.z) == pytest.approx((math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0))
    r = frames(fx.transforms({"roll_deg": 90.0}, 0.0))[("ned", "vehicle")].rotation
    assert (r.w, r.x, r.y, r.z) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0))


def test_a_missing_reference_is_drawn_on_the_vehicle():
    f = frames(fx.transforms({"depth_m": 0.3, "yaw_deg": -60.0, "depth_ref_m": None}, 0.0))
    assert f[("ned", "reference")].translation.z == 0.3
    assert f[("ned", "reference")].rotation.z == pytest.approx(math.sin(math.radians(-30.0)))


def test_thrust_arrows_point_along_the_push_and_turn_red_at_the_limit():
    # thruster 0: forward (0.3, 0, 0), pushing down (0, 0, 1); thruster 1 at (-0.15, -0.22, 0), also down
    assert GEOMETRY.thruster_directions[0] == (0.0, 0.0, 1.0) and GEOMETRY.thruster_directions[1] == (0.0, 0.0, 1.0)
    u = decode(fx.scene({"thrust_n": [0.5 * LIMIT, -LIMIT, 0.0, 0.0, 0.0, 0.0]}, GEOMETRY, 1.0))
    vehicle = next(e for e in u.entities if e.id == "vehicle")
    assert vehicle.frame_id == "vehicle" and vehicle.frame_locked
    assert len(vehicle.cylinders) == 6  # every thruster drawn, arrows only where it pushes
    assert len(vehicle.arrows) == 2
    half, full = vehicle.arrows
    # effort 0.5: 0.15 m in all (THRUST_VECTOR_M = 0.3 at effort 1), a 0.05 m head
    assert half.shaft_length + half.head_length == pytest.approx(0.15) and half.head_length == 0.05
    assert (half.pose.position.x, half.pose.position.y, half.pose.position.z) == pytest.approx((0.3, 0.0, 0.0))
    # Foxglove's arrow points along its +x: a -90 deg turn about y takes x onto +z (down)
    q = half.pose.orientation
    assert (q.w, q.x, q.y, q.z) == pytest.approx((math.sqrt(0.5), 0.0, -math.sqrt(0.5), 0.0))
    assert (half.color.r, half.color.g, half.color.b) == pytest.approx((34 / 255, 211 / 255, 238 / 255))
    # the full reverse thrust: up (-z), 0.3 m, red
    q = full.pose.orientation
    assert (q.w, q.x, q.y, q.z) == pytest.approx((math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0))
    assert full.shaft_length + full.head_length == pytest.approx(0.3)
    assert (full.color.r, full.color.g, full.color.b) == pytest.approx((1.0, 40 / 255, 40 / 255))
    assert {m.key: m.value for m in vehicle.metadata} == {"saturated": "true"}


def test_the_pool_has_its_floor_and_a_depth_scale_every_quarter_metre():
    u = decode(fx.scene({}, GEOMETRY, 0.0))
    pool = next(e for e in u.entities if e.id == "pool")
    assert pool.frame_id == "ned"
    floor = pool.cubes[1]
    assert floor.pose.position.z == pytest.approx(1.21)  # its top face at 1.2 m
    labels = [t.text for t in pool.texts if t.text.endswith(" m")]
    assert labels == ["0.00 m", "0.25 m", "0.50 m", "0.75 m", "1.00 m"]  # to the floor at 1.2 m
    ghost = next(e for e in u.entities if e.id == "reference")
    assert ghost.frame_id == "reference" and ghost.cubes[0].color.a == pytest.approx(GHOST_OPACITY)


def test_events_become_log_lines_at_their_severity():
    levels = {s: decode(fx.log_entry("x", s, "m", 3.5)).level for s in ("info", "warning", "critical")}
    assert levels == {"info": 2, "warning": 3, "critical": 4}  # foxglove.LogLevel INFO, WARNING, ERROR
    line = decode(fx.log_entry("pilot_lost", "critical", "holding depth and heading", 3.5))
    assert (line.name, line.message, line.timestamp.seconds, line.timestamp.nanos) == (
        "pilot_lost", "holding depth and heading", 3, 500_000_000)


def test_every_message_passes_foxglove_s_published_schemas():
    msgs = [fx.transforms({"depth_m": 0.4}, 1.0), fx.scene({"thrust_n": [5.0] * 6}, GEOMETRY, 1.0),
            fx.log_entry("link_up", "info", "vehicle link up", 1.0)]
    records = [(type(m).get_schema().name, type(m).get_schema().data, m.encode()) for m in msgs]
    assert schema_problems(records) == [[], [], []]
    # and the judge can fail: a scene entity without a lifetime is refused
    bare = fx.fm.SceneUpdate(entities=[fx.fm.SceneEntity(id="x", frame_id="ned")])
    assert schema_problems([(bare.get_schema().name, bare.get_schema().data, bare.encode())]) != [[]]


# --- parameters -----------------------------------------------------------------------------
STATE = {"gains": PAPER_CASE1.to_json() | {"yaw": PAPER_CASE2.yaw.to_json()},
         "modes": {"auto_depth": True, "auto_heading": False}}


def test_parameters_read_the_state_with_infinite_regions_as_inf():
    v = parameters.values(STATE, {"depth_m": 0.5, "yaw_deg": 30.0})
    assert v["gains.depth.b_p"] == 70.0 and v["gains.depth.d_p"] == "inf"  # PD+: d = inf
    assert v["gains.yaw.d_p"] == pytest.approx(0.0998, abs=1e-4)
    assert v["modes.auto_depth"] is True and v["setpoint.yaw_deg"] == 30.0
    assert len(v) == len(parameters.NAMES) == 2 * 8 + 2 + 2


def test_a_set_becomes_the_rest_command_of_its_body():
    out = parameters.commands_for({"gains.depth.b_p": 25.0, "gains.depth.d_p": 0.1, "modes.auto_heading": True,
                                   "setpoint.depth_m": 0.7}, STATE)
    gains, modes, setpoint = out
    assert isinstance(gains, cmd.SetGains) and gains.yaw is None
    assert (gains.depth.b_p, gains.depth.d_p, gains.depth.b_d) == (25.0, 0.1, 5.0)  # b_d kept from the state
    assert isinstance(modes, cmd.SetModes) and (modes.auto_depth, modes.auto_heading) == (None, True)
    assert isinstance(setpoint, cmd.SetSetpoint) and (setpoint.depth_m, setpoint.yaw_deg) == (0.7, None)
    back = parameters.commands_for({"gains.yaw.d_d": "inf"}, STATE)[0]
    assert back.yaw.d_d == math.inf


@pytest.mark.parametrize("name, value, says", [
    ("gains.depth.b_p", 1e9, "gains.depth.b_p = 1000000000.0 is outside the allowed range [0.001, 10000]"),
    ("gains.yaw.mu_d", 1.5, "gains.yaw.mu_d = 1.5 is outside the allowed range [0, 1]"),
    ("gains.depth.b_p", "inf", "gains.depth.b_p = 'inf' is not a finite number"),
    ("modes.auto_depth", 1, "modes.auto_depth = 1 is no boolean"),
    ("setpoint.depth_m", True, "setpoint.depth_m = True is not a finite number"),
    ("gains.heave.b_p", 1.0, "'gains.heave.b_p' is no parameter of the station"),
])
def test_a_bad_value_is_refused_naming_the_parameter(name, value, says):
    with pytest.raises(RangeError) as e:
        parameters.commands_for({name: value}, STATE)
    assert says in str(e.value)


# --- the layout shipped for Foxglove ---------------------------------------------------------
def test_the_shipped_layout_is_the_one_the_code_builds_and_names_only_what_a_dive_has():
    from gcs.scene import foxglove_layout
    from gcs.shared.telemetry import FIELDS

    shipped = (ROOT / "docs" / "foxglove" / "dive-layout.json").read_text()
    assert shipped == foxglove_layout.layout_json()  # regenerate: python -m gcs.scene.foxglove_layout
    text = json.dumps(json.loads(shipped))
    paths = re.findall(r'"value": "([^"]+)"', text)
    assert len(paths) == 2 + 2 + 2 + 2 + 6 + 3
    for p in paths:
        topic, field = p.split(".", 1)
        assert topic == "/telemetry" and re.sub(r"\[\d+\]$", "", field) in FIELDS, p
    # the six thruster series are the L2ROV's six thrusters, indices 0..5
    indices = sorted({int(i) for i in re.findall(r"\"value\": \"\/telemetry.thrust_n\[(\d+)\]", text)})
    assert indices == list(range(len(GEOMETRY.thruster_limits_n)))
    assert '"topicToRender": "/log"' in text and '"followTf": "vehicle"' in text
