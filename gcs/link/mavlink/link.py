"""The vehicle link over MAVLink (pymavlink): the station as the ground station of an ArduSub sub.

``gcs run --link mavlink:URL`` flies an ArduSub vehicle through this class. As with the serial
link, the control loop never touches the socket: ``read()`` and ``send()`` only touch memory.

* The reader thread owns the connection: it parses every datagram or byte with pymavlink's
  parser (robust parsing: garbage and truncated packets become parser errors and cost only
  themselves), keeps the vehicle's HEARTBEAT, ATTITUDE, SCALED_PRESSURE2, SYS_STATUS, VFR_HUD
  and GLOBAL_POSITION_INT, sends the station's HEARTBEAT at 1 Hz, asks for the streams, reads
  the parameters and the firmware version once per connection, and reopens a TCP or serial
  connection that failed, with backoff.
* The writer thread sends what is queued: the newest MANUAL_CONTROL replaces one not yet
  written (only the newest matters), other messages keep their order.

Depth comes from SCALED_PRESSURE2 (the Bar30 on a BlueROV2), turned into metres with the
station's water density and a surface pressure taken while the vehicle is disarmed (the mean of
the last second of readings, frozen at arming): that is the raw measurement, with no estimator
of the autopilot between the sensor and NLPD+'s derivative term, and the same computation as
the serial link's (:func:`gcs.link.samples.depth_from_pressure`). GLOBAL_POSITION_INT's depth
(the autopilot's estimate, what QGroundControl shows) is the fallback when no SCALED_PRESSURE2
arrives, and is shown in the status next to it.

The wrench goes out as MANUAL_CONTROL (:func:`gcs.link.mavlink.conventions.manual_control`): the
loop's thruster commands are turned back into the wrench they apply, T f (the allocation's
``tau_applied``), normalised by the vehicle file's axis maxima.

Link health: ``ok`` is False while no HEARTBEAT came from the vehicle for
:data:`HEARTBEAT_LOST_S`; the failsafe monitor adds the 3-period ATTITUDE timeout (the vehicle's
sensor rate on this link is the control rate, which the station asks for).
"""

from __future__ import annotations

import logging
import math
import os
import select
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from gcs.link import WAITING, Deferred
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.authority import GAIN_INC, Authority, gain_button, presses_to_full
from gcs.link.mavlink.authority import WATCHED as AUTHORITY_PARAMS
from gcs.link.mavlink.conventions import mav, mavutil
from gcs.link.mavlink.depth import DepthSource
from gcs.link.mavlink.drivers import INPUTS_RECENT_S, OtherDrivers
from gcs.link.mavlink.preflight import GCS_SYSID_PARAMS, failsafe_problems, gcs_sysid, gcs_sysid_problem
from gcs.link.mavlink.streams import StreamWatch
from gcs.link.mavlink.url import MavlinkUrl
from gcs.link.reconnect import BACKOFF_S, reopen, stop_threads
from gcs.shared.errors import Conflict
from sim.sensors import SensorSample
from sim.vehicle import Vehicle, forces_from_commands

log = logging.getLogger(__name__)


def plausible_header(buf, i: int) -> bool:
    """Could the frame that starts at ``buf[i]`` be a real one, as far as its header is read?
    A known message id, a payload no longer than that message's, no unknown incompatibility
    flag (MAVLink 2: only signing). True while too little of the header has arrived to say."""
    n = len(buf) - i
    stx = buf[i]
    if stx == mav.PROTOCOL_MARKER_V2:
        if n < mav.HEADER_LEN_V2:
            return True
        length, flags = buf[i + 1], buf[i + 2]
        msgid = buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16
        if flags & ~mav.MAVLINK_IFLAG_SIGNED:
            return False
    elif stx == mav.PROTOCOL_MARKER_V1:
        if n < mav.HEADER_LEN_V1:
            return True
        length, msgid = buf[i + 1], buf[i + 5]
    else:
        return True  # not a start marker: the parser skips it as a bad prefix
    cls = mav.mavlink_map.get(msgid)
    return cls is not None and length <= cls.unpacker.size

HEARTBEAT_S = 1.0
HEARTBEAT_LOST_S = 3.0
COMMAND_TIMEOUT_S = 1.0  # no COMMAND_ACK this long: sent again
COMMAND_TRIES = 3
ARM_TIMEOUT_S = 2.0  # within the server's wait for the loop's answer (3 s)
PARAM_QUIET_S = 1.0  # a read unanswered this long: asked once more, then taken to be absent
#: Reads by name in flight at once: under half of what ArduPilot queues (25, for every client)
PARAM_READS_IN_FLIGHT = 10
#: a PARAM_VALUE of a list download the station did not ask for keeps "someone downloads" this long
FOREIGN_LIST_S = 0.5
#: how much slower ArduPilot sends every stream while it sends a parameter list
#: (GCS_MAVLINK::get_reschedule_interval_ms while _queued_parameter is set)
LIST_SLOWDOWN = 4.0
STREAMS_SETTLE_S = 1.0
LATENCY_KEEP = 20_000  # samples kept for the percentiles (5 min at 50 Hz and more)
LATENCY_EVERY_S = 1.0  # how stale the status's latency percentiles may be
#: the reader and writer are on the flight path: as the loop, they ask for SCHED_FIFO (one
#: above the loop, so a sample is parsed before the tick that flies on it)
IO_PRIORITY = 11
WATCHED_PARAMS = ("FRAME_CONFIG", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_PILOT_INPUT", "FS_PILOT_TIMEOUT",
                  *GCS_SYSID_PARAMS, *AUTHORITY_PARAMS, "MOT_FV_CPLNG_K", "MAV_OPTIONS",
                  *(f"BTN{i}_FUNCTION" for i in range(16)))
#: a refused arm's PreArm texts follow its COMMAND_ACK (the firmware queues them): wait this long for them
PREARM_TEXTS_S = 0.3


class MavlinkLinkError(RuntimeError):
    """The connection could not be opened at start-up."""


@dataclass
class ArmRequest:
    """One arm or disarm sent to the vehicle, answered by its COMMAND_ACK (or the timeout)."""

    arm: bool
    sent_at: float
    result: int | None = None  # MAV_RESULT_*
    why: str = ""  # what the vehicle said about it (STATUSTEXT)
    acked_at: float | None = None  # when its COMMAND_ACK came

    @property
    def done(self) -> bool:
        return self.result is not None

    def answer(self) -> str:
        if self.result is None:
            return "no COMMAND_ACK"
        name = mav.enums["MAV_RESULT"][self.result].name if self.result in mav.enums["MAV_RESULT"] else str(self.result)
        return name + (f": {self.why}" if self.why else "")


class MavlinkLink:
    kind = "mavlink"
    simulated = False

    def __init__(self, url: MavlinkUrl, vehicle: Vehicle, *, rate_hz: float,
                 clock=time.monotonic):
        self.url = url
        self.vehicle = vehicle
        self.rate_hz = rate_hz
        self.rho_g = vehicle.water_density_kgm3 * vehicle.gravity_mps2
        self.T = vehicle.thruster_matrix()
        self.lo, self.hi = vehicle.thruster_limits()
        from gcs.control.allocation import Allocator

        self.axis_max = Allocator(vehicle).axis_max
        self.clock = clock
        self.notes: deque[tuple[str, str, str]] = deque(maxlen=200)
        #: set by the flight: ``report(command)`` submits what the vehicle reports (its disarming)
        self.report = None
        self._conn = None
        self._lock = threading.Condition()
        self._out: list = []
        self._manual: tuple | None = None  # (x, y, z, r, sample arrival time or None)
        self._closing = False
        self._wake = threading.Event()
        self._threads: list[threading.Thread] = []
        self.problem: str | None = "not opened"
        # the vehicle
        self.target: int | None = None
        self.target_component = 1
        self.autopilot: int | None = None
        self.vehicle_armed = False
        self.mode: str | None = None
        self.custom_mode: int | None = None
        self.system_status: int | None = None
        self.firmware: str | None = None
        self.params: dict[str, float] = {}
        self.param_count: int | None = None
        self._param_last = -math.inf
        self._param_state = "none"  # none | reading | done
        #: reads by name: not yet asked, asked and unanswered (name -> (asked at, tries)), tries
        #: of the ones waiting to be asked again
        self._param_todo: deque[str] = deque()
        self._param_asked: dict[str, tuple[float, int]] = {}
        self._param_tries: dict[str, int] = {}
        self.foreign_list_until = -math.inf  # another client's list download under way until then
        self.foreign_lists = 0  # list downloads by other clients seen
        self.others: dict[int, int] = {}  # other system ids seen -> messages ignored
        self.unverified = 0  # frames dropped unread: unknown id (no CRC check possible) or system 0
        self._hb_rx = -math.inf
        self.heartbeats = 0
        # streams
        self.stream_method: str | None = None
        self.stream_acks: dict[str, str] = {}
        self._stream_todo: list[tuple[int, float]] = []
        self.streams_ready_at: float | None = None
        self._pending_cmd: tuple | None = None  # (command id, params, sent_at, tries)
        self._cmd_queue: deque = deque()
        # samples
        self._att = None
        self._att_rx = -math.inf
        self.attitude_msgs = 0
        self.attitude_gap = (0.0, None)  # (longest interval between ATTITUDEs at the reader, vehicle time)
        self._hud_depth = math.nan
        self._battery_v = math.nan
        self._latest: SensorSample | None = None
        self._latest_rx: float | None = None
        self.depth_source: str | None = None
        # arming
        self.arm_request: ArmRequest | None = None
        self._texts_since: list[str] = []
        # counters
        self.manual_sent = 0
        self.manual_invalid = 0
        self.connects = 0
        self.losses = 0
        self._latency: deque[float] = deque(maxlen=LATENCY_KEEP)
        self._latency_view: tuple[float, dict] | None = None  # (when, percentiles) last computed
        self.stale_periods = 0  # MANUAL_CONTROL sent from a sample already used
        self._last_used_rx: float | None = None
        self._read_rx: float | None = None
        self.io_realtime = False
        self.datagrams_cut = 0  # UDP datagrams that ended inside a packet
        self.rescans = 0  # failed frames whose bytes were given back to the parser
        # what the vehicle does with what it is sent, and who else drives it
        self.own = (url.sysid, ardusub.GCS_COMPONENT)
        self.drivers = OtherDrivers(self.own)
        self.depth = DepthSource(self.rho_g, water_baro=url.baro, asked_period_s=1.0 / rate_hz)
        self.streams = StreamWatch(ardusub.streams(rate_hz, self.depth.message_id), floor_period_s=1.0 / rate_hz)
        self.authority = Authority()
        try:
            from gcs.link.mavlink.mixer import MotorMap

            self.motor_map = MotorMap(vehicle)
        except ValueError:
            self.motor_map = None  # a frame other than the vectored one: no mixer model
        self._buttons: deque[int] = deque()  # button masks for the next MANUAL_CONTROLs
        self.authority_request: dict | None = None
        self.param_lists_asked = 0  # PARAM_REQUEST_LIST the writer sent (the station never asks: must stay 0)
        self._normalised: tuple | None = None  # (commands, their normalised wrench) of the last predict()

    # --- the link interface ------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        return (self._conn is not None and self.target is not None
                and self.clock() - self._hb_rx < HEARTBEAT_LOST_S)

    def read(self) -> SensorSample | None:
        """The newest sample (ATTITUDE with the newest depth); never waits."""
        if not self.ok:
            return None
        with self._lock:
            self._read_rx = self._latest_rx
            return self._latest

    def last_arrival(self) -> float | None:
        """When (station clock) the newest ATTITUDE arrived: the loop ticks just after it."""
        return None if self._latest_rx is None else self._latest_rx

    def send(self, commands) -> None:
        """The wrench the loop's thruster commands apply, as the next MANUAL_CONTROL."""
        c = np.asarray(commands, dtype=float)
        if c.shape != (6,) or not np.all(np.isfinite(c)):
            self.manual_invalid += 1
            c, commands = np.zeros(6), None  # neutral, never what predict() made of them
        x, y, z, r = self.authority.manual_control(self._normalise(commands, c))
        with self._lock:
            self._manual = (x, y, z, r, self._read_rx)
            self._lock.notify()

    def _normalise(self, commands, c) -> np.ndarray:
        """The wrench the thruster commands apply, as fractions of each axis' maximum; the one
        :meth:`predict` computed this tick for the same commands is taken, not computed again."""
        cached = self._normalised
        if commands is not None and cached is not None and cached[0] is commands:
            return cached[1]
        return ardusub.normalised(self.T @ forces_from_commands(c, self.lo, self.hi), self.axis_max)

    def neutral(self) -> None:
        with self._lock:
            self._manual = (*ardusub.NEUTRAL, None)
            self._lock.notify()

    # --- arming and modes (called on the loop's thread; they only queue) ---------------------
    def attach(self, report) -> None:
        """What the vehicle does on its own that the station must follow, told by name."""
        self.report = report

    def arming(self, flight, *, arm: bool, accept_vehicle_failsafes: bool = False):
        """Arm or disarm the vehicle; answered by its COMMAND_ACK. On an accepted arm the
        station arms too; a refusal is a Conflict (409) with the vehicle's answer."""
        if self.target is None:
            if not arm:
                return None  # nothing to tell; the station is disarmed already (never refused)
            raise Conflict(f"no vehicle on {self.url} yet: nothing to arm")
        if arm:
            problems = self.arm_problems(accept_vehicle_failsafes=accept_vehicle_failsafes)
            if problems:
                raise Conflict("arming refused before asking the vehicle: " + "; ".join(problems))
        req = self.request_arming(arm)

        def poll():
            if not req.done:
                if self.clock() - req.sent_at <= ARM_TIMEOUT_S:
                    return WAITING
                req.result, req.why = mav.MAV_RESULT_FAILED, f"no COMMAND_ACK within {ARM_TIMEOUT_S:g} s"
            if req.result != mav.MAV_RESULT_ACCEPTED and req.acked_at is not None \
                    and self.clock() - req.acked_at < PREARM_TEXTS_S:
                return WAITING  # the PreArm texts follow the ACK
            if req.result != mav.MAV_RESULT_ACCEPTED and req.acked_at is not None:
                req.why = "; ".join(self._texts_since)
            if req.result != mav.MAV_RESULT_ACCEPTED:
                what = "arm" if arm else "disarm"
                raise Conflict(f"the vehicle refused to {what}: {req.answer()}"
                                      + ("" if arm else "; the station sends neutral"))
            if arm:
                flight.core.arm()
            return None

        return Deferred(poll)

    def arm_problems(self, *, accept_vehicle_failsafes: bool = False) -> list[str]:
        """Why the station will not ask the vehicle to arm (empty: it may ask)."""
        now = self.clock()
        out = []
        if self._param_state != "done":
            out.append("the vehicle's parameters are not read yet")
        if (why := gcs_sysid_problem(self.params, self.own[0])) is not None:
            out.append(why)
        if not accept_vehicle_failsafes:
            out += [p + " (or arm with accept_vehicle_failsafes)" for p in failsafe_problems(self.params)]
        for d in self.drivers.present(now):
            # a router sends another station's MANUAL_CONTROL to the vehicle only (it has a
            # target): its heartbeats are what the station sees of a driver that may be streaming
            what = (f"streams inputs ({d.inputs} MANUAL_CONTROL/RC_CHANNELS_OVERRIDE seen)"
                    if now - d.last_input_t < INPUTS_RECENT_S else f"sends GCS heartbeats ({d.heartbeats} seen)")
            out.append(f"another driver {what} as the vehicle's GCS ({d.name}): the vehicle takes its sticks and "
                       "buttons as the station's; close it, or fly under a system id of the station's own (?sysid=N)")
        if (why := self.depth.at_arming(now)) is not None:
            out.append(why)
        return out

    def request_arming(self, arm: bool) -> ArmRequest:
        """Send MAV_CMD_COMPONENT_ARM_DISARM; the request is answered by the COMMAND_ACK."""
        req = ArmRequest(arm, self.clock())
        self.arm_request = req
        self._texts_since = []
        # at once, not behind the session's other commands; its own timeout (ARM_TIMEOUT_S)
        self._queue(self._command_msg(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0))
        return req

    def request_full_authority(self) -> dict:
        """Bring the vehicle to pilot gain 1, on the pilot's explicit choice: JS_GAIN_MAX = 1 if
        lower and JS_GAIN_DEFAULT = 1 (the gain the vehicle boots with), then the gain_inc button
        (the one whose BTNn_FUNCTION is 42) pressed until the gain is JS_GAIN_MAX. Each press is
        one MANUAL_CONTROL with the button's bit, then one without: the firmware acts on the
        edge. Done when the vehicle reports PilotGain 1. Refused while the vehicle is armed (the
        gain would jump under the station's wrench)."""
        if self.target is None or self._param_state != "done":
            raise Conflict("no vehicle parameters yet: the gain's parameters are not known")
        if self.vehicle_armed:
            raise Conflict("the vehicle is armed: change its pilot gain while it is disarmed")
        p = dict(self.params)
        writes = {}
        if p.get("JS_GAIN_MAX", 1.0) < 1.0:
            writes["JS_GAIN_MAX"] = 1.0
        if p.get("JS_GAIN_DEFAULT", 0.5) != 1.0:
            writes["JS_GAIN_DEFAULT"] = 1.0
        for name, value in writes.items():
            self._queue(mav.MAVLink_param_set_message(self.target, self.target_component, name.encode(), value,
                                                      mav.MAV_PARAM_TYPE_REAL32))
        button = gain_button(p, GAIN_INC)
        gain = self.authority.gain if self.authority.gain is not None else 0.5
        presses = 0 if button is None else presses_to_full(gain, {**p, **writes})
        with self._lock:
            # two neutral messages first: the parameter writes go out before the first press
            self._buttons.extend([0, 0] + [1 << button, 0] * presses if button is not None else [])
        self.authority_request = {"writes": writes, "button": button, "presses": presses,
                                  "from_gain": gain, "asked_at": round(self.clock(), 3)}
        self.notes.append(("vehicle_authority_requested", "info",
                           f"bringing the vehicle to pilot gain 1: writes {writes or 'nothing'}, "
                           + (f"{presses} press(es) of button {button} (gain_inc)" if button is not None
                              else "no button has gain_inc (BTNn_FUNCTION = 42): the gain changes at the next boot")))
        return self.authority_request

    def depth_held_by_vehicle(self) -> str | None:
        if self.mode in ("ALT_HOLD", "SURFACE"):
            return (f"the vehicle is in {self.mode}: its own autopilot holds depth; "
                    "set the vehicle mode to MANUAL (PUT /api/v1/vehicle/mode) to use the station's auto-depth")
        return None

    def request_mode(self, name: str) -> None:
        """SET_MODE with ArduSub's custom mode number (the HEARTBEAT then shows the mode)."""
        num = ardusub.MODE_NUMBERS[name]
        if self.target is None:
            return
        self._queue(mav.MAVLink_set_mode_message(self.target, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, num))

    # --- life cycle --------------------------------------------------------------------------
    def open(self) -> None:
        try:
            self._conn = self._connect()
        except (OSError, ValueError) as exc:
            raise MavlinkLinkError(f"cannot open MAVLink connection {self.url}: {exc}") from None
        self.connects += 1
        self.problem = "waiting for the vehicle's HEARTBEAT"
        self.notes.append(("mavlink_open", "info", f"MAVLink connection {self.url} open"))
        for target, name in ((self._reader, "mavlink-reader"), (self._writer, "mavlink-writer")):
            t = threading.Thread(target=self._realtime_thread, args=(target,), name=name, daemon=True)
            t.start()
            self._threads.append(t)

    def close(self) -> None:
        """Neutral and disarm are written before the connection closes (station exit, SIGTERM)."""
        if self.target is not None:
            self.neutral()
            self._queue(self._command_msg(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0))
        stop_threads(self)
        conn, self._conn = self._conn, None
        if conn is not None:
            try:
                conn.close()
            except OSError:
                pass

    def _realtime_thread(self, target) -> None:
        if os.environ.get("GCS_REALTIME") != "0":
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(IO_PRIORITY))
                self.io_realtime = True
            except (OSError, AttributeError):
                pass
        target()

    def _connect(self):
        u = self.url
        kw = dict(source_system=ardusub.GCS_SYSTEM, source_component=ardusub.GCS_COMPONENT,
                  dialect="ardupilotmega", robust_parsing=True)
        if u.scheme == "serial":
            return mavutil.mavlink_connection(u.path, baud=u.baud, **kw)
        if u.scheme == "tcp":
            return mavutil.mavlink_connection(u.device, retries=0, **kw)
        return mavutil.mavlink_connection(u.device, **kw)

    # --- sending -----------------------------------------------------------------------------
    def _queue(self, msg) -> None:
        with self._lock:
            self._out.append(msg)
            self._lock.notify()

    def _command_msg(self, command: int, *params: float):
        p = list(params) + [0.0] * (7 - len(params))
        return mav.MAVLink_command_long_message(self.target or 0, self.target_component, command, 0, *p)

    def _command(self, command: int, *params: float) -> None:
        """A COMMAND_LONG that expects a COMMAND_ACK: one in flight at a time, sent again after
        COMMAND_TIMEOUT_S up to COMMAND_TRIES times."""
        self._cmd_queue.append((command, params))

    def _writer(self) -> None:
        while True:
            with self._lock:
                while not (self._closing or self._out or self._manual is not None):
                    self._lock.wait()
                out, self._out = self._out, []
                manual, self._manual = self._manual, None
                closing = self._closing
            conn = self._conn
            if conn is not None:
                try:
                    if manual is not None and self.target is not None:
                        with self._lock:
                            buttons = self._buttons.popleft() if self._buttons else 0
                        conn.mav.send(mav.MAVLink_manual_control_message(self.target, *manual[:4], buttons))
                        self.manual_sent += 1
                        self._account(manual[4])
                    for m in out:
                        if m.get_type() == "PARAM_REQUEST_LIST":
                            self.param_lists_asked += 1  # what the tests check stays 0
                        conn.mav.send(m)
                except OSError as exc:
                    self._fail(f"MAVLink write failed: {exc}")
            if closing:
                return

    def _account(self, rx: float | None) -> None:
        """Latency of one MANUAL_CONTROL: from its ATTITUDE's arrival to now (it has left).
        Counted once the streams run at the control rate (STREAMS_SETTLE_S after their setup)."""
        if rx is None or self.streams_ready_at is None or rx < self.streams_ready_at + STREAMS_SETTLE_S:
            return
        if rx == self._last_used_rx:
            self.stale_periods += 1
            return
        self._last_used_rx = rx
        self._latency.append(self.clock() - rx)

    # --- the reader --------------------------------------------------------------------------
    def _fail(self, why: str) -> None:
        if self.url.scheme in ("udpin", "udpout"):
            return  # a UDP socket has no connection to lose: the heartbeat timeout says it
        conn, self._conn = self._conn, None
        if conn is not None:
            self.losses += 1
            self.problem = why
            self.notes.append(("mavlink_lost", "critical", why))
            try:
                conn.close()
            except OSError:
                pass

    def _recv(self, conn) -> bytes:
        fd = conn.port.fileno() if hasattr(conn.port, "fileno") else conn.fd
        r, _, _ = select.select([fd], [], [], 0.01)
        if not r:
            return b""
        if self.url.scheme == "tcp":
            try:
                data = conn.port.recv(65536)
            except (BlockingIOError, InterruptedError):
                return b""
            if not data:
                raise ConnectionError("closed by the vehicle")
            return data
        return conn.recv(65536) or b""

    def _parse(self, conn, data: bytes) -> list:
        """The messages in ``data``, through pymavlink's parser, so that garbage costs only itself.

        * A frame that fails (bad CRC, a truncated packet completed by the next one's bytes, a
          false start marker in noise) has consumed the length its header claimed; the bytes
          after its first one are given back to the parser, so a real packet among them is
          still found (pymavlink's robust mode alone would skip them all).
        * Over UDP a datagram holds whole packets (MAVLink never splits one across datagrams),
          so what a datagram leaves unfinished is counted as an error and dropped at its end,
          instead of waiting for the next datagram's bytes."""
        p = conn.mav
        out = []
        m = p.parse_char(data)
        while True:
            if m is None:
                if p.buf_len() == 0 or plausible_header(p.buf, p.buf_index):
                    break
                # a start marker whose header no real frame has (an unknown message, a length
                # beyond the message's): skip it now rather than wait for the bytes it claims,
                # which would hold up every real frame behind it (a stream has no datagrams)
                p.buf_index += 1
                p.expected_length = mav.HEADER_LEN_V1 + 2
                self.rescans += 1
                m = p.parse_char(b"")
                continue
            if m.get_type() == "BAD_DATA" and m.reason != "Bad prefix" and len(m.data) > 1:
                p.buf = bytearray(m.data[1:]) + p.buf[p.buf_index:]
                p.buf_index, p.expected_length = 0, mav.HEADER_LEN_V1 + 2
                self.rescans += 1
            out.append(m)
            m = p.parse_char(b"")
        if self.url.scheme in ("udpin", "udpout") and p.buf_len() > 0:
            p.buf, p.buf_index, p.expected_length = bytearray(), 0, mav.HEADER_LEN_V1 + 2
            p.total_receive_errors += 1
            self.datagrams_cut += 1
        return out

    def _reader(self) -> None:
        backoff = BACKOFF_S[0]
        next_hb = 0.0
        while not self._closing:
            conn = self._conn
            if conn is None:
                conn, backoff, closing = reopen(self._wake, backoff, self._connect, (OSError, ValueError))
                if closing:
                    return
                if conn is None:
                    continue
                self._conn = conn
                self.connects += 1
                self.target = None
                self.notes.append(("mavlink_open", "info", f"MAVLink connection {self.url} open again"))
                continue
            try:
                data = self._recv(conn)
            except (OSError, ConnectionError, ValueError) as exc:
                self._fail(f"MAVLink connection {self.url} lost: {exc}")
                continue
            if data:
                for m in self._parse(conn, data):
                    if m.get_type() != "BAD_DATA":
                        conn.post_message(m)  # pymavlink's per-system sequence-loss count
                    self._handle(m)
            now = self.clock()
            if now >= next_hb:
                next_hb = now + HEARTBEAT_S
                self._queue(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID,
                                                          0, 0, mav.MAV_STATE_ACTIVE, 3))
            self._check_heartbeat(now)
            self._upkeep(now)

    def _check_heartbeat(self, now: float) -> None:
        if self.target is not None and now - self._hb_rx >= HEARTBEAT_LOST_S and self.problem is None:
            self.problem = f"no HEARTBEAT from system {self.target} for {now - self._hb_rx:.1f} s"
            self.notes.append(("mavlink_heartbeat_lost", "critical", self.problem))

    def _upkeep(self, now: float) -> None:
        """Commands waiting for their ACK, the stream requests, the parameter download."""
        if self.target is None:
            return
        p = self._pending_cmd
        if p is not None and now - p[2] > COMMAND_TIMEOUT_S:
            command, params, _, tries = p
            if tries >= COMMAND_TRIES:
                self._pending_cmd = None
                self._on_ack(command, None)
            else:
                self._pending_cmd = (command, params, now, tries + 1)
                self._queue(self._command_msg(command, *params))
        if self.streams_ready_at is not None and now - self.streams_ready_at > STREAMS_SETTLE_S:
            self._compensate(now <= self.foreign_list_until, now)
            for msg_id in self.streams.nudges(now, (mav.MAVLINK_MSG_ID_ATTITUDE, self.depth.message_id)):
                self._queue(self._command_msg(mav.MAV_CMD_REQUEST_MESSAGE, float(msg_id)))
            self._reassert(now)
        if self._pending_cmd is None and self._cmd_queue:
            command, params = self._cmd_queue.popleft()
            self._pending_cmd = (command, params, now, 1)
            self._queue(self._command_msg(command, *params))
        if self._param_state == "reading":
            self._pace_reads(now)

    def _compensate(self, slowed: bool, now: float) -> None:
        """Another client's parameter download makes ArduPilot send every stream four times
        slower until it ends: the station asks for its streams four times faster for as long
        (within the firmware's fastest, MIN_INTERVAL_S), so they keep arriving at its rate, and
        back when it ends."""
        factor = LIST_SLOWDOWN if slowed else 1.0
        if factor == self.streams.boost:
            return
        self.streams.boosted(factor, now)
        if self.stream_method != "SET_MESSAGE_INTERVAL":
            return
        for msg_id in self.streams.streams:
            self._queue(self._command_msg(mav.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id),
                                          1e6 / self.streams.ask_hz(msg_id)))

    def _reassert(self, now: float) -> None:
        """Ask again for the rate of each stream that another client changed (StreamWatch)."""
        due = self.streams.due(now)
        if not due:
            return
        names = ", ".join(mav.mavlink_map[m].msgname for m in due if m in mav.mavlink_map)
        self.notes.append(("mavlink_streams_reasserted", "warning",
                           f"stream rate changed by another client ({names}): asked again"))
        if self.stream_method == "SET_MESSAGE_INTERVAL":
            for msg_id in due:
                # at once, not behind the queue: a slowed ATTITUDE stretches every period
                self._queue(self._command_msg(mav.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id),
                                              1e6 / self.streams.ask_hz(msg_id)))
        else:
            groups = ardusub.data_streams(self.rate_hz)
            for stream, ids in ardusub.STREAM_GROUPS.items():
                if any(m in due for m in ids) and stream in groups:
                    self._queue(mav.MAVLink_request_data_stream_message(
                        self.target, self.target_component, stream, max(1, round(groups[stream])), 1))

    # --- the link's own conditions (alarms), read on the loop's thread each tick ---------------
    def conditions(self, station_armed: bool) -> dict[str, tuple[bool, str, str, str | None]]:
        now = self.clock()
        out: dict[str, tuple[bool, str, str, str | None]] = {}
        why = self.streams.overridden() if self.target is not None else None
        out["streams_overridden"] = (why is not None, "warning", why or "", None)
        why = self.drivers.alarm(now)
        out["other_driver"] = (why is not None, "warning", why or "", None)
        why = self.depth.check(now) if self.target is not None else None
        out["depth_disagreement"] = (why is not None, "critical", why or "", "depth_off")
        elsewhere = self.vehicle_armed and not station_armed and self.target is not None \
            and (self.arm_request is None or not self.arm_request.arm or self.arm_request.done)
        out["vehicle_armed_elsewhere"] = (elsewhere, "critical",
                                          "the vehicle armed itself or was armed by another ground station while "
                                          "the station is disarmed: the station sends neutral; disarm it, or arm "
                                          "the station" if elsewhere else "", None)
        a = self.authority
        held = a.refusal("depth") if (a.input_hold or a.roll_pitch) else None
        out["vehicle_input_hold"] = (held is not None, "critical", held or "", "auto_off")
        low = a.refusal("depth") if a.gain is not None and not held else None
        out["vehicle_authority"] = (low is not None, "warning", low or "", "auto_off")
        holds = self.holds()
        mode_heading = holds["heading"] == "vehicle"
        out["vehicle_holds_heading"] = (mode_heading, "info",
                                        f"the vehicle's {self.mode} holds its heading: the station's auto-heading is "
                                        "off" if mode_heading else "", "heading_off")
        return out

    def sample_period_s(self) -> float:
        return self.streams.sample_period_s()

    def predict(self, alloc):
        """What the vehicle applies of the loop's allocation (the telemetry reports this): the
        MANUAL_CONTROL the commands become, within the authority the gain leaves, through
        ArduSub's own mixer (``output_armed_stabilizing_vectored``: each motor clipped on its own,
        forward thrust cut under heave by MOT_FV_CPLNG_K). The commands themselves go to
        :meth:`send` unchanged. A frame the mixer model does not know: the allocation as it is."""
        if self.motor_map is None:
            return alloc
        from gcs.control.allocation import Allocation
        from gcs.link.mavlink.mixer import MotorInputs, vectored

        n = self._normalise(None, alloc.commands)
        self._normalised = (alloc.commands, n)  # send() gets the same commands this tick
        frac = np.asarray(self.authority.fraction())
        reached = np.clip(n, -frac, frac)
        inputs = MotorInputs(roll=0.0, pitch=0.0, yaw=reached[3], thr01=0.5 - 0.5 * reached[2],
                             forward=reached[0], lateral=reached[1])
        # MOT_n_DIRECTION makes each motor push the way its factor says on a vehicle set up
        # right: the prediction takes the frame as built, only the coupling from the parameters
        out = vectored(inputs, {"MOT_FV_CPLNG_K": self.params.get("MOT_FV_CPLNG_K", 1.0)})
        forces = self.motor_map.thruster_forces(out)
        sat = np.zeros(6, dtype=bool)
        sat[self.motor_map.index] = np.abs(out) >= 1.0 - 1e-9
        if np.any(np.abs(n - reached) > 1e-9):  # beyond the gain's authority: the stick is full
            sat |= np.abs(alloc.commands) > 0.0
        return Allocation(forces=forces, commands=alloc.commands, tau_applied=self.T @ forces, saturated=sat)

    def holds(self) -> dict[str, str]:
        """Which loop holds which axis: the vehicle's own mode, or the station (its auto modes)."""
        vehicle_depth = self.mode in ("ALT_HOLD", "SURFACE")
        vehicle_heading = self.mode in ("ALT_HOLD", "STABILIZE", "SURFACE")
        return {"depth": "vehicle" if vehicle_depth else "station", "heading": "vehicle" if vehicle_heading
                else "station", "attitude": "vehicle" if self.mode in ("ALT_HOLD", "STABILIZE") else "none"}

    def heading_held_by_vehicle(self) -> str | None:
        if self.holds()["heading"] == "vehicle":
            return (f"the vehicle is in {self.mode}: its own autopilot holds heading (the pilot's yaw is a rate "
                    "there); set the vehicle mode to MANUAL to use the station's auto-heading")
        return None

    def auto_refusal(self, axis: str) -> str | None:
        """Why the station's auto mode on ``axis`` may not engage on this vehicle now."""
        return self.authority.refusal(axis)

    # --- what the vehicle says ---------------------------------------------------------------
    def _handle(self, m) -> None:
        kind = m.get_type()
        if kind == "BAD_DATA":
            return  # counted by the parser (total_receive_errors)
        src = m.get_srcSystem()
        if isinstance(m, mav.MAVLink_unknown) or src == 0:
            # pymavlink returns a frame of an unknown id without checking its CRC (it has no CRC
            # extra to check it with), and no sender may use system id 0 (the broadcast address):
            # either is line noise that happened to hold a start marker
            self.unverified += 1
            return
        if src == self.drivers.gcs_sysid and (src, m.get_srcComponent()) != self.own:
            self._driver(kind, m)
        if self.target is None:
            if kind == "HEARTBEAT" and m.type == mav.MAV_TYPE_SUBMARINE:
                self._on_vehicle(m)
            elif kind == "HEARTBEAT" and m.type != mav.MAV_TYPE_GCS:
                self._other(src, m)  # something that is not a submarine
            return
        if src != self.target:
            self._other(src, m)
            return
        now = self.clock()
        self.streams.arrived(m.get_msgId(), now)
        if kind == "ATTITUDE":
            self._on_attitude(m, now)
        elif kind == self.depth.message:
            self.depth.pressure(m.press_abs, m.temperature, now, armed=self.vehicle_armed)
        elif kind == "HEARTBEAT":
            if m.get_srcComponent() == self.target_component:
                self._on_heartbeat(m, now)
        elif kind == "GLOBAL_POSITION_INT":
            self.depth.autopilot(-m.relative_alt / 1000.0, now)
        elif kind == "NAMED_VALUE_FLOAT":
            name = m.name.rstrip("\x00") if isinstance(m.name, str) else m.name.decode(errors="replace").rstrip("\x00")
            if self.authority.named_value(name, m.value):
                self.notes.append(("vehicle_authority", "info", f"vehicle {name} = {m.value:g}"))
        elif kind == "VFR_HUD":
            self._hud_depth = -m.alt
        elif kind == "SYS_STATUS":
            self._battery_v = m.voltage_battery / 1000.0 if m.voltage_battery != 0xFFFF else math.nan
        elif kind == "COMMAND_ACK":
            self._on_command_ack(m)
        elif kind == "PARAM_VALUE":
            self._on_param(m, now)
        elif kind == "STATUSTEXT":
            text = m.text.rstrip("\x00") if isinstance(m.text, str) else m.text.decode(errors="replace")
            self._texts_since.append(text)
            self._gain_text(text)
            self.notes.append(("vehicle_text", ardusub.severity_of(m.severity), f"vehicle: {text}"))
        elif kind == "AUTOPILOT_VERSION":
            self.firmware = ardusub.firmware_version(m.flight_sw_version)

    def _driver(self, kind: str, m) -> None:
        """A message from a sender the vehicle takes for its GCS (other than the station)."""
        hb = kind == "HEARTBEAT" and m.type == mav.MAV_TYPE_GCS
        new = self.drivers.seen(kind, m.get_srcSystem(), m.get_srcComponent(), self.clock(), gcs_heartbeat=hb)
        if new is not None:
            self.notes.append(("other_driver", "warning",
                               f"{new.name} sends {kind} as the vehicle's GCS (system id {self.drivers.gcs_sysid}): "
                               "the vehicle takes its inputs and heartbeats as the station's"))

    def _gain_text(self, text: str) -> None:
        """ "#Gain is 75%" / "#Gain: 75%": the vehicle's pilot gain changed (any station's button)."""
        if text.startswith("#Gain"):
            digits = "".join(c for c in text.split("%")[0] if c.isdigit())
            if digits and self.authority.named_value("PilotGain", int(digits) / 100.0):
                self.notes.append(("vehicle_authority", "info", f"vehicle pilot gain {digits} % ({text})"))

    def _other(self, src: int, m) -> None:
        if m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_GCS:
            return  # a ground station's heartbeat (ours echoed by a router, or another's): not a vehicle
        if src not in self.others:
            self.notes.append(("mavlink_other_system", "warning",
                               f"system id {src} on the link ignored ({m.get_type()}); flying system "
                               f"{self.target}" if self.target is not None else
                               f"system id {src} on the link ignored ({m.get_type()}): not a submarine"))
        self.others[src] = self.others.get(src, 0) + 1

    def _on_vehicle(self, m) -> None:
        self.target = m.get_srcSystem()
        self.target_component = m.get_srcComponent()
        self.autopilot = m.autopilot
        self.notes.append(("vehicle_heartbeat", "info",
                           f"vehicle system {self.target} (submarine, autopilot "
                           f"{mav.enums['MAV_AUTOPILOT'][m.autopilot].name}) on {self.url}"))
        self._on_heartbeat(m, self.clock())
        self._start_session()

    def _start_session(self) -> None:
        """What is asked once per vehicle session: streams, firmware version, parameters."""
        self._stream_todo = list(ardusub.streams(self.rate_hz, self.depth.message_id).items())
        self.stream_method = "SET_MESSAGE_INTERVAL"
        self.stream_acks = {}
        self.streams_ready_at = None
        self._cmd_queue.clear()
        self._pending_cmd = None
        for msg_id, hz in self._stream_todo:
            self._command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)
        self._command(mav.MAV_CMD_REQUEST_MESSAGE, float(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
        # the firmware's banner (version, frame) as STATUSTEXTs, without a parameter list
        self._command(mav.MAV_CMD_DO_SEND_BANNER)
        self._param_last = self.clock()
        self.streams = StreamWatch(ardusub.streams(self.rate_hz, self.depth.message_id),
                                   floor_period_s=1.0 / self.rate_hz)
        # The parameters the station uses, by name: never the whole list, armed or not. ArduPilot
        # sends a list five parameters every 100 ms (several hundred: many seconds) and slows
        # every stream of the channel fourfold until it ends (GCS_MAVLINK::get_reschedule_interval_ms).
        self.params, self.param_count = {}, None
        self._param_state = "reading"
        self._param_todo = deque(WATCHED_PARAMS)
        self._param_asked = {}
        self._pace_reads(self._param_last)

    def _pace_reads(self, now: float) -> None:
        """Keep at most PARAM_READS_IN_FLIGHT reads unanswered. ArduPilot queues 25 reads at
        most, shared by every client, and drops the rest unanswered (GCS_MAVLINK::
        handle_param_request_read); a read unanswered for PARAM_QUIET_S is asked once more, and
        after that the parameter is taken to be absent (the firmware drops unknown names
        silently)."""
        again = []
        for name, (at, tries) in list(self._param_asked.items()):
            if name in self.params:
                del self._param_asked[name]
            elif now - at > PARAM_QUIET_S:
                del self._param_asked[name]
                if tries < 2:
                    again.append(name)
                    self._param_tries[name] = tries + 1
        self._param_todo.extendleft(reversed(again))  # first, in the order first asked
        while self._param_todo and len(self._param_asked) < PARAM_READS_IN_FLIGHT:
            name = self._param_todo.popleft()
            if name in self.params:
                continue
            self._param_asked[name] = (now, self._param_tries.pop(name, 1))
            self._queue(mav.MAVLink_param_request_read_message(self.target, self.target_component,
                                                               name.encode(), -1))
        if not self._param_todo and not self._param_asked:
            self._param_state = "done"
            self._params_done()

    def _on_heartbeat(self, m, now: float) -> None:
        was_lost = now - self._hb_rx >= HEARTBEAT_LOST_S and self.heartbeats > 0
        self._hb_rx = now
        self.heartbeats += 1
        if was_lost:
            self.notes.append(("mavlink_heartbeat_back", "info", f"HEARTBEAT from system {self.target} again"))
        self.problem = None
        armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        mode = ardusub.MODES.get(m.custom_mode, str(m.custom_mode))
        if mode != self.mode and self.mode is not None:
            self.notes.append(("vehicle_mode", "info", f"vehicle mode {self.mode} -> {mode}"))
        self.mode, self.custom_mode, self.system_status = mode, m.custom_mode, m.system_status
        if armed != self.vehicle_armed:
            self.vehicle_armed = armed
            self.notes.append(("vehicle_armed" if armed else "vehicle_disarmed", "info" if armed else "warning",
                               f"vehicle reports {'armed' if armed else 'disarmed'}"))
            if not armed and self.report is not None:
                self.report("disarmed")
        if was_lost:
            self._start_session()  # the vehicle may have rebooted: ask again

    def _on_attitude(self, m, now: float) -> None:
        depth, source = self.depth.depth(now)
        if source != self.depth_source and source is not None:
            self.notes.append(("depth_source", "info" if source == self.depth.message else "warning",
                               f"depth from {source}"))
            self.depth_source = source
        s = SensorSample(t=m.time_boot_ms / 1000.0, pressure_pa=self.depth.pressure_pa, depth_m=depth,
                         roll=m.roll, pitch=m.pitch, yaw=m.yaw, p=m.rollspeed, q=m.pitchspeed,
                         r=m.yawspeed, water_temp_c=self.depth.water_temp_c, battery_v=self._battery_v,
                         internal_pressure_pa=math.nan, internal_temp_c=math.nan)
        with self._lock:
            prev_rx = self._latest_rx if self._latest is not None else None
            self._latest, self._latest_rx = s, now
            self.attitude_msgs += 1
        ready = self.streams_ready_at
        if prev_rx is not None and ready is not None and prev_rx >= ready + STREAMS_SETTLE_S \
                and now - prev_rx > self.attitude_gap[0]:
            # the longest wait between two ATTITUDEs at the reader, once the streams run at the
            # control rate: what the link-lost timeout is up against on this link
            self.attitude_gap = (now - prev_rx, s.t)

    def _on_command_ack(self, m) -> None:
        p = self._pending_cmd
        if p is not None and m.command == p[0]:
            self._pending_cmd = None
            self._on_ack(m.command, m.result)
        elif m.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            self._on_ack(m.command, m.result)
        elif m.command == mav.MAV_CMD_REQUEST_MESSAGE:
            pass  # a one-shot asked for a silent stream (StreamWatch.nudges): its message is the answer
        elif m.command == mav.MAV_CMD_SET_MESSAGE_INTERVAL and m.result != mav.MAV_RESULT_ACCEPTED:
            # the answer to a rate asked again (not behind the session's queue)
            self.notes.append(("mavlink_streams", "warning", "the vehicle refused a stream rate asked again: "
                               f"{mav.enums['MAV_RESULT'][m.result].name}"))
        elif m.command in (mav.MAVLINK_MSG_ID_SET_MODE, mav.MAV_CMD_DO_SET_MODE) and m.result:
            self.notes.append(("vehicle_mode_refused", "warning",
                               f"the vehicle refused the mode change: {mav.enums['MAV_RESULT'][m.result].name}"))

    def _on_ack(self, command: int, result: int | None) -> None:
        """A COMMAND_ACK (or None: none came after COMMAND_TRIES sends)."""
        if command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id, _ = self._stream_todo.pop(0) if self._stream_todo else (None, None)
            name = mav.mavlink_map[msg_id].msgname if msg_id in mav.mavlink_map else str(msg_id)
            self.stream_acks[name] = "no answer" if result is None else mav.enums["MAV_RESULT"][result].name
            if result != mav.MAV_RESULT_ACCEPTED and self.stream_method == "SET_MESSAGE_INTERVAL":
                self._fallback_streams(name, result)
            elif not self._stream_todo:
                self.streams_ready_at = self.clock()
        elif command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            req = self.arm_request
            if req is not None and not req.done:
                req.why = "; ".join(self._texts_since)
                req.acked_at = self.clock()
                req.result = mav.MAV_RESULT_FAILED if result is None else result

    def _fallback_streams(self, name: str, result: int | None) -> None:
        """The firmware ignores or refuses SET_MESSAGE_INTERVAL: REQUEST_DATA_STREAM instead."""
        self.stream_method = "REQUEST_DATA_STREAM"
        self.streams_ready_at = self.clock()
        self._cmd_queue = deque(c for c in self._cmd_queue if c[0] != mav.MAV_CMD_SET_MESSAGE_INTERVAL)
        self._stream_todo = []
        self.notes.append(("mavlink_streams", "warning",
                           f"SET_MESSAGE_INTERVAL for {name}: "
                           f"{'no answer' if result is None else mav.enums['MAV_RESULT'][result].name}; "
                           "asking with REQUEST_DATA_STREAM"))
        for stream, hz in ardusub.data_streams(self.rate_hz).items():
            self._queue(mav.MAVLink_request_data_stream_message(self.target, self.target_component,
                                                                stream, max(1, round(hz)), 1))

    def _on_param(self, m, now: float) -> None:
        """A PARAM_VALUE: the answer to one of the station's reads by name (index −1), a write's
        echo, or one of another client's list download (index ≥ 0: the station never asks by
        index), during which the vehicle's streams run four times slower."""
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode().rstrip("\x00")
        self.param_count = m.param_count
        if m.param_index != 0xFFFF:  # uint16: 0xFFFF is the firmware's -1
            if now > self.foreign_list_until:
                self.foreign_lists += 1
                self.notes.append(("vehicle_params_listed", "info",
                                   "another ground station downloads the vehicle's parameter list: every stream "
                                   "runs four times slower until it ends (ArduPilot's stream slowdown)"))
            self.foreign_list_until = now + FOREIGN_LIST_S
        if name not in WATCHED_PARAMS:
            return
        self.params[name] = float(m.param_value)
        self._param_last = now
        if self._param_state == "done":
            self.authority.from_params(self.params)  # a write's echo, or another client's change
            self._gcs_sysid_known()
        else:  # its read is answered: the next one may go
            self._pace_reads(now)

    def _gcs_sysid_known(self) -> None:
        g = gcs_sysid(self.params)
        if g is not None:
            self.drivers.gcs_sysid = int(g[1])

    def _params_done(self) -> None:
        self.authority.from_params(self.params)
        self._gcs_sysid_known()
        frame = self.params.get("FRAME_CONFIG")
        self.notes.append(("vehicle_params", "info", f"{len(self.params)} vehicle parameters read by name "
                                                     f"(of {self.param_count} the vehicle has)"))
        want = self.vehicle.ardusub.frame_config if self.vehicle.ardusub else None
        if frame is not None and want is not None and int(frame) != want:
            self.notes.append(("frame_mismatch", "critical",
                               f"vehicle FRAME_CONFIG = {int(frame)} ({ardusub.FRAMES.get(int(frame), '?')}) but "
                               f"vehicle file {self.vehicle.name} is frame {want} ({ardusub.FRAMES.get(want, '?')}): "
                               "the MANUAL_CONTROL scaling assumes the file's thrusters"))

    # --- views -------------------------------------------------------------------------------
    def latency(self) -> dict:
        """Percentiles of the kept latencies, recomputed at most every LATENCY_EVERY_S: the status
        that shows them is built on the loop's thread four times a second, and sorting 20,000
        samples each time would cost it about 1.6 ms."""
        now = self.clock()
        cached = self._latency_view
        if cached is not None and now - cached[0] < LATENCY_EVERY_S:
            return cached[1]
        a = np.fromiter(self._latency, float, len(self._latency)) * 1e3
        pct = (lambda q: round(float(np.percentile(a, q)), 3)) if a.size else (lambda q: None)
        view = {"n": int(a.size), "p50_ms": pct(50), "p99_ms": pct(99),
                "max_ms": round(float(a.max()), 3) if a.size else None}
        self._latency_view = (now, view)
        return view

    def health(self) -> dict:
        conn = self._conn
        parser = conn.mav if conn is not None else None
        now = self.clock()
        frame = self.params.get("FRAME_CONFIG")
        with self._lock:
            n_att, latest = self.attitude_msgs, self._latest
        return {
            "url": str(self.url),
            "connected": conn is not None,
            "problem": self.problem,
            "system_id": self.target,
            "autopilot": None if self.autopilot is None else mav.enums["MAV_AUTOPILOT"][self.autopilot].name,
            "firmware": self.firmware,
            "frame": None if frame is None else ardusub.FRAMES.get(int(frame), str(int(frame))),
            "mode": self.mode,
            "vehicle_armed": self.vehicle_armed,
            "params": {"received": len(self.params), "count": self.param_count, "state": self._param_state,
                       **{k: self.params[k] for k in WATCHED_PARAMS if k in self.params}},
            "streams": {"method": self.stream_method, "acks": dict(self.stream_acks)},
            "depth_source": self.depth_source,
            "surface_pressure_pa": self.depth.surface_pressure_pa,
            "surface_from": self.depth.surface_from,
            "water_baro": self.depth.instance,
            "depth_disagreement_m": None if not math.isfinite(self.depth.disagreement_m)
            else round(self.depth.disagreement_m, 3),
            "holds": self.holds(),
            "authority": self.authority.view(),
            "authority_request": self.authority_request,
            "measured_streams": self.streams.view(),
            "sample_period_ms": round(1e3 * self.streams.sample_period_s(), 1),
            "stream_reasserts": self.streams.total_overrides,
            "other_drivers": self.drivers.view(now),
            "station_sysid": self.own[0],
            "param_lists_asked": self.param_lists_asked,
            "foreign_param_lists": self.foreign_lists,
            "autopilot_depth_m": (self.depth.autopilot_depth_m if math.isfinite(self.depth.autopilot_depth_m)
                                  else None),
            "heartbeat_age_s": None if math.isinf(self._hb_rx) else round(now - self._hb_rx, 3),
            "attitude_msgs": n_att,
            "attitude_t": None if latest is None else latest.t,
            "attitude_gap_max_ms": round(1e3 * self.attitude_gap[0], 1), "attitude_gap_at_t": self.attitude_gap[1],
            "manual_control_sent": self.manual_sent,
            "stale_periods": self.stale_periods,
            "latency": self.latency(),
            "other_systems": {str(k): v for k, v in self.others.items()},
            "parser": None if parser is None else {
                "packets": parser.total_packets_received, "bytes": parser.total_bytes_received,
                "errors": parser.total_receive_errors},
            "seq_lost": 0 if conn is None else conn.mav_loss,
            "datagrams_cut": self.datagrams_cut,
            "rescans": self.rescans,
            "unverified": self.unverified,
            "connects": self.connects,
            "losses": self.losses,
            "io_realtime": self.io_realtime,
        }
