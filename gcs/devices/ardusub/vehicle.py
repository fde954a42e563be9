"""A virtual ArduSub vehicle: the simulator behind the MAVLink that ArduSub speaks.

:class:`VirtualArduSub` does no I/O and reads no clock (like :class:`gcs.devices.board.VirtualVehicle`):
``receive(data)`` takes bytes from a ground station at the present vehicle time and returns the
bytes to answer, ``advance(t)`` integrates the physics to vehicle time ``t`` and returns the
messages that fell due on the way. :mod:`gcs.devices.ardusub.endpoint` runs it in real time over TCP or
UDP. Everything MAVLink goes through pymavlink's ardupilotmega dialect, MAVLink 2.

What it reproduces of ArduSub, for what a ground station uses: HEARTBEAT as a submarine with the
ArduPilot autopilot id and ArduSub's custom modes; ATTITUDE; SCALED_PRESSURE2 (the Bar30);
VFR_HUD and GLOBAL_POSITION_INT carrying the depth as ArduSub does (negative altitude); SYS_STATUS
with a 4S battery; STATUSTEXT at boot and on refusals; COMMAND_ACK for every COMMAND_LONG;
arming and disarming with pre-arm refusals; SET_MODE and MAV_CMD_DO_SET_MODE (MANUAL, STABILIZE,
ALT_HOLD, SURFACE); MANUAL_CONTROL through the vectored frame's mixer; the parameter protocol
(list, read, set; the banner texts on a list request); message intervals
(MAV_CMD_SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM);
MAV_CMD_REQUEST_MESSAGE for AUTOPILOT_VERSION; the GCS-heartbeat and pilot-input failsafes
(FS_GCS_ENABLE, FS_PILOT_INPUT, FS_PILOT_TIMEOUT). What it does not: its EKF, the
STABILIZE/ALT_HOLD controllers beyond a plain PD on roll/pitch and depth, missions, GUIDED,
RC receivers, the camera mount and lights hardware, relays and servos, logging, signing.

The pilot-input path follows ArduSub's firmware (docs/mavlink.md, section 10):
MANUAL_CONTROL is accepted only from the GCS system id (``SYSID_MYGCS`` on 4.1,
``MAV_GCS_SYSID``/``_HI`` on 4.7) addressed to this vehicle (target 0 is refused); it goes
through :class:`gcs.devices.ardusub.joystick.Joystick` (gain, trims, input hold, buttons) to RC PWM
values, which reach the mixer as ``(pwm - 1500) / 400``. An accepted MANUAL_CONTROL is also a
GCS heartbeat. The pilot-input failsafe runs as on a real vehicle (it is compiled out of SITL):
``last_pilot_input`` starts at 0, so "Lost manual control" goes out about FS_PILOT_TIMEOUT after
boot if no joystick input came, and its disarm does nothing to a disarmed vehicle. The GCS
failsafe needs the GCS seen once, warns "MYGCS: <id>, heartbeat lost" every 30 s (not before
30 s of uptime, armed or not) and acts only armed, after 2.5 s on 4.1 and FS_GCS_TIMEOUT on
4.7. STATUSTEXTs raised while handling a message are queued and leave at the next
``advance`` (after the COMMAND_ACK), as the firmware queues its texts.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from gcs.control.allocation import Allocator
from gcs.devices.ardusub.baro import ATMOSPHERE_PA, Barometers
from gcs.devices.ardusub.channel import Channel
from gcs.devices.ardusub.joystick import Joystick
from gcs.devices.ardusub.modes import OnboardModes, VehicleState
from gcs.devices.ardusub.params import GCS_SYSID_PARAM, GENERATIONS, default_params
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.conventions import mav
from gcs.link.mavlink.mixer import MotorMap, vectored
from sim.simulator import Simulator
from sim.vehicle import Vehicle

#: late wake-ups kept for the summary (the newest)
LATE_KEEP = 1000

MAX_PHYSICS_STEP_S = 0.01
BATTERY_V = 15.8  # a charged 4S lithium battery, what a BlueROV2 carries
FS_GCS_TIMEOUT_FIXED_S = 2.5  # 4.1 (Gen A/B): FS_GCS_TIMEOUT_MS, a constant; 4.7 has the FS_GCS_TIMEOUT param
GCS_WARN_EVERY_S = 30.0  # "MYGCS: <id>, heartbeat lost" at most this often
PILOT_CHECK_S, GCS_CHECK_S = 1.0 / 50.0, 1.0 / 3.0  # fifty_hz_loop and three_hz_loop
#: the version each generation reports
FIRMWARE_VERSIONS = {"4.1": "4.1.2", "4.7": "4.7.0-dev"}
#: ArduSub's FS_GCS_ENABLE and FS_PILOT_INPUT actions
FS_DISABLED, FS_WARN, FS_DISARM, FS_DEPTH_HOLD, FS_SURFACE = 0, 1, 2, 3, 4
#: what MAV_CMD_REQUEST_MESSAGE can ask for (besides AUTOPILOT_VERSION): what _message builds
REQUESTABLE = frozenset({mav.MAVLINK_MSG_ID_HEARTBEAT, mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_SYS_STATUS,
                         mav.MAVLINK_MSG_ID_VFR_HUD, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                         mav.MAVLINK_MSG_ID_SCALED_PRESSURE, mav.MAVLINK_MSG_ID_SCALED_PRESSURE2,
                         mav.MAVLINK_MSG_ID_SCALED_PRESSURE3, mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT})
#: the SCALED_PRESSURE message of each barometer instance
PRESSURE_IDS = (mav.MAVLINK_MSG_ID_SCALED_PRESSURE, mav.MAVLINK_MSG_ID_SCALED_PRESSURE2,
                mav.MAVLINK_MSG_ID_SCALED_PRESSURE3)


@dataclass
class Received:
    """What the vehicle was sent, for tests and ``gcs device``'s summary."""

    counts: dict[str, int] = field(default_factory=dict)
    manual: list[tuple[float, tuple[int, int, int, int]]] = field(default_factory=list)
    arm_commands: list[tuple[float, bool, int]] = field(default_factory=list)  # (t, arm, result)
    gaps: int = 0  # MANUAL_CONTROL arriving more than 1.5 periods after the previous one
    gap_times: list[float] = field(default_factory=list)
    garbage: int = 0


class VirtualArduSub:
    """ArduSub's MAVLink behaviour around a :class:`Simulator`; no I/O, no clock."""

    def __init__(self, vehicle: Vehicle, *, seed: int = 0, initial_depth_m: float = 0.0, sysid: int = 1,
                 prearm_failure: str | None = None, message_interval: bool = True, log=None,
                 keep_manual: int = 100_000, silent_after_s: float | None = None,
                 garbage_every_s: float | None = None, firmware: str = "4.1", gcs_sysid: int | None = None,
                 js_gain: float | None = None, water_baro: int = 1):
        if vehicle.ardusub is None:
            raise ValueError(f"vehicle = {vehicle.name!r} has no [ardusub] table: not an ArduSub frame")
        if not 1 <= sysid <= 254:
            raise ValueError(f"sysid = {sysid} is outside the allowed range [1, 254]")
        if firmware not in GENERATIONS:
            raise ValueError(f"firmware = {firmware!r} is not one of {', '.join(GENERATIONS)}")
        if gcs_sysid is not None and not 1 <= gcs_sysid <= 255:
            raise ValueError(f"gcs_sysid = {gcs_sysid} is outside the allowed range [1, 255]")
        if js_gain is not None and not 0.0 < js_gain <= 1.0:
            raise ValueError(f"js_gain = {js_gain} is outside the allowed range (0, 1]")
        self.generation = firmware
        self.vehicle = vehicle
        self.frame = vehicle.ardusub
        self.sim = Simulator(vehicle, seed=seed, initial_depth_m=initial_depth_m)
        self.sysid = sysid
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=mav.MAV_COMP_ID_AUTOPILOT1)
        self.mav.robust_parsing = True
        self.params = default_params(firmware, self.frame.frame_config, sysid)
        self.gcs_sysid_param = GCS_SYSID_PARAM[firmware]
        if gcs_sysid is not None:
            self.params[self.gcs_sysid_param] = float(gcs_sysid)
        if js_gain is not None:
            self.params["JS_GAIN_DEFAULT"] = js_gain
        self.param_names = list(self.params)
        self.joystick = Joystick(self.params, firmware)  # init_joystick: the gain from JS_GAIN_*
        if firmware == "4.1":
            self.version = self.frame.firmware if self.frame.firmware.startswith("4.1.") else FIRMWARE_VERSIONS["4.1"]
        else:
            self.version = FIRMWARE_VERSIONS[firmware]
        self.prearm_failure = prearm_failure
        self.silent_after_s = silent_after_s
        self.garbage_every_s = garbage_every_s
        self._garbage_due = garbage_every_s or 0.0
        self.garbage_sent = 0
        # wake-ups of the serving process later than endpoint.LATE_WAKEUP_S: (vehicle time, seconds late)
        self.late: deque[tuple[float, float]] = deque(maxlen=LATE_KEEP)
        self.late_max_s = 0.0
        self._rng = np.random.default_rng(seed + 1)
        self.message_interval = message_interval
        self.log = log or (lambda msg: None)
        self.keep_manual = keep_manual
        alloc = Allocator(vehicle)
        self.axis_max = alloc.axis_max
        # motor order: ArduSub's motor k is thruster self.motor_index[k]
        names = [t.name for t in vehicle.thrusters]
        self.motor_index = [names.index(n) for n in self.frame.motors]
        self.t = 0.0
        self.armed = False
        self.mode = ardusub.MODE_NUMBERS["MANUAL"]
        #: the one MAVLink channel every ground station behind a router shares: its stream
        #: groups and intervals, the parameter download and its slowdown (gcs.devices.ardusub.channel)
        self.channel = Channel(firmware)
        self.baro = Barometers(water_baro, seed=seed + 2)
        # it booted at the surface (the autopilot's ground pressure is the air's, Sub::init_ardupilot's
        # calibrate) and was then put in the water at initial_depth_m
        self.baro.update(0.0, ATMOSPHERE_PA, self.sim.sense().water_temp_c)
        self.motors = MotorMap(vehicle)  # ArduSub's motor k -> the file's thruster, with its sign
        self.modes = OnboardModes(self.params, firmware=self.version)
        self.inputs = np.zeros(4)  # normalised surge, sway, heave (down), yaw: the mixer's input
        self.rc = self.joystick.rc  # RC1..RC6 PWM (pitch, roll, throttle, yaw, forward, lateral)
        self.last_manual_t = -math.inf
        self.manual_period_s: float | None = None
        #: sysid_mygcs_seen: the last HEARTBEAT, MANUAL_CONTROL (or 4.7 RC override) from the GCS
        self.gcs_seen_t: float | None = None
        self.last_pilot_input_t = 0.0  # the firmware's last_pilot_input_ms starts at 0 (boot)
        self._gcs_warn_t = 0.0
        self._pilot_check_due = self._gcs_check_due = 0.0
        self._pilot_checks = self._gcs_checks = 0
        self.gcs_failsafe = False
        self.pilot_failsafe = False
        self._texts: list[tuple[int, str]] = []  # STATUSTEXTs queued for the next advance
        self.applied_tau = np.zeros(6)  # the wrench the mixer applied at the latest step
        self.peak_heave_n = 0.0  # max |applied tau_z| since arming
        self.received = Received()
        self.boot_texts = [f"ArduSub V{self.version} (virtual)",
                           f"Frame: {ardusub.FRAMES.get(self.frame.frame_config, '?').upper()}"]
        self._booted = False
        self._armed_at = 0.0
        #: vehicle time of the first message from a ground station (fault timers count from it)
        self.first_contact_t = math.inf
        self.dt_last = 0.0

    # --- encoding ----------------------------------------------------------------------------
    def _pack(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def _text(self, severity: int, text: str) -> bytes:
        self.log(text)
        return self._pack(mav.MAVLink_statustext_message(severity, text.encode()[:50]))

    def _queue_text(self, severity: int, text: str) -> None:
        """``gcs().send_text``: queued, it leaves with the next :meth:`advance`."""
        self._texts.append((severity, text))

    def is_gcs(self, sysid: int) -> bool:
        """``GCS::sysid_is_gcs``: SYSID_MYGCS (4.1); MAV_GCS_SYSID, or the range up to
        MAV_GCS_SYSID_HI when that is above it (4.7)."""
        lo = int(self.params[self.gcs_sysid_param])
        hi = int(self.params.get("MAV_GCS_SYSID_HI", 0)) if self.generation == "4.7" else 0
        return lo <= sysid <= hi if hi > lo else sysid == lo

    def _accept_packet(self, m) -> bool:
        """``GCS_MAVLINK::accept_packet`` with MAV_OPTIONS bit 0 (4.7): only the GCS, ourselves
        and radio messages."""
        if self.generation != "4.7" or not int(self.params.get("MAV_OPTIONS", 0)) & 1:
            return True
        src = m.get_srcSystem()
        return src == self.sysid or self.is_gcs(src) or m.get_type() in ("RADIO", "RADIO_STATUS")

    @property
    def time_boot_ms(self) -> int:
        return int(round(self.t * 1000.0))

    # --- from the ground station -------------------------------------------------------------
    def receive(self, data: bytes) -> bytes:
        out = []
        for m in self.mav.parse_buffer(data) or ():
            kind = m.get_type()
            if kind == "BAD_DATA":
                self.received.garbage += 1
                continue
            self.received.counts[kind] = self.received.counts.get(kind, 0) + 1
            self.first_contact_t = min(self.first_contact_t, self.t)
            if not self._accept_packet(m):
                continue
            target = getattr(m, "target_system", 0)
            if target not in (0, self.sysid):
                continue
            handler = getattr(self, f"_on_{kind.lower()}", None)
            if handler is not None:
                out.append(handler(m) or b"")
        if self.silent_after_s is not None and self.t >= self.first_contact_t + self.silent_after_s:
            return b""  # fault injection: the vehicle stops talking, answers included
        return b"".join(out)

    def _on_heartbeat(self, m) -> bytes:
        # handle_heartbeat: any HEARTBEAT from the GCS sysid (its type and component unchecked)
        if self.is_gcs(m.get_srcSystem()):
            self.gcs_seen_t = self.t
        return b""

    def _apply_rc(self, rc) -> None:
        """RC1..RC6 (pitch, roll, throttle, yaw, forward, lateral), what the flight mode reads
        each loop (:meth:`mix`). ``inputs`` keeps their normalised surge, sway, heave-down and
        yaw for the summaries."""
        self.rc = tuple(int(v) for v in rc)
        n = [(self.rc[i] - 1500) / 400.0 for i in (4, 5, 2, 3)]
        self.inputs = np.clip(np.array([n[0], n[1], -n[2], n[3]]), -1.0, 1.0)

    def _on_manual_control(self, m) -> bytes:
        if not self.is_gcs(m.get_srcSystem()) or m.target != self.sysid:
            return b""  # dropped silently: no timestamps, no answer
        if self.last_manual_t > -math.inf and self.manual_period_s is not None:
            if self.t - self.last_manual_t > 1.5 * self.manual_period_s:
                self.received.gaps += 1
                self.received.gap_times.append(round(self.t, 3))
        self.last_manual_t = self.t
        if len(self.received.manual) < self.keep_manual:
            self.received.manual.append((self.t, (m.x, m.y, m.z, m.r)))
        res = self.joystick.transform(m.x, m.y, m.z, m.r, m.buttons, getattr(m, "buttons2", 0) or 0,
                                      getattr(m, "s", 0) or 0, getattr(m, "t", 0) or 0, armed=self.armed)
        self._apply_rc(res.rc)
        self.last_pilot_input_t = self.t
        self.gcs_seen_t = self.t  # MANUAL_CONTROL counts as a GCS heartbeat
        for severity, text in res.texts:
            self._queue_text(severity, text)
        out = b""
        for action in res.actions:
            if action[0] == "arm":
                out += self._set_armed(True)
            elif action[0] == "disarm":
                out += self._set_armed(False)
            elif action[0] == "mode" and action[1] != self.mode:  # the button repeats while held
                if self._set_mode(action[1]) == mav.MAV_RESULT_ACCEPTED:
                    out += self._heartbeat()
        return out

    def _on_rc_channels_override(self, m) -> bytes:
        if not self.is_gcs(m.get_srcSystem()):
            return b""
        self.last_pilot_input_t = self.t
        rc = list(self.rc)
        for i in range(6):
            v = getattr(m, f"chan{i + 1}_raw")
            if v not in (0, 65535):  # UINT16_MAX: leave the channel; 0 (release): no receiver behind it
                rc[i] = v
        self._apply_rc(rc)
        if self.generation == "4.7":
            self.gcs_seen_t = self.t
        return b""

    def _ack(self, command: int, result: int) -> bytes:
        return self._pack(mav.MAVLink_command_ack_message(command, result))

    def _on_command_long(self, m) -> bytes:
        c = m.command
        if c == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm(m.param1 > 0.5)
        if c == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            if not self.message_interval:
                return self._ack(c, mav.MAV_RESULT_UNSUPPORTED)
            return self._ack(c, self._set_interval(int(m.param1), m.param2))
        if c == mav.MAV_CMD_REQUEST_MESSAGE:
            # one message now, its stream's interval untouched (GCS_MAVLINK's pushed messages go
            # out in the next pass, after the ACK); one it cannot send: FAILED
            msg_id = int(m.param1)
            if msg_id == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                return self._ack(c, mav.MAV_RESULT_ACCEPTED) + self._autopilot_version()
            one = self._message(msg_id) if msg_id in REQUESTABLE else b""
            return self._ack(c, mav.MAV_RESULT_ACCEPTED if one else mav.MAV_RESULT_FAILED) + one
        if c == mav.MAV_CMD_DO_SEND_BANNER:  # the banner a parameter list starts with, on its own
            return self._ack(c, mav.MAV_RESULT_ACCEPTED) + b"".join(
                self._text(mav.MAV_SEVERITY_INFO, t) for t in self.boot_texts)
        if c == mav.MAV_CMD_DO_SET_MODE:
            return self._ack(c, self._set_mode(int(m.param2)))
        return self._ack(c, mav.MAV_RESULT_UNSUPPORTED)

    def _arm(self, arm: bool) -> bytes:
        if arm and self.prearm_failure:
            # the arming checks fail: MAV_RESULT_FAILED now, the "PreArm:" text queued behind it
            self.received.arm_commands.append((self.t, arm, mav.MAV_RESULT_FAILED))
            self._queue_text(mav.MAV_SEVERITY_CRITICAL, f"PreArm: {self.prearm_failure}")
            return self._ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_FAILED)
        self.received.arm_commands.append((self.t, arm, mav.MAV_RESULT_ACCEPTED))
        self._set_armed(arm, heartbeat=False)
        # ArduPilot sends a HEARTBEAT right away when the armed state changes
        return self._ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_ACCEPTED) + self._heartbeat()

    def _set_armed(self, arm: bool, *, heartbeat: bool = True, text: str | None = None) -> bytes:
        """Arm or disarm (a command, a joystick button, a failsafe); the texts are queued. A
        button's arm runs the arming checks too; disarming a disarmed vehicle does nothing."""
        if arm == self.armed:
            return b""
        if arm and self.prearm_failure:
            self._queue_text(mav.MAV_SEVERITY_CRITICAL, f"PreArm: {self.prearm_failure}")
            return b""
        self.armed = arm
        self._armed_at = self.t
        self._queue_text(mav.MAV_SEVERITY_INFO if text is None else mav.MAV_SEVERITY_CRITICAL,
                         text or ("Arming motors" if arm else "Disarming motors"))
        if arm:
            self.peak_heave_n = 0.0
        else:
            self.joystick.clear_input_hold()  # AP_Arming_Sub::disarm
            self.sim.neutral()
        return self._heartbeat() if heartbeat else b""

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL on the shared channel (its refusals' texts queued)."""
        result = self.channel.set_message_interval(msg_id, interval_us, t=self.t)
        for severity, text in self.channel.pop_texts():
            self._queue_text(severity, text)
        return result

    def _on_request_data_stream(self, m) -> bytes:
        """A whole group's rate, for every client of the channel; no answer (the firmware's)."""
        self.channel.request_data_stream(m.req_stream_id, m.req_message_rate, m.start_stop, t=self.t)
        return b""

    def _set_mode(self, custom_mode: int) -> int:
        if custom_mode not in ardusub.MODES or custom_mode not in (0, 2, 9, 19):
            return mav.MAV_RESULT_DENIED  # STABILIZE, ALT_HOLD, SURFACE, MANUAL only
        self.mode = custom_mode
        return mav.MAV_RESULT_ACCEPTED

    def _on_set_mode(self, m) -> bytes:
        """SET_MODE: older firmware answers a COMMAND_ACK (command 11), newer none; the
        HEARTBEAT shows the mode either way."""
        result = self._set_mode(m.custom_mode)
        ack = self.channel.set_mode_ack()
        return (self._ack(ack, result) if ack is not None else b"") + self._heartbeat()

    def _param_value(self, name: str, *, by_name: bool = False) -> bytes:
        """PARAM_VALUE; its index is −1 (65535 on the wire) in an answer to a read by name and in
        a write's echo, as the firmware sends them."""
        i = 0xFFFF if by_name else self.param_names.index(name)
        return self._pack(mav.MAVLink_param_value_message(name.encode(), self.params[name],
                                                           mav.MAV_PARAM_TYPE_REAL32, len(self.param_names), i))

    def _on_param_request_list(self, m) -> bytes:
        """The banner (version, frame) now; the list then goes out paced, five every 100 ms,
        with every stream of the channel four times slower until it ends."""
        texts = self.channel.start_param_list(len(self.param_names), self.boot_texts, t=self.t)
        return b"".join(self._text(sev, text) for sev, text in texts)

    def _on_param_request_read(self, m) -> bytes:
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode().rstrip("\x00")
        n = len(self.param_names)
        if m.param_index >= 0:
            self.channel.param_read(m.param_index, n, t=self.t)
        else:  # by name; an unknown one is never answered
            self.channel.param_read(self.param_names.index(name) if name in self.params else None, n,
                                    by_name=True, t=self.t)
        return b""  # the reply goes out in a NEXT_PARAM slot (channel.param_batch)

    def _on_param_set(self, m) -> bytes:
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode().rstrip("\x00")
        if name not in self.params:
            return b""
        self.params[name] = float(m.param_value)
        return self._param_value(name, by_name=True)

    # --- outgoing ----------------------------------------------------------------------------
    def boot(self) -> bytes:
        self._booted = True
        return self._heartbeat() + b"".join(self._text(mav.MAV_SEVERITY_INFO, t) for t in self.boot_texts)

    def _heartbeat(self) -> bytes:
        base = (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
                | mav.MAV_MODE_FLAG_STABILIZE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0))
        status = mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY
        return self._pack(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                        base, self.mode, status, 3))

    def _autopilot_version(self) -> bytes:
        number, _, kind = self.version.partition("-")
        major, minor, patch = (int(x) for x in number.split("."))
        caps = mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        code = {"dev": 0, "alpha": 64, "beta": 128, "rc": 192}.get(kind, 255)
        return self._pack(mav.MAVLink_autopilot_version_message(
            caps, ardusub.encode_version(major, minor, patch, code), 0, 0, 0, b"\0" * 8, b"\0" * 8, b"\0" * 8,
            0, 0, self.sysid))

    def depth(self) -> float:
        return float(self.sim.eta[2])

    def _message(self, msg_id: int) -> bytes:
        s = self.sim.sense()
        if msg_id == mav.MAVLINK_MSG_ID_HEARTBEAT:
            return self._heartbeat()
        if msg_id == mav.MAVLINK_MSG_ID_ATTITUDE:
            return self._pack(mav.MAVLink_attitude_message(self.time_boot_ms, s.roll, s.pitch, s.yaw, s.p, s.q, s.r))
        if msg_id in PRESSURE_IDS:
            # each barometer instance in its own message, no health flag
            # (GCS_MAVLINK::send_scaled_pressure_instance); an instance that does not exist: none
            instance = PRESSURE_IDS.index(msg_id)
            if instance >= self.baro.count:
                return b""
            hpa, cdeg = self.baro.message_fields(instance)
            cls = (mav.MAVLink_scaled_pressure_message, mav.MAVLink_scaled_pressure2_message,
                   mav.MAVLink_scaled_pressure3_message)[instance]
            return self._pack(cls(self.time_boot_ms, hpa, 0.0, cdeg))
        if msg_id == mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
            return self._named_floats()
        nu = self.sim.nu
        heading = math.degrees(s.yaw) % 360.0
        depth = self.baro.autopilot_depth_m()  # the autopilot's estimate, from its primary barometer
        if msg_id == mav.MAVLINK_MSG_ID_VFR_HUD:
            thr = int(round(abs(self.inputs[2]) * 100.0))
            return self._pack(mav.MAVLink_vfr_hud_message(0.0, float(math.hypot(nu[0], nu[1])), int(heading),
                                                          thr, -depth, float(-nu[2])))
        if msg_id == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            mm = int(round(-depth * 1000.0))
            return self._pack(mav.MAVLink_global_position_int_message(
                self.time_boot_ms, 0, 0, mm, mm, int(nu[0] * 100), int(nu[1] * 100), int(nu[2] * 100),
                int(round(heading * 100)) % 36000))
        if msg_id == mav.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                       | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_BATTERY)
            return self._pack(mav.MAVLink_sys_status_message(sensors, sensors, sensors, 250, int(BATTERY_V * 1000),
                                                             -1, 90, 0, 0, 0, 0, 0, 0))
        return b""

    def named_floats(self) -> list[tuple[str, float]]:
        """``GCS_MAVLINK_Sub::send_info``'s values, in its order. The camera mount is not
        simulated: CamTilt and CamPan report it centred (0.5); no tether counter (0)."""
        js = self.joystick
        values = [("CamTilt", 0.5), ("CamPan", 0.5), ("TetherTrn", 0.0),
                  ("Lights1", js.lights_fraction(1)), ("Lights2", js.lights_fraction(2)),
                  ("PilotGain", js.gain), ("InputHold", float(js.input_hold_engaged))]
        if self.generation == "4.7":
            values.append(("RollPitch", float(js.roll_pitch_flag)))
        return values

    def _named_floats(self) -> bytes:
        """MSG_NAMED_FLOAT: one burst, a member of the EXTENDED_STATUS group."""
        return b"".join(self._pack(mav.MAVLink_named_value_float_message(self.time_boot_ms, name.encode(), value))
                        for name, value in self.named_floats())

    # --- physics and failsafes ---------------------------------------------------------------
    def mix(self) -> np.ndarray:
        """One loop of the flight mode and the mixer: the RC channels (``self.rc``) through the
        mode ArduSub runs onboard (:class:`gcs.devices.ardusub.modes.OnboardModes`: MANUAL passes them
        through; STABILIZE and ALT_HOLD make yaw a rate with heading hold, ALT_HOLD the throttle a
        climb rate), then ArduSub's vectored mixer (:func:`gcs.link.mavlink.mixer.vectored`: the
        forward/vertical coupling, each motor clipped on its own), each motor mapped to its
        thruster. Disarmed: every motor at 1500 µs. Records the applied wrench."""
        if not self.armed:
            self.applied_tau = np.zeros(6)
            return np.zeros(6)
        eta, nu = self.sim.eta, self.sim.nu
        state = VehicleState(depth_m=self.baro.autopilot_depth_m(), heave_mps=float(nu[2]), yaw=float(eta[5]),
                             yaw_rate=float(nu[5]), roll=float(eta[3]), roll_rate=float(nu[3]),
                             pitch=float(eta[4]), pitch_rate=float(nu[4]))
        inputs = self.modes.step(self.mode, self.rc, self.joystick.gain, state, self.dt_last, self.t, armed=True)
        if self.modes.switch_to is not None:  # SURFACE reached the surface: ALT_HOLD
            self._set_mode(ardusub.MODE_NUMBERS[self.modes.switch_to])
            self.modes.switch_to = None
        out = vectored(inputs, self.params)
        self.applied_tau = self.motors.applied_wrench(out)
        self.peak_heave_n = max(self.peak_heave_n, abs(float(self.applied_tau[2])))
        return self.motors.thruster_commands(out)

    def _failsafe_pilot_input(self) -> None:
        """``failsafe_pilot_input_check`` (50 Hz; not gated on armed; once per loss)."""
        p = self.params
        if p["FS_PILOT_INPUT"] == FS_DISABLED or self.t < self.last_pilot_input_t + p["FS_PILOT_TIMEOUT"] - 1e-9:
            self.pilot_failsafe = False
            return
        if self.pilot_failsafe:
            return
        self.pilot_failsafe = True
        self._queue_text(mav.MAV_SEVERITY_CRITICAL, "Lost manual control")
        self._apply_rc(self.joystick.set_neutral_controls())
        if p["FS_PILOT_INPUT"] == FS_DISARM:
            self._set_armed(False, heartbeat=False, text="Disarming motors (failsafe)")

    def _failsafe_gcs(self) -> None:
        """``failsafe_gcs_check`` (3 Hz)."""
        p = self.params
        if p["FS_GCS_ENABLE"] == FS_DISABLED or self.gcs_seen_t is None:
            return
        timeout = FS_GCS_TIMEOUT_FIXED_S if self.generation == "4.1" else max(0.0, p["FS_GCS_TIMEOUT"])
        if self.t - self.gcs_seen_t < timeout - 1e-9:
            self.gcs_failsafe = False  # resolved: logged only, no text, the mode is not restored
            return
        if round(1e3 * self.t) - round(1e3 * self._gcs_warn_t) > round(1e3 * GCS_WARN_EVERY_S):  # in ms
            self._queue_text(mav.MAV_SEVERITY_WARNING,
                             f"MYGCS: {int(p[self.gcs_sysid_param])}, heartbeat lost")
            self._gcs_warn_t = self.t
        if self.gcs_failsafe or not self.armed:
            return
        self.gcs_failsafe = True
        action = p["FS_GCS_ENABLE"]
        if action == FS_DISARM:
            self._set_armed(False, heartbeat=False, text="Disarming motors (failsafe)")
        elif action in (FS_DEPTH_HOLD, FS_SURFACE):
            mode = ardusub.MODE_NUMBERS["ALT_HOLD" if action == FS_DEPTH_HOLD else "SURFACE"]
            if self._set_mode(mode) != mav.MAV_RESULT_ACCEPTED:
                self._set_armed(False, heartbeat=False, text="Disarming motors (failsafe)")

    def _failsafes(self) -> bytes:
        """The checks that fell due at this instant, on their loops' grids; what they say."""
        was = (self.armed, self.mode)
        while self._pilot_check_due <= self.t + 1e-9:
            self._failsafe_pilot_input()
            self._pilot_checks += 1
            self._pilot_check_due = self._pilot_checks * PILOT_CHECK_S  # on the grid, no drift
        while self._gcs_check_due <= self.t + 1e-9:
            self._failsafe_gcs()
            self._gcs_checks += 1
            self._gcs_check_due = self._gcs_checks * GCS_CHECK_S
        out = self._flush_texts()
        return out + (self._heartbeat() if (self.armed, self.mode) != was else b"")

    def _flush_texts(self) -> bytes:
        texts, self._texts = self._texts, []
        return b"".join(self._text(sev, text) for sev, text in texts)

    def garbage(self) -> bytes:
        """Fault injection: line noise (random bytes that are not a MAVLink start marker), a
        packet with a bad CRC, then a packet cut short. (A random start marker in the noise would
        make any stream parser wait for the length it claims, up to 263 bytes: on UDP the station
        drops that at the datagram's end, on a stream it delays what follows; docs/mavlink.md.)"""
        self.garbage_sent += 3
        att = self._message(mav.MAVLINK_MSG_ID_ATTITUDE)
        bad_crc = att[:-2] + bytes([att[-2] ^ 0xFF, att[-1]])
        noise = self._rng.integers(0, 256, 40, dtype=np.uint8)
        noise[(noise == mav.PROTOCOL_MARKER_V1) | (noise == mav.PROTOCOL_MARKER_V2)] = 0x55
        return noise.tobytes() + bad_crc + att[: len(att) // 2]

    def _emit_due(self, out: list) -> None:
        """What the channel has due now: a parameter batch of a list download first, then the
        streams' messages (the firmware's order inside one ``update_send``)."""
        for i, by_name in self.channel.param_batch(self.t):
            out.append(self._param_value(self.param_names[i], by_name=by_name))
        for msg_id in self.channel.due(self.t):
            out.append(self._message(msg_id))
        att = self.channel.interval_ms(mav.MAVLINK_MSG_ID_ATTITUDE)
        self.manual_period_s = att / 1000.0 if att else None

    def next_due(self) -> float:
        """Vehicle time of the next message of the channel (the endpoint sleeps until then)."""
        return self.channel.next_due()

    def advance(self, t: float) -> bytes:
        """Integrate to vehicle time ``t``; the messages that fell due on the way."""
        if self.silent_after_s is not None and t >= self.first_contact_t + self.silent_after_s:
            self._step(max(0.0, t - self.t))
            self.t = max(self.t, t)
            self._failsafes()  # it keeps running its failsafes too; what they say is lost
            return b""  # fault injection: the vehicle stops talking (it keeps running)
        out = [] if self._booted else [self.boot()]
        out.append(self._flush_texts())  # what handling the ground station's messages said
        junk = b""
        if self.garbage_every_s and t >= self._garbage_due:
            self._garbage_due = t + self.garbage_every_s
            junk = self.garbage()
        self._emit_due(out)  # what fell due at this very instant (an interval just set)
        while self.t < t - 1e-12:
            nxt = min(t, self.t + MAX_PHYSICS_STEP_S, self._pilot_check_due, self._gcs_check_due,
                      max(self.channel.next_due(), self.t + 1e-6))
            self._step(nxt - self.t)
            self.t = nxt
            out.append(self._failsafes())
            self._emit_due(out)
        out.append(junk)  # after this instant's messages: they are not what the garbage costs
        return b"".join(out)

    def _step(self, dt: float) -> None:
        """Physics over ``dt`` on the mixer's commands, then the barometers' sample."""
        self.dt_last = dt
        self.sim.step(self.mix(), dt)
        s = self.sim.sense()
        self.baro.update(self.t + dt, s.pressure_pa, s.water_temp_c)

    def summary(self) -> dict:
        r = self.received
        return {"t": round(self.t, 3), "armed": self.armed, "mode": ardusub.MODES.get(self.mode),
                "depth_m": round(self.depth(), 4), "received": dict(r.counts), "garbage": r.garbage,
                "manual_control_gaps": r.gaps, "gap_times": r.gap_times[-1000:],
                "arm_commands": [[round(t, 3), a, res] for t, a, res in r.arm_commands],
                "last_manual": list(r.manual[-1][1]) if r.manual else None,
                "manual_after_last_disarm": self._after_disarm(), "garbage_sent": self.garbage_sent,
                "late_wakeups": list(self.late), "late_max_ms": round(1e3 * self.late_max_s, 1),
                "firmware": self.version, "pilot_gain": self.joystick.gain,
                "input_hold": self.joystick.input_hold_engaged, "roll_pitch": self.joystick.roll_pitch_flag,
                "rc_pwm": list(self.rc), "applied_tau": [round(float(v), 4) for v in self.applied_tau],
                "peak_heave_n": round(self.peak_heave_n, 4)}

    def _after_disarm(self):
        """The MANUAL_CONTROL inputs received since the last disarm command (stop: neutral)."""
        disarms = [t for t, arm, res in self.received.arm_commands if not arm]
        if not disarms:
            return None
        return sorted({m for t, m in self.received.manual if t >= disarms[-1] - 0.1})

