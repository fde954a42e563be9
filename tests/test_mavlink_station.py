"""The station's answers to an ArduSub vehicle as its firmware behaves, on a stepped clock.

Each test feeds the link what a real BlueROV2 (or the ground stations beside it) sends, and
asserts what the station does: the values are worked out by hand from ArduSub's joystick
transform (docs/mavlink.md) and the link's documented thresholds. Each would fail on the
station as it was before it knew of the behaviour.
"""

import math

import numpy as np
import pytest

from gcs.control.allocation import Allocator
from gcs.flight.commands import Arm, SetModes
from gcs.flight.failsafe.config import FailsafeConfig
from gcs.flight.failsafe.monitor import FailsafeMonitor, Vitals
from gcs.link.mavlink.authority import Authority, initial_gain, presses_to_full
from gcs.link.mavlink.conventions import mav
from gcs.link.mavlink.depth import DISAGREE_HOLD_S
from gcs.link.mavlink.streams import OVERRIDE_ALARM_COUNT, REASSERT_AFTER_S, StreamWatch
from gcs.shared.errors import Conflict
from sim.sensors import SensorSample
from tests.test_mavlink_units import Rig, Vehicle, flight_of


@pytest.fixture(scope="module")
def rov():
    from sim.vehicle import load_vehicle

    return load_vehicle("bluerov2")


# --- authority: the pilot gain ------------------------------------------------------------------


def test_the_gain_a_fresh_vehicle_starts_with_is_js_gain_default_within_its_limits():
    assert initial_gain({}) == 0.5  # JS_GAIN_DEFAULT 0.5 in [0.25, 1.0]
    assert initial_gain({"JS_GAIN_DEFAULT": 0.8}) == 0.8
    # outside [MIN, MAX] with 4 steps: MIN + (4 // 2 - 1) (MAX - MIN) / 3 = 0.25 + 0.25
    assert initial_gain({"JS_GAIN_DEFAULT": 1.5}) == pytest.approx(0.5)
    assert presses_to_full(0.5, {}) == 2 and presses_to_full(0.75, {}) == 1 and presses_to_full(1.0, {}) == 0


def test_commands_are_divided_by_the_gain_in_force_so_the_vehicle_applies_the_stations_wrench():
    a = Authority()
    a.named_value("PilotGain", 0.5)
    # 0.3 of surge at gain 0.5: x = 600, and the firmware's 1500 + 600 * 0.4 * 0.5 = 1620 is 0.3 of 400 µs
    x, y, z, r = a.manual_control([0.3, -0.2, 0.25, 0.1])
    assert (x, y, r) == (600, -400, 200)
    # heave 0.25 down at gain 0.5, JS_THR_GAIN 1: z = 500 - 500 * 0.25 / 0.5 = 250
    assert z == 250
    assert a.fraction() == (0.5, 0.5, 0.5, 0.5)
    a.from_params({"JS_THR_GAIN": 2.0})
    assert a.manual_control([0.0, 0.0, 0.25, 0.0])[2] == 375 and a.fraction()[2] == 1.0
    # beyond the authority the stick is full: the vehicle clips
    assert a.manual_control([0.9, 0.0, 0.0, 0.0])[0] == 1000


def test_auto_modes_are_refused_at_half_authority_naming_the_gain_and_the_way_out(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()  # a fresh vehicle: JS_GAIN_DEFAULT 0.5
    f, _ = flight_of(r)
    with pytest.raises(Conflict, match=r"applies 50 % of the station's depth command \(pilot gain 0.50"):
        SetModes(auto_depth=True).apply(f)
    with pytest.raises(Conflict, match="vehicle/authority"):
        SetModes(auto_heading=True).apply(f)
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"PilotGain", 1.0)))
    SetModes(auto_depth=True, auto_heading=True).apply(f)
    assert f.core.auto_depth and f.core.auto_heading
    # another station's gain_dec: the vehicle reports it; the auto modes go off with an alarm
    r.feed(r.v(mav.MAVLink_statustext_message(mav.MAV_SEVERITY_INFO, b"#Gain is 75%")))
    assert r.link.authority.gain == 0.75
    f.failsafes.guard(r.clock.now(), None)
    assert not f.core.auto_depth and not f.core.auto_heading
    assert "vehicle_authority" in f.alarms


def test_input_hold_or_roll_pitch_mode_refuses_the_auto_modes_naming_the_state(rov):
    r = Rig(rov)
    r.connect()
    r.read_params(JS_GAIN_DEFAULT=1.0)
    f, _ = flight_of(r)
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"InputHold", 1.0)))
    with pytest.raises(Conflict, match=r"input hold is on \(InputHold = 1"):
        SetModes(auto_depth=True).apply(f)
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"InputHold", 0.0)))
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"RollPitch", 1.0)))
    with pytest.raises(Conflict, match=r"roll/pitch mode \(RollPitch = 1"):
        SetModes(auto_heading=True).apply(f)


def test_full_authority_writes_the_gain_parameters_then_presses_gain_inc_on_its_edges(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()
    r.sent()
    plan = r.link.request_full_authority()
    assert plan["writes"] == {"JS_GAIN_DEFAULT": 1.0} and plan["button"] == 11 and plan["presses"] == 2
    sets = [(m.param_id, m.param_value) for m in r.sent() if m.get_type() == "PARAM_SET"]
    assert sets == [("JS_GAIN_DEFAULT", 1.0)]
    # neutral twice (the write goes first), then press, release, press, release: two rising edges
    assert list(r.link._buttons) == [0, 0, 1 << 11, 0, 1 << 11, 0]
    r.feed(r.v.heartbeat(armed=True))
    with pytest.raises(Conflict, match="armed"):
        r.link.request_full_authority()


# --- streams ------------------------------------------------------------------------------------


def test_a_stream_slowed_by_another_client_is_asked_for_again_with_back_off_then_alarmed():
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    w = StreamWatch({att: 50.0}, floor_period_s=0.02)
    t = 0.0
    for _ in range(9):  # 50 Hz as asked
        w.arrived(att, t)
        t += 0.02
    assert w.due(t) == [] and w.sample_period_s() == pytest.approx(0.02)
    asked = []
    for _ in range(int(40 / 0.0625)):  # someone set 16 Hz, and sets it again each time (40 s)
        w.arrived(att, t)
        asked += [t] * len(w.due(t))
        t += 0.0625
    # the first re-assertion once it was off for REASSERT_AFTER_S (judged on half the kept
    # intervals), then a back-off doubling from 0.6 s to 8 s
    assert REASSERT_AFTER_S <= asked[0] - 0.18 <= REASSERT_AFTER_S + 0.3
    gaps = np.diff(asked)
    assert gaps[1:5] == pytest.approx([0.6, 1.2, 2.4, 4.8], abs=0.07) and max(gaps) <= 8.0 + 0.07
    assert len(asked) >= OVERRIDE_ALARM_COUNT and "another client keeps changing" in w.overridden()
    # the link timeout follows the measured period: 16 Hz stretches it to 62.5 ms a period
    assert w.sample_period_s() == pytest.approx(0.0625)


def test_the_link_timeout_follows_the_measured_sample_period_with_the_control_period_as_floor():
    m = FailsafeMonitor(FailsafeConfig(), 0.02, sensor_period_s=0.02)

    def vitals(period):
        from gcs.flight.core import PilotInput

        return Vitals(armed=True, auto_depth=False, auto_heading=False, surfacing=False, pilot=PilotInput(),
                      pilot_connected=True, sample_period_s=period)

    def sample(t):
        return SensorSample(t=t, pressure_pa=1e5, depth_m=0.5, roll=0, pitch=0, yaw=0, p=0, q=0, r=0,
                            water_temp_c=15, battery_v=16, internal_pressure_pa=math.nan, internal_temp_c=math.nan)

    m.update(0.0, sample(0.0), vitals(0.0))
    assert m.link_up
    m.update(0.055, sample(0.0), vitals(0.0))  # 55 ms without a new sample at 50 Hz: 3 periods less tolerance
    assert not m.link_up
    m.update(0.06, sample(0.06), vitals(0.0625))
    m.update(0.17, sample(0.06), vitals(0.0625))  # 110 ms: within 3 x 62.5 ms
    assert m.link_up and m.timeout_in_force_s == pytest.approx(0.1875)


def test_the_station_asks_again_when_attitude_comes_slower_than_it_asked(rov):
    r = Rig(rov)
    r.connect()
    for _ in range(5):
        r.feed(r.v.ack(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_RESULT_ACCEPTED))
        r.link._upkeep(r.clock.now())
    r.sent()
    r.clock.advance(2.0)
    for i in range(30):  # 4 Hz, as MAVProxy's REQUEST_DATA_STREAM leaves it
        r.feed(r.v(mav.MAVLink_attitude_message(i * 250, 0, 0, 0, 0, 0, 0)))
        r.link._upkeep(r.clock.now())
        r.clock.advance(0.25)
    asks = [m for m in r.sent() if m.get_type() == "COMMAND_LONG" and m.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL
            and int(m.param1) == mav.MAVLINK_MSG_ID_ATTITUDE]
    assert asks and asks[0].param2 == 20_000.0
    assert r.link.health()["stream_reasserts"] >= 1


def test_no_full_parameter_list_is_asked_for_while_the_vehicle_is_armed(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()
    r.feed(r.v.heartbeat(armed=True))
    r.sent()
    r.clock.advance(4.0)  # a heartbeat gap: the vehicle may have rebooted
    r.link._check_heartbeat(r.clock.now())
    r.feed(r.v.heartbeat(armed=True))
    r.link._upkeep(r.clock.now())
    sent = r.sent()
    assert "PARAM_REQUEST_LIST" not in [m.get_type() for m in sent]
    # the new session reads what the station watches, by name, ten at a time, and nothing else
    from gcs.link.mavlink.link import PARAM_READS_IN_FLIGHT, WATCHED_PARAMS

    assert [m.param_id for m in sent if m.get_type() == "PARAM_REQUEST_READ"] == \
        list(WATCHED_PARAMS)[:PARAM_READS_IN_FLIGHT]


# --- identity -----------------------------------------------------------------------------------


def test_another_sender_with_the_gcs_id_is_an_alarm_and_blocks_arming_while_it_streams_inputs(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()
    f, _ = flight_of(r)
    cockpit = Vehicle(sysid=255)
    cockpit.enc.srcComponent = 240
    r.feed(cockpit(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)))
    assert [n for n in r.link.notes if n[0] == "other_driver"][0][2].startswith("system 255 component 240")
    f.failsafes.guard(r.clock.now(), None)
    assert "other_driver" in f.alarms and "component 240 (heartbeats)" in f.alarms._active["other_driver"].message
    # its heartbeats alone block arming (a router does not show the station the other's sticks)
    with pytest.raises(Conflict, match=r"another driver sends GCS heartbeats \(1 seen\).*component 240"):
        Arm().apply(f)
    r.feed(cockpit(mav.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0)))
    with pytest.raises(Conflict, match="another driver streams inputs.*component 240"):
        Arm().apply(f)
    r.clock.advance(5.1)  # gone: nothing heard for 5 s
    Arm().apply(f)


def test_a_vehicle_taking_another_gcs_id_or_with_weak_failsafes_is_refused_naming_the_parameter(rov):
    r = Rig(rov)
    r.connect()
    r.read_params(SYSID_MYGCS=254.0, FS_GCS_ENABLE=1.0)
    f, _ = flight_of(r)
    with pytest.raises(Conflict) as e:
        Arm().apply(f)
    assert "SYSID_MYGCS = 254 but the station is system 255" in str(e.value)
    assert "FS_GCS_ENABLE = 1; required 2 (disarm) or 4 (surface)" in str(e.value)
    r2 = Rig(rov)
    r2.connect()
    r2.read_params(FS_PILOT_TIMEOUT=5.0)
    f2, _ = flight_of(r2)
    Arm(accept_vehicle_failsafes=True).apply(f2)  # the pilot's explicit override
    with pytest.raises(Conflict, match="FS_PILOT_TIMEOUT = 5; required 0.5-3 s"):
        Arm().apply(f2)


def test_newer_firmware_names_the_gcs_id_mav_gcs_sysid(rov):
    r = Rig(rov)
    r.connect()
    r.read_params(SYSID_MYGCS=0.0)
    del r.link.params["SYSID_MYGCS"]
    r.link.params.update({"MAV_GCS_SYSID": 250.0, "MAV_GCS_SYSID_HI": 255.0})
    from gcs.link.mavlink.preflight import gcs_sysid_problem

    assert gcs_sysid_problem(r.link.params, 255) is None  # within the range 250-255
    assert "MAV_GCS_SYSID = 250-255 but the station is system 249" in gcs_sysid_problem(r.link.params, 249)


# --- depth --------------------------------------------------------------------------------------


def gpi(r, depth_m):
    mm = int(round(-depth_m * 1000))
    r.feed(r.v(mav.MAVLink_global_position_int_message(0, 0, 0, mm, mm, 0, 0, 0, 0)))


def test_a_vehicle_left_disarmed_at_depth_does_not_become_the_stations_surface(rov):
    r = Rig(rov)
    r.connect()
    rho_g = rov.water_density_kgm3 * rov.gravity_mps2
    p = 101_325.0 + rho_g * 1.2  # another station dived it to 1.2 m and disarmed
    gpi(r, 1.2)
    for _ in range(5):
        r.feed(r.v(mav.MAVLink_scaled_pressure2_message(0, p / 100.0, 0.0, 1500)))
        r.clock.advance(0.02)
    r.feed(r.v(mav.MAVLink_attitude_message(1000, 0, 0, 0, 0, 0, 0)))
    assert r.link.depth.surface_pressure_pa == pytest.approx(101_325.0, abs=1.0)
    assert r.link.read().depth_m == pytest.approx(1.2, abs=1e-3)
    assert r.link.depth.surface_from == "autopilot depth"


def test_a_depth_that_disagrees_with_the_autopilots_switches_auto_depth_off_and_blocks_arming(rov):
    r = Rig(rov, rate_hz=50.0)
    r.connect()
    r.read_params(JS_GAIN_DEFAULT=1.0)
    f, _ = flight_of(r)
    rho_g = rov.water_density_kgm3 * rov.gravity_mps2
    gpi(r, 0.0)
    r.feed(r.v(mav.MAVLink_scaled_pressure2_message(0, 1013.25, 0.0, 1500)))
    r.feed(r.v.heartbeat(armed=True))
    f.core.arm()
    SetModes(auto_depth=True).apply(f)
    gpi(r, 1.0)  # the autopilot's water sensor says 1 m; the station's barometer (an air one) 0.1 m
    t_end = r.clock.now() + DISAGREE_HOLD_S + 0.1
    while r.clock.now() < t_end:
        r.feed(r.v(mav.MAVLink_scaled_pressure2_message(0, (101_325.0 + rho_g * 0.1) / 100.0, 0.0, 1500)))
        f.failsafes.guard(r.clock.now(), None)
        r.clock.advance(0.02)
    assert not f.core.auto_depth and "depth_disagreement" in f.alarms
    assert "disagrees with the autopilot's 1.00 m" in f.alarms._active["depth_disagreement"].message
    assert r.link.depth.at_arming(r.clock.now()) is not None


def test_the_water_sensor_may_be_another_barometer_instance(rov):
    from gcs.link.mavlink.link import MavlinkLink
    from gcs.link.mavlink.url import parse_mavlink_url

    link = MavlinkLink(parse_mavlink_url("mavlink:udpin:127.0.0.1:14550?baro=0"), rov, rate_hz=50.0)
    assert link.depth.message == "SCALED_PRESSURE"


def test_a_stale_pressure_is_not_flown_on(rov):
    r = Rig(rov)
    r.connect()
    r.feed(r.v(mav.MAVLink_scaled_pressure2_message(0, 1013.25, 0.0, 1500)))
    r.clock.advance(0.05)  # 2.5 periods at 50 Hz: fresh
    assert math.isfinite(r.link.depth.depth(r.clock.now())[0])
    r.clock.advance(0.02)  # 3.5 periods: stale
    assert math.isnan(r.link.depth.depth(r.clock.now())[0])


# --- the vehicle's own state ----------------------------------------------------------------------


def test_a_vehicle_armed_by_someone_else_while_the_station_is_disarmed_raises_an_alarm(rov):
    r = Rig(rov)
    r.connect()
    f, _ = flight_of(r)
    r.feed(r.v.heartbeat(armed=True))
    f.failsafes.guard(r.clock.now(), None)
    assert "vehicle_armed_elsewhere" in f.alarms and f.alarms._active["vehicle_armed_elsewhere"].severity == "critical"


def test_in_stabilize_the_vehicle_holds_heading_so_auto_heading_goes_off(rov):
    r = Rig(rov)
    r.connect()
    r.read_params(JS_GAIN_DEFAULT=1.0)
    f, _ = flight_of(r)
    SetModes(auto_heading=True).apply(f)
    r.feed(r.v.heartbeat(mode=0))  # STABILIZE: yaw is a rate with the firmware's heading hold
    f.failsafes.guard(r.clock.now(), None)
    assert not f.core.auto_heading
    assert r.link.holds()["heading"] == "vehicle" and r.link.holds()["depth"] == "station"


def test_the_wrench_is_the_stations_at_full_authority(rov):
    r = Rig(rov)
    r.connect()
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"PilotGain", 1.0)))
    m = Allocator(rov).axis_max
    r.link.send(Allocator(rov).allocate(np.array([0.2 * m[0], 0, 0, 0, 0, 0])).commands)
    assert r.link._manual[:4] == (200, 0, 500, 0)


def test_the_wrench_reported_is_what_ardusubs_mixer_applies_coupling_and_gain_included(rov):
    r = Rig(rov)
    r.connect()
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"PilotGain", 1.0)))
    a = Allocator(rov)
    m = a.axis_max
    # half forward and 0.8 up: MOT_FV_CPLNG_K 1 limits the rear pair's forward to 1 - 0.8 = 0.2,
    # so surge is (0.5 + 0.5 + 0.2 + 0.2) / 4 of X_max; heave is untouched
    got = r.link.predict(a.allocate(np.array([0.5 * m[0], 0, -0.8 * m[2], 0, 0, 0])))
    assert got.tau_applied[0] == pytest.approx(0.35 * m[0], rel=1e-9)
    assert got.tau_applied[2] == pytest.approx(-0.8 * m[2], rel=1e-9)
    r.read_params(MOT_FV_CPLNG_K=0.0)
    got = r.link.predict(a.allocate(np.array([0.5 * m[0], 0, -0.8 * m[2], 0, 0, 0])))
    assert got.tau_applied[0] == pytest.approx(0.5 * m[0], rel=1e-9)
    # at gain 0.5 the vehicle reaches half of each axis: 0.8 of heave is 0.5 of it, and saturated
    r.feed(r.v(mav.MAVLink_named_value_float_message(0, b"PilotGain", 0.5)))
    got = r.link.predict(a.allocate(np.array([0, 0, 0.8 * m[2], 0, 0, 0])))
    assert got.tau_applied[2] == pytest.approx(0.5 * m[2], rel=1e-9) and got.saturated.any()
    got = r.link.predict(a.allocate(np.array([0, 0, 0.3 * m[2], 0, 0, 0])))
    assert got.tau_applied[2] == pytest.approx(0.3 * m[2], rel=1e-9) and not got.saturated.any()


def test_a_silent_stream_is_asked_for_at_once_and_a_lost_packet_is_not_counted_an_override():
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    w = StreamWatch({att: 50.0}, floor_period_s=0.02)
    for i in range(9):
        w.arrived(att, i * 0.02)
    last = 0.16
    assert w.due(last + 0.049) == []  # 2.45 periods quiet
    assert w.due(last + 0.051) == [att]  # 2.55: at once, no 0.3 s wait (the pressure would go stale)
    assert len(w.overrides) == 0, "a silence of under 4 periods is packet loss, not another client"
    for i in range(9):
        w.arrived(att, 0.25 + i * 0.02)
    last = 0.25 + 8 * 0.02  # 0.41
    assert w.due(last + 0.051) == [], "within the back-off: 0.3 s after the first, at 0.511 s"
    assert w.due(last + 0.11) == [att] and len(w.overrides) == 1  # 5.5 periods quiet: an override


def test_a_silent_flying_stream_is_asked_for_one_message_before_the_link_timeout():
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    w = StreamWatch({att: 50.0}, floor_period_s=0.02)
    w.arrived(att, 0.0)
    assert w.nudges(0.039, [att]) == []  # 1.95 periods
    assert w.nudges(0.041, [att]) == [att]  # 2.05: one message now, before 2.5 periods (the timeout)
    assert w.nudges(0.060, [att]) == [], "one at a time: the next after another 2 periods"
    assert w.nudges(0.082, [att]) == [att]


def test_the_vehicle_sends_one_message_on_request_and_fails_one_it_cannot(rov):
    from gcs.devices.ardusub import VirtualArduSub
    from tests.test_mavlink_units import command, decode

    sub = VirtualArduSub(rov)
    sub.advance(0.001)
    msgs = decode(sub.receive(command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_ATTITUDE)))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK", "ATTITUDE"] and msgs[0].result == mav.MAV_RESULT_ACCEPTED
    (ack,) = decode(sub.receive(command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_RAW_IMU)))
    assert ack.result == mav.MAV_RESULT_FAILED
