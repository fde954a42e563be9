"""The vehicle session over MAVLink: what the station knows of the vehicle and asks of it.

Kept apart from the transport (:mod:`.transport`) because it is a state machine with no socket
and no thread of its own: it is fed one parsed message at a time (on the reader's thread) and
answers by queueing messages, so it is driven in the tests by messages and a stepped clock alone.
It holds the vehicle's session, started at its first HEARTBEAT and again when the heartbeat
comes back after a loss (the vehicle may have rebooted):

* heartbeat tracking: which system is the vehicle, its mode and arming, its heartbeat's age;
* arming: the station's reasons not to ask, the request and its COMMAND_ACK (and the PreArm
  texts that follow a refusal);
* parameters: the ones the station uses, read by name and paced (never the whole list), and
  other clients' list downloads, which slow every stream;
* the command queue: one COMMAND_LONG in flight at a time, sent again until acknowledged;
* streams: asked with SET_MESSAGE_INTERVAL (REQUEST_DATA_STREAM when refused), measured, and
  asked again when another client changes them;
* the newest sample: ATTITUDE with the newest depth.

Depth comes from SCALED_PRESSURE2 (the Bar30 on a BlueROV2), turned into metres with the
station's water density and a surface pressure taken while the vehicle is disarmed (the mean of
the last second of readings, frozen at arming): that is the raw measurement, with no estimator
of the autopilot between the sensor and NLPD+'s derivative term, and the same computation as
the serial link's (:func:`gcs.link.samples.depth_from_pressure`). GLOBAL_POSITION_INT's depth
(the autopilot's estimate, what QGroundControl shows) is the fallback when no SCALED_PRESSURE2
arrives, and is shown in the status next to it.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.authority import WATCHED as AUTHORITY_PARAMS
from gcs.link.mavlink.authority import Authority
from gcs.link.mavlink.conventions import MavMessage, mav
from gcs.link.mavlink.depth import DepthSource
from gcs.link.mavlink.drivers import INPUTS_RECENT_S, OtherDrivers
from gcs.link.mavlink.preflight import GCS_SYSID_PARAMS, failsafe_problems, gcs_sysid, gcs_sysid_problem
from gcs.link.mavlink.streams import StreamWatch
from gcs.link.mavlink.transport import MavlinkTransport
from gcs.link.mavlink.url import MavlinkUrl
from sim.sensors import SensorSample
from sim.vehicle import Vehicle

HEARTBEAT_LOST_S = 3.0
COMMAND_TIMEOUT_S = 1.0  # no COMMAND_ACK this long: sent again
COMMAND_TRIES = 3
PARAM_QUIET_S = 1.0  # a read unanswered this long: asked once more, then taken to be absent
#: Reads by name in flight at once: under half of what ArduPilot queues (25, for every client)
PARAM_READS_IN_FLIGHT = 10
#: a PARAM_VALUE of a list download the station did not ask for keeps "someone downloads" this long
FOREIGN_LIST_S = 0.5
#: how much slower ArduPilot sends every stream while it sends a parameter list
#: (GCS_MAVLINK::get_reschedule_interval_ms while _queued_parameter is set)
LIST_SLOWDOWN = 4.0
STREAMS_SETTLE_S = 1.0
WATCHED_PARAMS = ("FRAME_CONFIG", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_PILOT_INPUT", "FS_PILOT_TIMEOUT",
                  *GCS_SYSID_PARAMS, *AUTHORITY_PARAMS, "MOT_FV_CPLNG_K", "MAV_OPTIONS",
                  *(f"BTN{i}_FUNCTION" for i in range(16)))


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


class VehicleSession(MavlinkTransport):
    """The vehicle's state as its messages tell it, and what the station asks of it."""

    def __init__(self, url: MavlinkUrl, vehicle: Vehicle, *, rate_hz: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(url, clock=clock)
        self.vehicle = vehicle
        self.rate_hz = rate_hz
        self.rho_g = vehicle.water_density_kgm3 * vehicle.gravity_mps2
        #: set by the flight: ``report(command)`` submits what the vehicle reports (its disarming)
        self.report: Callable[[str], None] | None = None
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
        #: (command id, params, sent_at, tries) of the COMMAND_LONG awaiting its ACK
        self._pending_cmd: tuple[int, tuple[float, ...], float, int] | None = None
        self._cmd_queue: deque[tuple[int, tuple[float, ...]]] = deque()
        # samples
        self._att = None
        self._att_rx = -math.inf
        self.attitude_msgs = 0
        #: (longest interval between ATTITUDEs at the reader, vehicle time)
        self.attitude_gap: tuple[float, float | None] = (0.0, None)
        self._hud_depth = math.nan
        self._battery_v = math.nan
        self._latest: SensorSample | None = None
        self._latest_rx: float | None = None
        self.depth_source: str | None = None
        # arming
        self.arm_request: ArmRequest | None = None
        self._texts_since: list[str] = []
        # what the vehicle does with what it is sent, and who else drives it
        self.own = (url.sysid, ardusub.GCS_COMPONENT)
        self.drivers = OtherDrivers(self.own)
        self.depth = DepthSource(self.rho_g, water_baro=url.baro, asked_period_s=1.0 / rate_hz)
        self.streams = StreamWatch(ardusub.streams(rate_hz, self.depth.message_id), floor_period_s=1.0 / rate_hz)
        self.authority = Authority()

    # --- arming ------------------------------------------------------------------------------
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

    # --- the command queue -------------------------------------------------------------------
    def _command_msg(self, command: int, *params: float) -> MavMessage:
        p = list(params) + [0.0] * (7 - len(params))
        return mav.MAVLink_command_long_message(self.target or 0, self.target_component, command, 0, *p)

    def _command(self, command: int, *params: float) -> None:
        """A COMMAND_LONG that expects a COMMAND_ACK: one in flight at a time, sent again after
        COMMAND_TIMEOUT_S up to COMMAND_TRIES times."""
        self._cmd_queue.append((command, params))

    # --- each pass of the reader -------------------------------------------------------------
    def _each_pass(self, now: float) -> None:
        self._check_heartbeat(now)
        self._upkeep(now)

    def _reconnected(self) -> None:
        self.target = None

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

    # --- what the vehicle says ---------------------------------------------------------------
    def _handle(self, m: MavMessage) -> None:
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

    def _driver(self, kind: str, m: MavMessage) -> None:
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

    def _other(self, src: int, m: MavMessage) -> None:
        if m.get_type() == "HEARTBEAT" and m.type == mav.MAV_TYPE_GCS:
            return  # a ground station's heartbeat (ours echoed by a router, or another's): not a vehicle
        if src not in self.others:
            self.notes.append(("mavlink_other_system", "warning",
                               f"system id {src} on the link ignored ({m.get_type()}); flying system "
                               f"{self.target}" if self.target is not None else
                               f"system id {src} on the link ignored ({m.get_type()}): not a submarine"))
        self.others[src] = self.others.get(src, 0) + 1

    def _on_vehicle(self, m: MavMessage) -> None:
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

    def _on_heartbeat(self, m: MavMessage, now: float) -> None:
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

    def _on_attitude(self, m: MavMessage, now: float) -> None:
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

    def _on_command_ack(self, m: MavMessage) -> None:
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

    def _on_param(self, m: MavMessage, now: float) -> None:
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
