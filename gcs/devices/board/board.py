"""The virtual vehicle board's protocol state machine: handshake, sequence checks, the
thruster watchdog, what falls due when, and the physics behind it.

It does no I/O and reads no clock, so every obligation docs/protocol.md puts on a board can be
checked exactly on vehicle time; :mod:`gcs.devices.board.realtime` drives it in real time over a
transport.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gcs.devices.board.faults import NO_FAULTS, Faults
from gcs.link import protocol as proto
from gcs.link.samples import to_wire
from sim.sensors import SensorSample
from sim.simulator import Simulator
from sim.vehicle import Vehicle

WATCHDOG_S = 0.5
MAX_PHYSICS_STEP_S = 0.01
REFUSED_ACKS_PER_S = 2.0
BOARD_LOW_BATTERY_V = 42.0
#: the simulator's battery reading (it models no battery), which --battery-sag lowers
NOMINAL_BATTERY_V = next(f.default for f in dataclasses.fields(SensorSample) if f.name == "battery_v")
CAPABILITIES = (proto.Capability.PRESSURE | proto.Capability.DEPTH | proto.Capability.WATER_TEMPERATURE
                | proto.Capability.ATTITUDE | proto.Capability.BODY_RATES | proto.Capability.BATTERY
                | proto.Capability.LEAK_SENSOR | proto.Capability.INTERNAL_ENVIRONMENT
                | proto.Capability.THRUSTERS)


class VirtualVehicle:
    """The board's protocol state machine around a :class:`Simulator`; no I/O, no clock.

    ``receive(data)`` handles bytes from the station at the present vehicle time and returns
    the bytes to send back; ``advance(t)`` integrates the physics to vehicle time ``t`` and
    returns the frames that fell due on the way.
    """

    def __init__(self, vehicle: Vehicle, *, seed: int = 0, initial_depth_m: float = 0.0,
                 faults: Faults = NO_FAULTS, sensor_rate_hz: float | None = None,
                 name: str = "virtual", protocol_version: int = proto.PROTOCOL_VERSION,
                 pressure_only: bool = False, log=None):
        self.vehicle = vehicle
        rate = vehicle.sensors.rate_hz if sensor_rate_hz is None else sensor_rate_hz
        if not (math.isfinite(rate) and 1.0 <= rate <= 200.0):
            raise ValueError(f"rate = {rate} is outside the allowed range [1, 200] Hz")
        self.sensor_period_s = 1.0 / rate
        self.steps_per_sample = max(1, math.ceil(self.sensor_period_s / MAX_PHYSICS_STEP_S - 1e-9))
        self.dt = self.sensor_period_s / self.steps_per_sample
        self.sim = Simulator(vehicle, seed=seed, initial_depth_m=initial_depth_m)
        self.faults = faults
        self.name = name
        self.version = protocol_version
        self.pressure_only = pressure_only
        self.log = log or (lambda msg: None)
        self.decoder = proto.StreamDecoder()
        self.n = 0  # physics steps since boot; vehicle time is n * dt
        self.command = np.zeros(6)  # last accepted command
        self.command_t: float | None = None
        self.handshake_ok = False
        self.mismatch = False
        self.last_seq: int | None = None
        self.error = proto.ErrorCode.NONE
        self.commands_accepted = 0
        self.commands_refused = 0
        self._seq = {t: 0 for t in (proto.SensorSample, proto.Heartbeat, proto.Status)}
        self._state_sent: int | None = None
        self._next_status_t = 0.0
        self._last_refusal_ack_t = -math.inf
        self._rejected_seen = 0

    @property
    def t(self) -> float:
        return self.n * self.dt

    @property
    def applied(self) -> np.ndarray:
        """What the thrusters get now: the last command, or zero once the watchdog has tripped."""
        return np.zeros(6) if self.watchdog_tripped else self.command

    @property
    def watchdog_tripped(self) -> bool:
        return self.command_t is None or self.t - self.command_t >= WATCHDOG_S - 1e-9

    def state(self) -> proto.StateFlag:
        f = proto.StateFlag.ARMED  # the virtual board's arming switch is always on
        if self.watchdog_tripped:
            f |= proto.StateFlag.WATCHDOG_TRIPPED | proto.StateFlag.FAILSAFE
        if self.faults.leaking(self.t):
            f |= proto.StateFlag.LEAK
        if self.faults.depth_failed(self.t):
            f |= proto.StateFlag.SENSOR_FAULT
        if self._battery_v() < BOARD_LOW_BATTERY_V:
            f |= proto.StateFlag.LOW_BATTERY
        if self.handshake_ok:
            f |= proto.StateFlag.HANDSHAKE_OK
        return f

    def _battery_v(self) -> float:
        return self.faults.sagged_battery_v(NOMINAL_BATTERY_V, self.t)

    # --- output ------------------------------------------------------------------------------
    def _next(self, cls) -> int:
        seq = self._seq[cls]
        self._seq[cls] = (seq + 1) & 0xFFFFFFFF
        return seq

    def _frame(self, msg) -> bytes:
        return proto.encode_frame(msg, version=self.version)

    def hello(self) -> bytes:
        return self._frame(proto.Hello(protocol_version=self.version, role=proto.Role.VEHICLE,
                                       capabilities=CAPABILITIES, name=self.name[:16]))

    def status(self) -> bytes:
        state = self.state()
        self._state_sent = int(state)
        self._next_status_t = self.t + proto.STATUS_S
        return self._frame(proto.Status(seq=self._next(proto.Status), state=state, error_code=self.error))

    def boot(self) -> bytes:
        """What the board sends when it starts: a lone 0x00 (ends any partial frame), Hello."""
        return b"\x00" + self.hello() + self.status()

    # --- input -------------------------------------------------------------------------------
    def receive(self, data: bytes) -> bytes:
        out = bytearray()
        for msg in self.decoder.feed(data):
            if isinstance(msg, proto.Hello) and msg.role == proto.Role.STATION:
                out += self._on_hello(msg)
            elif isinstance(msg, proto.ThrusterCommand):
                out += self._on_command(msg)
        if self.decoder.frames_rejected > self._rejected_seen:  # e.g. a command value of 3.0
            self._rejected_seen = self.decoder.frames_rejected
            self.commands_refused += 1
            out += self._refuse(proto.MessageType.THRUSTER_COMMAND, 0, proto.AckResult.INVALID)
        if self._state_sent != int(self.state()):
            out += self.status()
        return bytes(out)

    def _on_hello(self, msg: proto.Hello) -> bytes:
        if msg.protocol_version == self.version:
            if not self.handshake_ok:
                self.log(f"t={self.t:.3f} handshake ok with station {msg.name!r}")
            self.handshake_ok, self.mismatch, self.last_seq = True, False, None
            if self.error == proto.ErrorCode.VERSION_MISMATCH:
                self.error = proto.ErrorCode.NONE
        else:
            self.log(f"t={self.t:.3f} station speaks protocol version {msg.protocol_version}, "
                     f"this board {self.version}: commands ignored")
            self.handshake_ok, self.mismatch = False, True
            self.error = proto.ErrorCode.VERSION_MISMATCH
        return self.hello() + self.status()

    def _on_command(self, msg: proto.ThrusterCommand) -> bytes:
        if not self.handshake_ok:
            self.commands_refused += 1
            return self._refuse(msg.TYPE, msg.seq, proto.AckResult.FAILSAFE)
        if self.last_seq is not None and not 1 <= proto.seq_delta(self.last_seq, msg.seq) < 1 << 31:
            self.commands_refused += 1
            return self._refuse(msg.TYPE, msg.seq, proto.AckResult.STALE)
        was_tripped = self.watchdog_tripped
        self.last_seq = msg.seq
        self.command = np.array(msg.commands, dtype=float)
        self.command_t = self.t
        self.commands_accepted += 1
        if was_tripped:
            self.log(f"t={self.t:.3f} thruster commands arriving: watchdog cleared")
        return b""

    def _refuse(self, type_id, seq: int, result: proto.AckResult) -> bytes:
        if self.t - self._last_refusal_ack_t < 1.0 / REFUSED_ACKS_PER_S:
            return b""
        self._last_refusal_ack_t = self.t
        return self._frame(proto.Ack(acked_type=type_id, acked_seq=seq, result=result))

    # --- time --------------------------------------------------------------------------------
    def advance(self, t: float) -> bytes:
        """Integrate to vehicle time ``t`` (whole physics steps) and return what fell due."""
        out = bytearray()
        hb_steps = max(1, round(proto.HEARTBEAT_S / self.dt))
        while (self.n + 1) * self.dt <= t + 1e-9:
            tripped = self.watchdog_tripped
            self.sim.step(self.applied, self.dt)
            self.n += 1
            if self.watchdog_tripped and not tripped:
                self.error = proto.ErrorCode.WATCHDOG
                self.log(f"t={self.t:.3f} no thruster command for {WATCHDOG_S} s: watchdog tripped, "
                         "thrusters to zero")
            if self.faults.silent(self.t):
                continue
            if self.n % self.steps_per_sample == 0 and not self.mismatch:
                out += self._frame(self.sample())
            if self.n % hb_steps == 0 and not self.mismatch:
                out += self._frame(proto.Heartbeat(seq=self._next(proto.Heartbeat), time_s=self.t))
            if self._state_sent != int(self.state()) or self.t >= self._next_status_t - 1e-9:
                out += self.status()
        return bytes(out)

    def sample(self) -> proto.SensorSample:
        s = self.faults.apply(self.sim.sense())
        if s.leak and self.error != proto.ErrorCode.LEAK:
            self.error = proto.ErrorCode.LEAK
        return to_wire(s, self._next(proto.SensorSample), send_depth=not self.pressure_only)
