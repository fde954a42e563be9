"""A virtual ArduSub vehicle: the simulator behind the MAVLink that ArduSub speaks.

:class:`VirtualArduSub` does no I/O and reads no clock (like :class:`gcs.vboard.VirtualVehicle`):
``receive(data)`` takes bytes from a ground station at the present vehicle time and returns the
bytes to answer, ``advance(t)`` integrates the physics to vehicle time ``t`` and returns the
messages that fell due on the way. :mod:`gcs.ardusub.endpoint` runs it in real time over TCP or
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
RC channels, camera and lights, gimbal, logging, signing.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from gcs.control.allocation import Allocator
from gcs.link.mavlink import ardusub
from gcs.link.mavlink.ardusub import mav
from sim.simulator import Simulator
from sim.vehicle import Vehicle, commands_from_forces

#: late wake-ups kept for the summary (the newest)
LATE_KEEP = 1000

MAX_PHYSICS_STEP_S = 0.01
BATTERY_V = 15.8  # a charged 4S lithium battery, what a BlueROV2 carries
FS_GCS_TIMEOUT_S = 5.0  # ArduSub's FS_GCS_TIMEOUT default
#: ArduSub's FS_GCS_ENABLE and FS_PILOT_INPUT actions
FS_DISABLED, FS_WARN, FS_DISARM, FS_DEPTH_HOLD, FS_SURFACE = 0, 1, 2, 3, 4
#: the rates ArduSub streams at before any ground station asks (its SR0_* defaults, roughly)
DEFAULT_INTERVALS_S = {mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0, mav.MAVLINK_MSG_ID_ATTITUDE: 0.25,
                       mav.MAVLINK_MSG_ID_SCALED_PRESSURE2: 0.5, mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
                       mav.MAVLINK_MSG_ID_VFR_HUD: 0.5, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.5}
ALT_HOLD_KP, ALT_HOLD_KD = 200.0, 80.0  # N/m, N s/m: the vehicle's own depth hold (a plain PD)
STABILIZE_KP, STABILIZE_KD = 20.0, 4.0  # N m/rad, N m s/rad on roll
PILOT_CLIMB_MPS = 0.5  # ALT_HOLD: full stick moves the held depth this fast


def default_params(frame_config: int, sysid: int) -> dict[str, float]:
    """The parameters the virtual vehicle serves: those the station reads and a few a ground
    station shows. Defaults are ArduSub 4.1's."""
    return {"SYSID_THISMAV": float(sysid), "SYSID_MYGCS": 255.0, "FRAME_CONFIG": float(frame_config),
            "FS_GCS_ENABLE": float(FS_WARN), "FS_GCS_TIMEOUT": FS_GCS_TIMEOUT_S,
            "FS_PILOT_INPUT": float(FS_DISARM), "FS_PILOT_TIMEOUT": 3.0,
            "FS_LEAK_ENABLE": 1.0, "FS_PRESS_ENABLE": 0.0, "ARMING_CHECK": 1.0,
            "PILOT_SPEED_UP": 50.0, "PILOT_SPEED_DN": 50.0, "BATT_MONITOR": 4.0}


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
                 garbage_every_s: float | None = None):
        if vehicle.ardusub is None:
            raise ValueError(f"vehicle = {vehicle.name!r} has no [ardusub] table: not an ArduSub frame")
        if not 1 <= sysid <= 254:
            raise ValueError(f"sysid = {sysid} is outside the allowed range [1, 254]")
        self.vehicle = vehicle
        self.frame = vehicle.ardusub
        self.sim = Simulator(vehicle, seed=seed, initial_depth_m=initial_depth_m)
        self.sysid = sysid
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=mav.MAV_COMP_ID_AUTOPILOT1)
        self.mav.robust_parsing = True
        self.params = default_params(self.frame.frame_config, sysid)
        self.param_names = list(self.params)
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
        self.T_inv, self.lo, self.hi = alloc.T_inv, alloc.lo, alloc.hi
        # motor order: ArduSub's motor k is thruster self.motor_index[k]
        names = [t.name for t in vehicle.thrusters]
        self.motor_index = [names.index(n) for n in self.frame.motors]
        self.t = 0.0
        self.armed = False
        self.mode = ardusub.MODE_NUMBERS["MANUAL"]
        self.intervals = dict(DEFAULT_INTERVALS_S)
        self.due = {m: 0.0 for m in self.intervals}
        self.inputs = np.zeros(4)  # normalised surge, sway, heave (down), yaw
        self.last_manual_t = -math.inf
        self.manual_period_s: float | None = None
        self.last_gcs_heartbeat_t = -math.inf
        self.gcs_failsafe = False
        self.pilot_failsafe = False
        self.hold_depth: float | None = None
        self.received = Received()
        self.boot_texts = [f"ArduSub V{self.frame.firmware} (virtual)",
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
            target = getattr(m, "target_system", 0)
            if target not in (0, self.sysid):
                continue
            handler = getattr(self, f"_on_{kind.lower()}", None)
            if handler is not None:
                out.append(handler(m) or b"")
        return b"".join(out)

    def _on_heartbeat(self, m) -> bytes:
        if m.type == mav.MAV_TYPE_GCS:
            self.last_gcs_heartbeat_t = self.t
            if self.gcs_failsafe:
                self.gcs_failsafe = False
                return self._text(mav.MAV_SEVERITY_INFO, "GCS heartbeat regained")
        return b""

    def _on_manual_control(self, m) -> bytes:
        if self.last_manual_t > -math.inf and self.manual_period_s is not None:
            if self.t - self.last_manual_t > 1.5 * self.manual_period_s:
                self.received.gaps += 1
                self.received.gap_times.append(round(self.t, 3))
        self.last_manual_t = self.t
        self.inputs = ardusub.axis_inputs(m.x, m.y, m.z, m.r)
        if len(self.received.manual) < self.keep_manual:
            self.received.manual.append((self.t, (m.x, m.y, m.z, m.r)))
        if self.pilot_failsafe:
            self.pilot_failsafe = False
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
        if c == mav.MAV_CMD_REQUEST_MESSAGE and int(m.param1) == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._ack(c, mav.MAV_RESULT_ACCEPTED) + self._autopilot_version()
        if c == mav.MAV_CMD_DO_SET_MODE:
            return self._ack(c, self._set_mode(int(m.param2)))
        return self._ack(c, mav.MAV_RESULT_UNSUPPORTED)

    def _arm(self, arm: bool) -> bytes:
        if arm and self.prearm_failure:
            self.received.arm_commands.append((self.t, arm, mav.MAV_RESULT_DENIED))
            return (self._text(mav.MAV_SEVERITY_CRITICAL, f"PreArm: {self.prearm_failure}")
                    + self._ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_DENIED))
        self.received.arm_commands.append((self.t, arm, mav.MAV_RESULT_ACCEPTED))
        out = b""
        if arm != self.armed:
            self.armed = arm
            self.hold_depth = self.depth() if arm else None
            self._armed_at = self.t
            out = self._text(mav.MAV_SEVERITY_INFO, "Arming motors" if arm else "Disarming motors")
            if not arm:
                self.sim.neutral()
        # ArduPilot sends a HEARTBEAT right away when the armed state changes
        return out + self._ack(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_ACCEPTED) + self._heartbeat()

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in mav.mavlink_map:
            return mav.MAV_RESULT_DENIED
        if interval_us < 0:
            self.intervals.pop(msg_id, None)
        elif interval_us == 0:
            self.intervals[msg_id] = DEFAULT_INTERVALS_S.get(msg_id, 1.0)
        else:
            self.intervals[msg_id] = max(interval_us * 1e-6, 0.0025)  # ArduSub's 400 Hz loop
        self.due[msg_id] = self.t
        return mav.MAV_RESULT_ACCEPTED

    def _on_request_data_stream(self, m) -> bytes:
        groups = ardusub.STREAM_GROUPS if m.req_stream_id == mav.MAV_DATA_STREAM_ALL else {
            m.req_stream_id: ardusub.STREAM_GROUPS.get(m.req_stream_id, ())}
        for ids in groups.values():
            for msg_id in ids:
                if m.start_stop and m.req_message_rate > 0:
                    self.intervals[msg_id] = 1.0 / m.req_message_rate
                    self.due[msg_id] = self.t
                else:
                    self.intervals.pop(msg_id, None)
        return b""

    def _set_mode(self, custom_mode: int) -> int:
        if custom_mode not in ardusub.MODES or custom_mode not in (0, 2, 9, 19):
            return mav.MAV_RESULT_DENIED  # STABILIZE, ALT_HOLD, SURFACE, MANUAL only
        if custom_mode == ardusub.MODE_NUMBERS["ALT_HOLD"]:
            self.hold_depth = self.depth()
        self.mode = custom_mode
        return mav.MAV_RESULT_ACCEPTED

    def _on_set_mode(self, m) -> bytes:
        result = self._set_mode(m.custom_mode)
        return self._ack(mav.MAVLINK_MSG_ID_SET_MODE, result) + self._heartbeat()

    def _param_value(self, name: str) -> bytes:
        i = self.param_names.index(name)
        return self._pack(mav.MAVLink_param_value_message(name.encode(), self.params[name],
                                                           mav.MAV_PARAM_TYPE_REAL32, len(self.param_names), i))

    def _on_param_request_list(self, m) -> bytes:
        # ArduPilot sends its banner (version, frame) when a ground station asks for the list
        banner = b"".join(self._text(mav.MAV_SEVERITY_INFO, t) for t in self.boot_texts)
        return banner + b"".join(self._param_value(n) for n in self.param_names)

    def _on_param_request_read(self, m) -> bytes:
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode().rstrip("\x00")
        if 0 <= m.param_index < len(self.param_names):
            name = self.param_names[m.param_index]
        return self._param_value(name) if name in self.params else b""

    def _on_param_set(self, m) -> bytes:
        name = m.param_id.rstrip("\x00") if isinstance(m.param_id, str) else m.param_id.decode().rstrip("\x00")
        if name not in self.params:
            return b""
        self.params[name] = float(m.param_value)
        return self._param_value(name)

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
        major, minor, patch = (int(x) for x in self.frame.firmware.split("."))
        caps = mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        return self._pack(mav.MAVLink_autopilot_version_message(
            caps, ardusub.encode_version(major, minor, patch), 0, 0, 0, b"\0" * 8, b"\0" * 8, b"\0" * 8,
            0, 0, self.sysid))

    def depth(self) -> float:
        return float(self.sim.eta[2])

    def _message(self, msg_id: int) -> bytes:
        s = self.sim.sense()
        if msg_id == mav.MAVLINK_MSG_ID_HEARTBEAT:
            return self._heartbeat()
        if msg_id == mav.MAVLINK_MSG_ID_ATTITUDE:
            return self._pack(mav.MAVLink_attitude_message(self.time_boot_ms, s.roll, s.pitch, s.yaw, s.p, s.q, s.r))
        if msg_id == mav.MAVLINK_MSG_ID_SCALED_PRESSURE2:
            return self._pack(mav.MAVLink_scaled_pressure2_message(
                self.time_boot_ms, s.pressure_pa / 100.0, 0.0, int(round(s.water_temp_c * 100.0))))
        nu = self.sim.nu
        heading = math.degrees(s.yaw) % 360.0
        if msg_id == mav.MAVLINK_MSG_ID_VFR_HUD:
            thr = int(round(abs(self.inputs[2]) * 100.0))
            return self._pack(mav.MAVLink_vfr_hud_message(0.0, float(math.hypot(nu[0], nu[1])), int(heading),
                                                          thr, -s.depth_m, float(-nu[2])))
        if msg_id == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            mm = int(round(-s.depth_m * 1000.0))
            return self._pack(mav.MAVLink_global_position_int_message(
                self.time_boot_ms, 0, 0, mm, mm, int(nu[0] * 100), int(nu[1] * 100), int(nu[2] * 100),
                int(round(heading * 100)) % 36000))
        if msg_id == mav.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                       | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mav.MAV_SYS_STATUS_SENSOR_BATTERY)
            return self._pack(mav.MAVLink_sys_status_message(sensors, sensors, sensors, 250, int(BATTERY_V * 1000),
                                                             -1, 90, 0, 0, 0, 0, 0, 0))
        return b""

    # --- physics and failsafes ---------------------------------------------------------------
    def mix(self) -> np.ndarray:
        """Normalised axis inputs -> six thruster commands through the frame's mixer: each axis'
        share of each motor is the column of the pseudo-inverse of the thruster matrix scaled to
        the axis' maximum (what ArduSub's motor factors are for this geometry); when a motor
        would exceed its range, all are scaled down together, as ArduSub does, so the direction
        of the requested wrench is kept."""
        tau = np.zeros(6)
        if self.armed:
            n = self.inputs.copy()
            if self.pilot_failsafe:
                n[:] = 0.0
            mode = ardusub.MODES.get(self.mode)
            if mode == "SURFACE" or (self.gcs_failsafe and self.params["FS_GCS_ENABLE"] == FS_SURFACE):
                n[2] = -1.0
            tau[list(ardusub.AXES)] = n * self.axis_max[list(ardusub.AXES)]
            if mode == "ALT_HOLD" and self.hold_depth is not None:
                if abs(n[2]) > 0.05:  # the stick moves the held depth
                    self.hold_depth = max(0.0, self.hold_depth + n[2] * PILOT_CLIMB_MPS * self.dt_last)
                w = float(self.sim.nu[2])
                tau[2] = ALT_HOLD_KP * (self.hold_depth - self.depth()) - ALT_HOLD_KD * w + self.vehicle.net_buoyancy_n
            if mode in ("STABILIZE", "ALT_HOLD"):
                tau[3] = -STABILIZE_KP * float(self.sim.eta[3]) - STABILIZE_KD * float(self.sim.nu[3])
        f = self.T_inv @ tau
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.max(np.where(f > 0, f / self.hi, np.where(f < 0, f / self.lo, 0.0)))
        if ratio > 1.0:
            f = f / ratio
        return commands_from_forces(f, self.lo, self.hi)

    def _failsafes(self) -> bytes:
        out = b""
        p = self.params
        timeout = p["FS_PILOT_TIMEOUT"]
        if (self.armed and p["FS_PILOT_INPUT"] != FS_DISABLED and not self.pilot_failsafe
                and self.t - max(self.last_manual_t, self._armed_at) > timeout):
            self.pilot_failsafe = True
            out += self._text(mav.MAV_SEVERITY_CRITICAL, "Lost manual control")
            if p["FS_PILOT_INPUT"] == FS_DISARM:
                out += self._disarm_by_failsafe()
        if (self.armed and p["FS_GCS_ENABLE"] != FS_DISABLED and not self.gcs_failsafe
                and self.t - max(self.last_gcs_heartbeat_t, self._armed_at) > p["FS_GCS_TIMEOUT"]):
            self.gcs_failsafe = True
            out += self._text(mav.MAV_SEVERITY_CRITICAL, "Lost GCS heartbeat")
            action = p["FS_GCS_ENABLE"]
            if action == FS_DISARM:
                out += self._disarm_by_failsafe()
            elif action == FS_DEPTH_HOLD:
                self._set_mode(ardusub.MODE_NUMBERS["ALT_HOLD"])
            elif action == FS_SURFACE:
                self._set_mode(ardusub.MODE_NUMBERS["SURFACE"])
        return out

    def _disarm_by_failsafe(self) -> bytes:
        self.armed = False
        self.sim.neutral()
        return self._text(mav.MAV_SEVERITY_CRITICAL, "Disarming motors (failsafe)") + self._heartbeat()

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
        for msg_id, interval in list(self.intervals.items()):
            if self.due.get(msg_id, 0.0) <= self.t + 1e-9:
                out.append(self._message(msg_id))
                # on a grid of the interval, as ArduSub's scheduler keeps its streams
                due = self.due.get(msg_id, 0.0) + interval
                self.due[msg_id] = due if due > self.t else self.t + interval
        if mav.MAVLINK_MSG_ID_ATTITUDE in self.intervals:
            self.manual_period_s = self.intervals[mav.MAVLINK_MSG_ID_ATTITUDE]

    def advance(self, t: float) -> bytes:
        """Integrate to vehicle time ``t``; the messages that fell due on the way."""
        if self.silent_after_s is not None and t >= self.first_contact_t + self.silent_after_s:
            self.sim.step(self.mix(), max(0.0, t - self.t))
            self.t = max(self.t, t)
            return b""  # fault injection: the vehicle stops talking (it keeps running)
        out = [] if self._booted else [self.boot()]
        junk = b""
        if self.garbage_every_s and t >= self._garbage_due:
            self._garbage_due = t + self.garbage_every_s
            junk = self.garbage()
        self._emit_due(out)  # what fell due at this very instant (an interval just set)
        while self.t < t - 1e-12:
            nxt = min([t, self.t + MAX_PHYSICS_STEP_S] + [d for d in self.due.values() if d > self.t])
            self.dt_last = nxt - self.t
            self.sim.step(self.mix(), self.dt_last)
            self.t = nxt
            out.append(self._failsafes())
            self._emit_due(out)
        out.append(junk)  # after this instant's messages: they are not what the garbage costs
        return b"".join(out)

    def summary(self) -> dict:
        r = self.received
        return {"t": round(self.t, 3), "armed": self.armed, "mode": ardusub.MODES.get(self.mode),
                "depth_m": round(self.depth(), 4), "received": dict(r.counts), "garbage": r.garbage,
                "manual_control_gaps": r.gaps, "gap_times": r.gap_times[-1000:],
                "arm_commands": [[round(t, 3), a, res] for t, a, res in r.arm_commands],
                "last_manual": list(r.manual[-1][1]) if r.manual else None,
                "manual_after_last_disarm": self._after_disarm(), "garbage_sent": self.garbage_sent,
                "late_wakeups": list(self.late), "late_max_ms": round(1e3 * self.late_max_s, 1)}

    def _after_disarm(self):
        """The MANUAL_CONTROL inputs received since the last disarm command (stop: neutral)."""
        disarms = [t for t, arm, res in self.received.arm_commands if not arm]
        if not disarms:
            return None
        return sorted({m for t, m in self.received.manual if t >= disarms[-1] - 0.1})

