"""The MAVLink link and the virtual ArduSub on stepped clocks: no sockets, exact times.

The station's link is fed pymavlink-encoded messages through its own handler; the virtual
vehicle is driven on vehicle time. The values asserted are worked out by hand from the vehicle
file (axis maxima, thruster geometry) and ArduSub's conventions.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from gcs.control.allocation import Allocator
from gcs.devices.ardusub import VirtualArduSub
from gcs.flight.build import build_flight
from gcs.flight.commands import Arm, Disarm, SetModes, VehicleDisarmed
from gcs.flight.flight import Flight
from gcs.flight.loop import PACE_MARGIN_S, PACE_SLEW, ControlLoop
from gcs.link import WAITING
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink import parse_mavlink_url
from gcs.link.mavlink.conventions import mav
from gcs.link.mavlink.link import (
    ARM_TIMEOUT_S,
    HEARTBEAT_LOST_S,
    PARAM_QUIET_S,
    PARAM_READS_IN_FLIGHT,
    PREARM_TEXTS_S,
    STREAMS_SETTLE_S,
    WATCHED_PARAMS,
    MavlinkLink,
    plausible_header,
)
from gcs.link.mavlink.url import MavlinkUrl
from gcs.shared.clock import SteppedClock
from gcs.shared.errors import Conflict
from sim.errors import RangeError
from sim.vehicle import load_vehicle

GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)


@pytest.fixture(scope="module")
def rov():
    return load_vehicle("bluerov2")


def decode(data: bytes, src=1):
    p = mav.MAVLink(None)
    p.robust_parsing = True
    return [m for m in (p.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]


class Vehicle:
    """Messages as a vehicle of system ``sysid`` sends them, decoded as the link receives them."""

    def __init__(self, sysid=1):
        self.enc = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.dec = mav.MAVLink(None)

    def __call__(self, msg):
        (m,) = self.dec.parse_buffer(msg.pack(self.enc))
        return m

    def heartbeat(self, armed=False, mode=19, kind=mav.MAV_TYPE_SUBMARINE):
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        return self(mav.MAVLink_heartbeat_message(kind, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode, 3, 3))

    def ack(self, command, result):
        return self(mav.MAVLink_command_ack_message(command, result))


class Rig:
    def __init__(self, rov, rate_hz=50.0):
        self.clock = SteppedClock(100.0)
        self.link = MavlinkLink(parse_mavlink_url("mavlink:udpin:127.0.0.1:14550"), rov, rate_hz=rate_hz,
                                clock=self.clock.now)
        # stands for the connection: the handlers never touch its socket
        self.link._conn = SimpleNamespace(mav=mav.MAVLink(None), mav_loss=0)
        self.v = Vehicle()

    def feed(self, m):
        self.link._handle(m)

    def sent(self):
        out, self.link._out = self.link._out, []
        return out

    def connect(self):
        self.feed(self.v.heartbeat())
        self.link._upkeep(self.clock.now())

    def read_params(self, **values):
        """The vehicle's parameter list as a fresh ArduSub 4.1 sends it (its defaults), with ``values``."""
        p = {"SYSID_MYGCS": 255.0, "FS_GCS_ENABLE": 2.0, "FS_PILOT_INPUT": 2.0, "FS_PILOT_TIMEOUT": 3.0,
             "JS_GAIN_DEFAULT": 0.5, "JS_GAIN_MAX": 1.0, "JS_GAIN_MIN": 0.25, "JS_GAIN_STEPS": 4.0,
             "JS_THR_GAIN": 1.0, "BTN11_FUNCTION": 42.0, "FRAME_CONFIG": 1.0, **values}
        for name, value in p.items():  # answers to reads by name: index -1 (65535 on the wire)
            self.feed(self.v(mav.MAVLink_param_value_message(name.encode(), value, mav.MAV_PARAM_TYPE_REAL32,
                                                             880, 65535)))
        # the names the vehicle does not have are never answered: each asked once more, ten
        # reads at a time
        for _ in range(2 * math.ceil(len(WATCHED_PARAMS) / PARAM_READS_IN_FLIGHT)):
            self.clock.advance(PARAM_QUIET_S + 0.01)
            self.feed(self.v.heartbeat())  # the vehicle stays there meanwhile
            self.link._upkeep(self.clock.now())
        assert self.link._param_state == "done"


# --- URLs ------------------------------------------------------------------------------------


def test_urls_parse_to_pymavlink_devices_and_refusals_name_field_value_and_allowed():
    assert parse_mavlink_url("mavlink:udpin:0.0.0.0:14550") == MavlinkUrl("udpin", "0.0.0.0", 14550)
    assert parse_mavlink_url("mavlink:udpout:192.168.2.2:14550").device == "udpout:192.168.2.2:14550"
    assert parse_mavlink_url("mavlink:tcp:localhost:5760").device == "tcp:localhost:5760"
    s = parse_mavlink_url("mavlink:serial:/dev/ttyACM0?baud=57600")
    assert (s.scheme, s.path, s.baud, s.device) == ("serial", "/dev/ttyACM0", 57600, "/dev/ttyACM0")
    for spec, field in [("mavlink:udp:1.2.3.4:5", "link"), ("mavlink:tcp:1.2.3.4:70000", "link.port"),
                        ("mavlink:tcp:5760", "link"), ("mavlink:serial:/dev/x?baud=12", "baud"),
                        ("mavlink:udpin:no host!:1", "link.host"), ("mavlink:serial:?baud=9600", "link")]:
        with pytest.raises(RangeError) as e:
            parse_mavlink_url(spec)
        assert e.value.field == field, spec
        assert "allowed" in str(e.value)


# --- the wrench as MANUAL_CONTROL --------------------------------------------------------------


def test_axis_maxima_of_the_bluerov2_file(rov):
    # four 30 N horizontals at 45 degrees: 4 * 30 * cos 45 = 84.85 N in surge and sway; two 30 N
    # verticals: 60 N heave; yaw: each horizontal's moment arm |x d_y - y d_x| = (0.156 + 0.111)
    # * 0.7071 = 0.1888 m, times 4 * 30 N = 22.66 N m
    m = Allocator(rov).axis_max
    assert m[[0, 1, 2, 5]] == pytest.approx([120 * 0.70710678, 120 * 0.70710678, 60.0, 120 * 0.267 * 0.70710678])


def test_manual_control_is_the_wrench_over_the_axis_maxima_on_ardusubs_scales(rov):
    m = Allocator(rov).axis_max
    tau = np.array([0.5 * m[0], -0.25 * m[1], -0.5 * m[2], 0.0, 0.0, 0.5 * m[5]])
    # surge half forward 500, sway a quarter left -250, heave half *up* (negative z down) is
    # z = 500 + 250, yaw half clockwise 500
    assert ardusub.manual_control(tau, m) == (500, -250, 750, 500)
    assert ardusub.manual_control(np.zeros(6), m) == ardusub.NEUTRAL == (0, 0, 500, 0)
    assert ardusub.manual_control(10 * tau, m) == (1000, -1000, 1000, 1000)  # clipped, per axis
    assert ardusub.axis_inputs(500, -250, 750, 500) == pytest.approx([0.5, -0.25, -0.5, 0.5])


def test_the_link_sends_the_wrench_the_loops_commands_apply(rov):
    r = Rig(rov)
    m = Allocator(rov).axis_max
    tau = np.array([0.2 * m[0], 0.0, 0.3 * m[2], 0.0, 0.0, -0.1 * m[5]])
    r.link.send(Allocator(rov).allocate(tau).commands)
    # the vehicle's gain not known yet: ArduSub's default 0.5 assumed, each axis divided by it
    assert r.link._manual[:4] == (400, 0, 200, -200)
    r.link.authority.named_value("PilotGain", 1.0)
    r.link.send(Allocator(rov).allocate(tau).commands)
    assert r.link._manual[:4] == (200, 0, 350, -100)
    r.link.send(np.full(6, math.nan))  # never a NaN on the wire: neutral
    assert r.link._manual[:4] == (0, 0, 500, 0) and r.link.manual_invalid == 1


# --- connecting: the vehicle, its streams, its parameters ---------------------------------------


def test_the_first_submarine_heartbeat_picks_the_vehicle_and_others_are_ignored_and_reported(rov):
    r = Rig(rov)
    r.feed(Vehicle(9).heartbeat(kind=mav.MAV_TYPE_QUADROTOR))  # not a submarine
    assert r.link.target is None and r.link.others == {9: 1}
    r.connect()
    assert r.link.target == 1 and r.link.ok
    other = Vehicle(2)
    r.feed(other.heartbeat())
    r.feed(other(mav.MAVLink_attitude_message(1000, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)))
    assert r.link.target == 1 and r.link.others == {9: 1, 2: 2}
    assert r.link._latest is None, "another vehicle's ATTITUDE is not ours"
    codes = [n[0] for n in r.link.notes]
    assert codes.count("mavlink_other_system") == 2  # once per system id


def test_streams_are_asked_one_command_at_a_time_then_by_request_data_stream_when_refused(rov):
    r = Rig(rov, rate_hz=50.0)
    r.connect()
    first = [m for m in r.sent() if m.get_type() == "COMMAND_LONG"]
    assert [(m.command, m.param1, m.param2) for m in first] == [
        (mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 20_000.0)]  # 50 Hz
    r.feed(r.v.ack(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_RESULT_ACCEPTED))
    r.link._upkeep(r.clock.now())
    (second,) = [m for m in r.sent() if m.get_type() == "COMMAND_LONG"]
    assert (second.param1, second.param2) == (mav.MAVLINK_MSG_ID_SCALED_PRESSURE2, 20_000.0)
    r.feed(r.v.ack(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_RESULT_UNSUPPORTED))
    requests = [m for m in r.sent() if m.get_type() == "REQUEST_DATA_STREAM"]
    assert {(m.req_stream_id, m.req_message_rate, m.start_stop) for m in requests} == {
        (mav.MAV_DATA_STREAM_EXTRA1, 50, 1), (mav.MAV_DATA_STREAM_RAW_SENSORS, 50, 1),
        (mav.MAV_DATA_STREAM_EXTENDED_STATUS, 2, 1), (mav.MAV_DATA_STREAM_EXTRA2, 5, 1),
        (mav.MAV_DATA_STREAM_POSITION, 5, 1)}
    h = r.link.health()["streams"]
    assert h == {"method": "REQUEST_DATA_STREAM",
                 "acks": {"ATTITUDE": "MAV_RESULT_ACCEPTED", "SCALED_PRESSURE2": "MAV_RESULT_UNSUPPORTED"}}


def test_an_unanswered_command_is_sent_three_times_then_given_up(rov):
    r = Rig(rov)
    r.connect()
    r.sent()
    for _ in range(2):
        r.clock.advance(1.001)
        r.link._upkeep(r.clock.now())
        (again,) = [m for m in r.sent() if m.get_type() == "COMMAND_LONG"]
        assert again.param1 == mav.MAVLINK_MSG_ID_ATTITUDE
    r.clock.advance(1.001)
    r.link._upkeep(r.clock.now())
    assert r.link.stream_acks == {"ATTITUDE": "no answer"} and r.link.stream_method == "REQUEST_DATA_STREAM"


def test_the_watched_parameters_are_read_by_name_and_never_the_whole_list(rov):
    r = Rig(rov)
    r.connect()
    silent = ("FS_GCS_ENABLE", "MAV_GCS_SYSID", "MAV_GCS_SYSID_HI", "MAV_OPTIONS")
    asked, unanswered, most = [], set(), 0
    sent = r.sent()
    while sent:  # a vehicle that answers every read at once, but for the four above
        assert not any(m.get_type() == "PARAM_REQUEST_LIST" for m in sent)
        reads = [m for m in sent if m.get_type() == "PARAM_REQUEST_READ"]
        assert all(m.param_index == -1 for m in reads)
        asked += [m.param_id for m in reads]
        unanswered |= {m.param_id for m in reads}
        most = max(most, len(unanswered))  # never more than ten wait (ArduPilot queues 25 for all)
        for m in reads:
            if m.param_id not in silent:
                unanswered.discard(m.param_id)
                r.feed(r.v(mav.MAVLink_param_value_message(m.param_id.encode(), 1.0, mav.MAV_PARAM_TYPE_REAL32,
                                                           880, 65535)))
        sent = r.sent()
    assert asked == list(WATCHED_PARAMS) and most == PARAM_READS_IN_FLIGHT == 10
    assert unanswered == set(silent)
    r.clock.advance(PARAM_QUIET_S + 0.01)
    r.link._upkeep(r.clock.now())
    again = [m.param_id for m in r.sent() if m.get_type() == "PARAM_REQUEST_READ"]
    assert again == ["FS_GCS_ENABLE", "MAV_GCS_SYSID", "MAV_GCS_SYSID_HI", "MAV_OPTIONS"]  # asked once more
    r.feed(r.v(mav.MAVLink_param_value_message(b"FS_GCS_ENABLE", 2.0, mav.MAV_PARAM_TYPE_REAL32, 880, 65535)))
    r.clock.advance(PARAM_QUIET_S + 0.01)
    r.link._upkeep(r.clock.now())  # the 4.1 firmware has no MAV_GCS_SYSID: never answered, not there
    p = r.link.health()["params"]
    assert (p["state"], p["count"], p["FS_GCS_ENABLE"]) == ("done", 880, 2.0) and "MAV_GCS_SYSID" not in p
    assert r.link.health()["frame"] == "Vectored" and r.link.health()["param_lists_asked"] == 0


def test_another_clients_list_download_pauses_the_stream_checks(rov):
    r = Rig(rov)
    r.connect()
    r.feed(r.v(mav.MAVLink_param_value_message(b"AHRS_EKF_TYPE", 3.0, mav.MAV_PARAM_TYPE_REAL32, 880, 7)))
    assert r.link.foreign_lists == 1 and "downloads the vehicle's parameter list" in r.link.notes[-1][2]
    r.feed(r.v(mav.MAVLink_param_value_message(b"AHRS_GPS_GAIN", 1.0, mav.MAV_PARAM_TYPE_REAL32, 880, 8)))
    assert r.link.foreign_lists == 1, "one download, one note"


def test_a_frame_other_than_the_vehicle_files_is_a_critical_event(rov):
    r = Rig(rov)
    r.connect()
    r.read_params(FRAME_CONFIG=2.0)
    (note,) = [n for n in r.link.notes if n[0] == "frame_mismatch"]
    assert note[1] == "critical" and "FRAME_CONFIG = 2 (Vectored 6DOF)" in note[2]


# --- samples ----------------------------------------------------------------------------------


def test_depth_is_the_pressure_over_rho_g_from_a_surface_pressure_taken_while_disarmed(rov):
    r = Rig(rov)
    r.connect()
    for hpa in (1013.0, 1013.5):  # the surface, disarmed: mean 1013.25 hPa
        r.feed(r.v(mav.MAVLink_scaled_pressure2_message(0, hpa, 0.0, 1850)))
        r.clock.advance(0.1)
    r.feed(r.v.heartbeat(armed=True))
    r.feed(r.v(mav.MAVLink_scaled_pressure2_message(0, 1062.3, 0.0, 1790)))  # armed: not the surface
    r.feed(r.v(mav.MAVLink_attitude_message(12_340, 0.1, -0.2, 1.5, 0.01, 0.02, 0.03)))
    s = r.link.read()
    assert r.link.depth.surface_pressure_pa == pytest.approx(101_325.0)
    assert s.depth_m == pytest.approx((106_230.0 - 101_325.0) / (1000.0 * 9.81))  # 0.5000 m
    assert (s.t, s.roll, s.pitch, s.yaw, s.p, s.q, s.r) == pytest.approx((12.34, 0.1, -0.2, 1.5, 0.01, 0.02, 0.03))
    assert s.water_temp_c == pytest.approx(17.9)
    assert r.link.depth_source == "SCALED_PRESSURE2"


def test_without_scaled_pressure2_the_depth_is_global_position_ints(rov):
    r = Rig(rov)
    r.connect()
    r.feed(r.v(mav.MAVLink_global_position_int_message(0, 0, 0, -420, -420, 0, 0, 0, 0)))
    r.feed(r.v(mav.MAVLink_attitude_message(1000, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    assert r.link.read().depth_m == pytest.approx(0.42) and r.link.depth_source == "GLOBAL_POSITION_INT"
    assert [n for n in r.link.notes if n[0] == "depth_source"][-1][1] == "warning"


@pytest.mark.parametrize("scheme", ["udpin", "tcp"])
def test_a_truncated_packet_or_a_false_start_costs_only_itself(rov, scheme):
    link = MavlinkLink(parse_mavlink_url(f"mavlink:{scheme}:127.0.0.1:5760"), rov, rate_hz=50.0)
    conn = SimpleNamespace(mav=mav.MAVLink(None))
    conn.mav.robust_parsing = True
    v = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    times = list(range(20, 220, 20))
    att = [mav.MAVLink_attitude_message(t, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6).pack(v) for t in times]
    assert len(att[2]) == 40  # 12 header, 28 payload, 2 CRC
    false_start = bytes([mav.PROTOCOL_MARKER_V2, 200, 0, 0, 7])  # claims a 200-byte payload
    truncated = att[2][:20]  # the parser completes it with the next packet's first 20 bytes
    got = []
    chunks = [att[0] + false_start, att[1], truncated] + att[3:]  # datagrams, or reads of a stream
    for i, chunk in enumerate(chunks):
        got += [(i, m.time_boot_ms) for m in link._parse(conn, chunk) if m.get_type() == "ATTITUDE"]
    # only the truncated packet is lost, and every other one comes out of the read that brought
    # its last byte: nothing waits behind the false start or the truncated packet
    assert got == [(i, t) for i, t in enumerate(times) if t != 60]
    if scheme == "udpin":  # each ends at its datagram's end
        assert link.datagrams_cut == 2 and link.rescans == 0
    else:
        # on a stream: the false start's header, once read (unknown message id 7 << 16 ...), is no
        # real frame's and is skipped at once; the truncated packet fails its CRC once completed by
        # the next one's bytes, which are scanned again
        assert link.datagrams_cut == 0 and link.rescans >= 2


@pytest.mark.parametrize("scheme", ["udpin", "tcp"])
def test_a_whole_false_frame_of_an_unknown_id_or_system_0_is_dropped_not_taken_for_a_system(rov, scheme):
    link = MavlinkLink(parse_mavlink_url(f"mavlink:{scheme}:127.0.0.1:5760"), rov, rate_hz=50.0)
    link._conn = SimpleNamespace(mav=mav.MAVLink(None), mav_loss=0)
    link._handle(Vehicle().heartbeat())
    conn = SimpleNamespace(mav=mav.MAVLink(None))
    conn.mav.robust_parsing = True
    # noise holding a start marker whose whole "frame" has arrived: id 0x555555 is in no dialect,
    # so pymavlink hands it out without a CRC check, as if system 7 had sent it
    unknown = bytes([mav.PROTOCOL_MARKER_V2, 3, 0, 0, 9, 7, 1, 0x55, 0x55, 0x55, 1, 2, 3, 0xAB, 0xCD])
    # a frame with a good CRC but system id 0, which no sender may use
    zero = mav.MAVLink_attitude_message(20, 0, 0, 0, 0, 0, 0).pack(mav.MAVLink(None, srcSystem=0, srcComponent=1))
    real = mav.MAVLink_attitude_message(40, 0, 0, 0, 0, 0, 0).pack(mav.MAVLink(None, srcSystem=1, srcComponent=1))
    got = link._parse(conn, unknown + zero + real)
    assert [m.get_type() for m in got] == ["UNKNOWN_5592405", "ATTITUDE", "ATTITUDE"]
    for m in got:
        link._handle(m)
    assert link.others == {} and link.unverified == 2
    assert link.health()["unverified"] == 2 and link.health()["other_systems"] == {}


@pytest.mark.parametrize("header,plausible", [
    (bytes([0xFD, 28, 0, 0, 0, 1, 1, 30, 0, 0]), True),   # ATTITUDE: 28 bytes at most
    (bytes([0xFD, 29, 0, 0, 0, 1, 1, 30, 0, 0]), False),  # longer than ATTITUDE can be
    (bytes([0xFD, 10, 0, 0, 0, 1, 1, 0x55, 0x55, 0x55]), False),  # no such message
    (bytes([0xFD, 28, 2, 0, 0, 1, 1, 30, 0, 0]), False),  # an incompatibility flag nobody defines
    (bytes([0xFD, 28, 1, 0, 0, 1, 1, 30, 0, 0]), True),   # signed: allowed
    (bytes([0xFD, 200, 0, 0]), True),                     # too little read to say
    (bytes([0xFE, 28, 0, 1, 1, 30]), True),               # MAVLink 1 ATTITUDE
    (bytes([0xFE, 200, 0, 1, 1, 30]), False),
])
def test_a_start_marker_is_believed_only_with_a_header_some_message_could_have(header, plausible):
    assert plausible_header(bytearray(b"\x00\x00" + header), 2) is plausible


def test_no_heartbeat_for_three_seconds_is_the_link_down(rov):
    r = Rig(rov)
    r.connect()
    r.clock.advance(HEARTBEAT_LOST_S - 0.001)
    assert r.link.ok
    r.clock.advance(0.001)
    assert not r.link.ok and r.link.read() is None
    r.link._check_heartbeat(r.clock.now())
    assert r.link.problem == "no HEARTBEAT from system 1 for 3.0 s"
    r.feed(r.v.heartbeat())
    assert r.link.ok and r.link.problem is None


def test_the_failsafe_timeout_on_this_link_is_three_control_periods(rov):
    part = {"vehicle": "bluerov2", "link": "mavlink:udpin:127.0.0.1:14550", "rate_hz": 50.0, "time_scale": 1.0,
            "seed": 0, "initial_depth_m": 0.0, "failsafe": {}, "orphan_timeout_s": 30.0}
    r = Rig(rov)
    f = build_flight(part, SteppedClock(), None, link=r.link)
    assert f.failsafes.monitor.link_timeout_s == pytest.approx(3 * 0.02)


def test_the_longest_wait_between_attitudes_is_reported_once_the_streams_run(rov):
    """What the link-lost timeout is up against: the longest interval between two ATTITUDEs at
    the reader, counted from STREAMS_SETTLE_S after the streams were set (before, they still
    run at the vehicle's default rates)."""
    r = Rig(rov)
    r.connect()
    r.link.streams_ready_at = r.clock.now()

    def attitude(ms, wait_s):
        r.clock.advance(wait_s)
        r.feed(r.v(mav.MAVLink_attitude_message(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))

    attitude(1000, 0.0)
    attitude(1020, 0.5)  # within the settling second: not counted
    attitude(1040, STREAMS_SETTLE_S)  # the first one after it, but the one before it was not
    assert r.link.health()["attitude_gap_max_ms"] == 0.0
    for k, wait_s in enumerate((0.020, 0.054, 0.006, 0.020, 0.031)):
        attitude(1060 + 20 * k, wait_s)
    h = r.link.health()
    assert h["attitude_gap_max_ms"] == 54.0 and h["attitude_gap_at_t"] == 1.08


# --- arming through the vehicle ------------------------------------------------------------------


def flight_of(r):
    out = []
    f = Flight(r.link.vehicle, r.link, r.clock, rate_hz=50.0, out=lambda topic, p: out.append((topic, p)))
    return f, out


def test_arming_waits_for_the_vehicles_ack_and_a_refusal_says_what_it_answered(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()
    f, out = flight_of(r)
    replies = []
    r.feed(r.v.ack(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_RESULT_UNSUPPORTED))  # streams settled
    r.sent()
    f.submit(Arm(), "api", replies.append)
    f.apply_pending()
    r.link._upkeep(r.clock.now())
    arm = [m for m in r.sent() if m.get_type() == "COMMAND_LONG"]
    assert (mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 1) in [(m.command, m.param1, m.target_system) for m in arm]
    assert replies == [] and not f.core.armed
    # the firmware answers FAILED, and queues its PreArm texts: they arrive after the ACK
    r.feed(r.v.ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_FAILED))
    f.apply_pending()
    assert replies == [], "the texts that follow a refusal are waited for"
    r.clock.advance(0.1)
    r.feed(r.v(mav.MAVLink_statustext_message(mav.MAV_SEVERITY_CRITICAL, b"PreArm: Leak detected")))
    r.clock.advance(PREARM_TEXTS_S)
    f.apply_pending()
    assert replies == [("error", "conflict", None, None, None,
                        "the vehicle refused to arm: MAV_RESULT_FAILED: PreArm: Leak detected")]
    assert not f.core.armed
    assert not [p for t, p in out if t == "command"], "a refused arm is not recorded as done"


def test_an_accepted_arm_arms_the_station_and_is_recorded_once(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()
    f, out = flight_of(r)
    replies = []
    f.submit(Arm(), "api", replies.append)
    f.apply_pending()
    r.link._upkeep(r.clock.now())
    r.feed(r.v.ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_ACCEPTED))
    f.apply_pending()
    assert replies[0][0] == "ok" and f.core.armed
    assert [p.name for t, p in out if t == "command"] == ["arm"]


def test_an_arm_without_answer_is_refused_after_the_timeout(rov):
    r = Rig(rov)
    r.connect()
    r.read_params()
    f, _ = flight_of(r)
    (d,) = [f.link.arming(f, arm=True)]
    r.clock.advance(ARM_TIMEOUT_S)
    assert d.poll() is WAITING
    r.clock.advance(0.001)
    with pytest.raises(Conflict, match="no COMMAND_ACK within 2 s"):
        d.poll()


def test_disarm_goes_neutral_at_once_and_the_vehicle_disarming_itself_disarms_the_station(rov):
    r = Rig(rov)
    r.connect()
    f, out = flight_of(r)
    f.core.arm()
    f.submit(Disarm(), "api", None)
    f.apply_pending()
    assert not f.core.armed, "neutral from this tick, before the vehicle answers"
    f.core.arm()
    r.feed(r.v.heartbeat(armed=True))
    r.feed(r.v.heartbeat(armed=False))  # the vehicle's own failsafe, or another ground station
    assert isinstance(f.inbox[-1][0], VehicleDisarmed) and f.inbox[-1][1] == "vehicle"
    f.apply_pending()
    assert not f.core.armed
    assert [p.code for t, p in out if t == "event"] == ["vehicle_disarmed_itself"]


def test_a_refused_mode_change_is_an_event(rov):
    r = Rig(rov)
    r.connect()
    r.feed(r.v.ack(mav.MAVLINK_MSG_ID_SET_MODE, mav.MAV_RESULT_DENIED))
    assert r.link.notes[-1] == ("vehicle_mode_refused", "warning",
                                "the vehicle refused the mode change: MAV_RESULT_DENIED")


def test_without_a_vehicle_arm_is_refused_and_disarm_never_is(rov):
    r = Rig(rov)
    f, _ = flight_of(r)
    replies = []
    f.submit(Arm(), "api", replies.append)
    f.submit(Disarm(), "api", replies.append)
    f.apply_pending()
    assert replies[0] == ("error", "conflict", None, None, None,
                          "no vehicle on udpin:127.0.0.1:14550 yet: nothing to arm")
    assert replies[1][0] == "ok" and not f.core.armed


def test_auto_depth_is_refused_while_the_vehicle_holds_depth_itself(rov):
    r = Rig(rov)
    r.connect()
    f, _ = flight_of(r)
    r.feed(r.v.heartbeat(mode=ardusub.MODE_NUMBERS["ALT_HOLD"]))
    with pytest.raises(Conflict, match="the vehicle is in ALT_HOLD"):
        SetModes(auto_depth=True).apply(f)
    # ALT_HOLD turns the yaw stick into a rate with the firmware's own heading hold
    with pytest.raises(Conflict, match="its own autopilot holds heading"):
        SetModes(auto_heading=True).apply(f)
    assert r.link.holds() == {"depth": "vehicle", "heading": "vehicle", "attitude": "vehicle"}
    assert not f.core.auto_heading and not f.core.auto_depth


# --- the loop locks onto the vehicle's samples --------------------------------------------------


def test_the_loop_grid_slews_to_just_after_the_samples_and_follows_them():
    period = 0.02
    arrivals = {"t": 0.0071}  # samples at 7.1 ms + k * 20 ms

    class Link:
        def read(self):
            return None

        def send(self, c):
            pass

    clock = SteppedClock(0.0)
    loop = ControlLoop(None, Link(), clock, rate_hz=50.0)
    loop.pace = lambda: arrivals["t"]
    ticks = []
    gen = loop._schedule(40)
    loop._timed_tick = lambda deadline: (ticks.append(deadline), deadline)[1]
    for deadline in gen:
        clock.t = deadline
    shifts = np.diff(ticks) - period
    assert np.all(np.abs(shifts) <= PACE_SLEW * period + 1e-12), "never more than the slew per tick"
    target = arrivals["t"] + PACE_MARGIN_S
    assert math.remainder(ticks[-1] - target, period) == pytest.approx(0.0, abs=1e-9)
    # the first deadline (20 ms) is 8.6 ms before the nearest target (28.6 ms): each deadline
    # moves 2 ms (the slew) later, the first one included, so the fifth tick sits on the target
    off0 = math.remainder(period - target, period)
    n = math.ceil(abs(off0) / (PACE_SLEW * period))
    assert n == 5
    assert ticks[:5] == pytest.approx([0.022, 0.044, 0.066, 0.088, 0.1086])
    assert all(abs(math.remainder(t - target, period)) < 1e-9 for t in ticks[n - 1:])


# --- the virtual ArduSub on vehicle time ---------------------------------------------------------


def command(c, *params):
    p = list(params) + [0.0] * (7 - len(params))
    return mav.MAVLink_command_long_message(1, 1, c, 0, *p).pack(GCS)


@pytest.fixture()
def sub(rov):
    return VirtualArduSub(rov, initial_depth_m=0.5)


def test_it_boots_as_an_ardupilot_submarine_in_manual(sub):
    msgs = decode(sub.advance(0.001))
    hb = msgs[0]
    assert (hb.get_type(), hb.type, hb.autopilot, hb.custom_mode) == (
        "HEARTBEAT", mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 19)
    assert [m.text for m in msgs if m.get_type() == "STATUSTEXT"] == ["ArduSub V4.1.2 (virtual)", "Frame: VECTORED"]


def test_message_intervals_put_attitude_on_their_grid(sub):
    sub.advance(0.5)
    ack = decode(sub.receive(command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 20_000)))
    assert [(m.command, m.result) for m in ack] == [(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_RESULT_ACCEPTED)]
    msgs = decode(sub.advance(1.5))
    times = [m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE"]
    # the firmware starts a new interval's bucket at the request (last_sent = now): the first
    # ATTITUDE one interval after it, then on the 20 ms grid
    assert times == list(range(520, 1501, 20))


def test_depth_is_sent_as_ardusub_does_in_three_messages(sub):
    sub._set_interval(mav.MAVLINK_MSG_ID_VFR_HUD, 100_000)
    msgs = decode(sub.advance(0.7))  # RAW_SENSORS at its default 2 Hz
    p2 = [m for m in msgs if m.get_type() == "SCALED_PRESSURE2"][-1]
    # barometer 0 is the enclosure's air sensor, 1 the Bar30 (a Pixhawk's layout)
    p0 = [m for m in msgs if m.get_type() == "SCALED_PRESSURE"][-1]
    assert p0.press_abs == pytest.approx(1013.25, abs=0.2)
    hud = [m for m in msgs if m.get_type() == "VFR_HUD"][-1]
    gpi = [m for m in msgs if m.get_type() == "GLOBAL_POSITION_INT"][-1]
    depth = (p2.press_abs * 100.0 - 101_325.0) / (1000.0 * 9.81)
    assert depth == pytest.approx(0.5, abs=0.01)
    assert hud.alt == pytest.approx(-depth, abs=0.01) and gpi.relative_alt == pytest.approx(-depth * 1000, abs=10)


def test_arming_is_acknowledged_or_refused_with_a_prearm_text(rov):
    sub = VirtualArduSub(rov, prearm_failure="Leak detected")
    sub.advance(0.001)
    msgs = decode(sub.receive(command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)))
    # the firmware answers MAV_RESULT_FAILED at once; its "PreArm:" text is queued behind
    assert [(m.get_type(), m.result) for m in msgs] == [("COMMAND_ACK", mav.MAV_RESULT_FAILED)]
    texts = [m.text for m in decode(sub.advance(0.002)) if m.get_type() == "STATUSTEXT"]
    assert texts == ["PreArm: Leak detected"] and not sub.armed
    ok = VirtualArduSub(rov)
    msgs = decode(ok.receive(command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)))
    assert msgs[0].result == mav.MAV_RESULT_ACCEPTED and ok.armed
    assert msgs[1].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED


def test_the_vectored_mixer_by_hand(sub):
    """RC1..RC6 (pitch, roll, throttle, yaw, forward, lateral) in MANUAL through ArduSub's vectored
    mixer, as thruster commands of the file (motors 1 and 2 push against T1's and T2's direction)."""
    sub.armed = True
    sub.rc = (1500, 1500, 1500, 1500, 1900, 1500)  # full surge: all four horizontals forward
    assert sub.mix() == pytest.approx([1, 1, 1, 1, 0, 0])
    sub.rc = (1500, 1500, 1500, 1500, 1500, 1900)  # full sway right
    assert sub.mix() == pytest.approx([-1, 1, 1, -1, 0, 0])
    sub.rc = (1500, 1500, 1500, 1500, 1900, 1900)  # both: motor sums 0, -2, 2, 0, each clipped on its own
    assert sub.mix() == pytest.approx([0, 1, 1, 0, 0, 0])
    sub.rc = (1500, 1500, 1300, 1500, 1500, 1500)  # throttle 0.25: half down, the verticals at +0.5
    assert sub.mix() == pytest.approx([0, 0, 0, 0, 0.5, 0.5])
    # half forward with 0.8 up: MOT_FV_CPLNG_K 1 cuts the rear pair's forward to 1 - 0.8 = 0.2
    sub.rc = (1500, 1500, 1820, 1500, 1700, 1500)
    assert sub.mix() == pytest.approx([0.5, 0.5, 0.2, 0.2, -0.8, -0.8])
    # yaw 0.8 with half forward: 1.3 on two motors, each clipped to 1 alone (not scaled together)
    sub.rc = (1500, 1500, 1500, 1820, 1700, 1500)
    assert sub.mix() == pytest.approx([-0.3, 1.0, -0.3, 1.0, 0, 0])
    sub.armed = False
    assert sub.mix() == pytest.approx(np.zeros(6))


def test_pilot_input_failsafe_disarms_after_fs_pilot_timeout(sub):
    sub.receive(command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    sub.receive(mav.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0).pack(GCS))
    for t in (1.0, 2.0):  # GCS heartbeats keep the GCS failsafe (2.5 s on 4.1) away
        sub.advance(t)
        sub.receive(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(GCS))
    sub.advance(2.99)
    assert sub.armed
    texts = [m.text for m in decode(sub.advance(3.02)) if m.get_type() == "STATUSTEXT"]
    assert texts == ["Lost manual control", "Disarming motors (failsafe)"] and not sub.armed


def test_gcs_failsafe_action_follows_fs_gcs_enable(rov):
    sub = VirtualArduSub(rov, initial_depth_m=0.5)
    sub.receive(mav.MAVLink_param_set_message(1, 1, b"FS_GCS_ENABLE", 3.0, 9).pack(GCS))
    sub.receive(mav.MAVLink_param_set_message(1, 1, b"FS_PILOT_INPUT", 0.0, 9).pack(GCS))
    sub.receive(command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    sub.receive(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(GCS))  # the GCS seen once
    sub.advance(2.6)  # 4.1: the fixed 2.5 s, checked at 3 Hz: 2.333 s is within it
    assert ardusub.MODES[sub.mode] == "MANUAL"
    texts = [m.text for m in decode(sub.advance(2.7)) if m.get_type() == "STATUSTEXT"]
    # the check at 2.667 s acts; its warning waits for 30 s of uptime
    assert texts == [] and ardusub.MODES[sub.mode] == "ALT_HOLD" and sub.armed
    texts = [(m.severity, m.text) for m in decode(sub.advance(61.0)) if m.get_type() == "STATUSTEXT"]
    assert texts == [(mav.MAV_SEVERITY_WARNING, "MYGCS: 255, heartbeat lost")] * 2  # at 30.33 s and 60.67 s


def test_gcs_failsafe_needs_the_gcs_seen_and_uses_fs_gcs_timeout_on_4_7(rov):
    never = VirtualArduSub(rov, firmware="4.7")
    never.params["FS_PILOT_INPUT"] = 0.0
    never.receive(command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    never.advance(40.0)
    assert never.armed and not never.gcs_failsafe, "no GCS ever seen: no GCS failsafe"
    sub = VirtualArduSub(rov, firmware="4.7")
    sub.params["FS_PILOT_INPUT"] = 0.0
    sub.receive(command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1))
    sub.receive(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(GCS))
    sub.advance(4.9)
    assert sub.armed  # 4.1 would have disarmed at 2.667 s
    sub.advance(5.01)  # FS_GCS_TIMEOUT = 5 s, FS_GCS_ENABLE = 2: disarm
    assert not sub.armed and sub.gcs_failsafe


def test_parameters_list_read_and_set(sub):
    t0 = sub.t
    msgs = decode(sub.receive(mav.MAVLink_param_request_list_message(1, 1).pack(GCS)))
    assert [m.text for m in msgs[:2]] == ["ArduSub V4.1.2 (virtual)", "Frame: VECTORED"]  # the banner
    # then the list, five every 100 ms (queued_param_send on a link without flow control)
    n = len(sub.params)
    msgs = [m for m in decode(sub.advance(t0 + n / 50.0 + 0.2)) if m.get_type() == "PARAM_VALUE"]
    assert [m.param_index for m in msgs] == list(range(n))
    assert not sub.channel.param_list_running
    assert {m.param_id: m.param_value for m in msgs}["FRAME_CONFIG"] == 1.0
    (m,) = decode(sub.receive(mav.MAVLink_param_set_message(1, 1, b"FS_PILOT_TIMEOUT", 1.5, 9).pack(GCS)))
    assert (m.param_id, m.param_value) == ("FS_PILOT_TIMEOUT", 1.5)
    # a read is answered in the next NEXT_PARAM slot (100 ms), not at once
    assert sub.receive(mav.MAVLink_param_request_read_message(1, 1, b"", 2).pack(GCS)) == b""
    t1 = sub.t
    (m,) = [m for m in decode(sub.advance(t1 + 0.1)) if m.get_type() == "PARAM_VALUE"]
    assert m.param_index == 2 and m.param_id == sub.param_names[2]


def test_set_mode_uses_ardusubs_custom_mode_numbers(sub):
    msgs = decode(sub.receive(mav.MAVLink_set_mode_message(1, 1, 2).pack(GCS)))
    assert (msgs[0].command, msgs[0].result) == (mav.MAVLINK_MSG_ID_SET_MODE, mav.MAV_RESULT_ACCEPTED)
    assert msgs[1].custom_mode == 2
    assert decode(sub.receive(mav.MAVLink_set_mode_message(1, 1, 4).pack(GCS)))[0].result == mav.MAV_RESULT_DENIED


def test_messages_for_another_system_are_not_obeyed(sub):
    assert sub.receive(mav.MAVLink_command_long_message(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(GCS)) == b""
    assert not sub.armed


def test_garbage_costs_only_itself_to_pymavlinks_parser(sub):
    sub._set_interval(mav.MAVLINK_MSG_ID_ATTITUDE, 20_000)
    p = mav.MAVLink(None)
    p.robust_parsing = True
    good = [m for m in p.parse_buffer(sub.advance(0.1)) if m.get_type() == "ATTITUDE"]
    junk = sub.garbage()
    after = sub.advance(0.2)
    msgs = p.parse_buffer(junk + after) or []
    assert p.total_receive_errors > 0
    atts = [m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE"]
    assert good and atts[-3:] == [160, 180, 200], "the stream carries on after the garbage"


def test_the_vehicle_logs_a_wake_up_that_sent_its_messages_late(rov):
    """``serve`` in real time, with an endpoint whose one read returns 250 ms after its deadline
    (a vehicle process the OS left asleep; far beyond what a busy machine adds by itself): that
    wake-up is logged with its lateness, and the messages that fell due meanwhile still leave,
    in vehicle-time order."""
    import threading
    import time

    from gcs.devices.ardusub.endpoint import LATE_WAKEUP_S, serve
    from sim.dynamics import warm_up

    INJECTED_S = 0.25

    class Endpoint:
        def __init__(self):
            self.reads = 0
            self.injected = False
            self.out = []

        def read(self, timeout):
            self.reads += 1
            # the late wake-up falls on a wait for a message that falls due (only those count as
            # the vehicle's lateness): the first such wait from the 30th read on, whichever read
            # that is on a machine as busy as this one may be
            due = vv.next_due()
            late = not self.injected and self.reads >= 30 and vv.t < due <= vv.t + 0.01
            self.injected = self.injected or late
            time.sleep(timeout + (INJECTED_S if late else 0.0))
            if self.reads >= 60 and self.injected:
                stop.set()
            return b""

        def write(self, data):
            self.out.append(data)

    warm_up()  # as `gcs device` does before it serves: the first step compiles
    vv = VirtualArduSub(rov, initial_depth_m=0.5)
    vv.advance(0.0)
    ep, stop, lines = Endpoint(), threading.Event(), []
    serve(ep, vv, stop, log=lines.append)
    injected = [(t, late) for t, late in vv.late if late >= INJECTED_S]
    assert len(injected) == 1, vv.late
    # one line per recorded wake-up, and none recorded below the threshold
    assert len(lines) == len(vv.late) and min(late for _, late in vv.late) > LATE_WAKEUP_S
    assert any(ln.startswith(f"woke {1e3 * injected[0][1]:.0f} ms after a message fell due") for ln in lines)
    # the latest wake-up of all is a recorded one (it is above the threshold)
    assert vv.summary()["late_max_ms"] == pytest.approx(1e3 * max(late for _, late in vv.late), abs=0.1)
    times = [m.time_boot_ms for m in decode(b"".join(ep.out)) if m.get_type() == "ATTITUDE"]
    assert times == sorted(times) and len(times) >= 2


def test_the_water_barometer_may_be_instance_0_and_the_air_one_reads_the_enclosure(rov):
    sub = VirtualArduSub(rov, initial_depth_m=0.5, water_baro=0)
    msgs = decode(sub.advance(0.7))  # RAW_SENSORS at its default 2 Hz: both instances
    p0 = [m for m in msgs if m.get_type() == "SCALED_PRESSURE"][-1]
    p1 = [m for m in msgs if m.get_type() == "SCALED_PRESSURE2"][-1]
    assert (p0.press_abs * 100.0 - 101_325.0) / (1000.0 * 9.81) == pytest.approx(0.5, abs=0.01)
    assert p1.press_abs == pytest.approx(1013.25, abs=0.2)  # the enclosure's air barometer


def test_newer_firmware_answers_set_mode_with_its_heartbeat_only(rov):
    old, new = VirtualArduSub(rov), VirtualArduSub(rov, firmware="4.7")
    for sub in (old, new):
        sub.advance(0.001)
    kinds_old = [m.get_type() for m in decode(old.receive(mav.MAVLink_set_mode_message(1, 1, 2).pack(GCS)))]
    kinds_new = [m.get_type() for m in decode(new.receive(mav.MAVLink_set_mode_message(1, 1, 2).pack(GCS)))]
    assert kinds_old == ["COMMAND_ACK", "HEARTBEAT"] and kinds_new == ["HEARTBEAT"]
    # MAV_CMD_DO_SET_MODE is acknowledged by both generations
    (ack,) = decode(new.receive(command(mav.MAV_CMD_DO_SET_MODE, 1, 19)))
    assert (ack.command, ack.result) == (mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED)


def test_a_read_by_name_is_answered_with_index_minus_one_and_an_unknown_name_not_at_all(rov):
    sub = VirtualArduSub(rov)
    assert sub.receive(mav.MAVLink_param_request_read_message(1, 1, b"JS_GAIN_DEFAULT", -1).pack(GCS)) == b""
    assert sub.receive(mav.MAVLink_param_request_read_message(1, 1, b"MAV_GCS_SYSID", -1).pack(GCS)) == b""
    (m,) = [m for m in decode(sub.advance(sub.t + 0.1)) if m.get_type() == "PARAM_VALUE"]  # the next slot
    assert (m.param_id, m.param_value, m.param_index, m.param_count) == ("JS_GAIN_DEFAULT", 0.5, 65535, 880)


def test_the_banner_comes_on_its_own_command(rov):
    sub = VirtualArduSub(rov)
    msgs = decode(sub.receive(command(mav.MAV_CMD_DO_SEND_BANNER)))
    assert (msgs[0].command, msgs[0].result) == (mav.MAV_CMD_DO_SEND_BANNER, mav.MAV_RESULT_ACCEPTED)
    assert [m.text for m in msgs[1:]] == ["ArduSub V4.1.2 (virtual)", "Frame: VECTORED"]
