"""`gcs device`: the simulator as a virtual vehicle board speaking the serial protocol.

It lets the whole hardware path (pyserial, framing, handshake, watchdogs, reconnection) run
without hardware: ``gcs device --pty`` creates a pseudo-terminal and prints the path a station
opens (``gcs run --link serial:PATH``); ``gcs device --port /dev/ttyUSB0`` serves a real port.

It behaves as docs/protocol.md asks of a board, with real-time timing:

* 0x00 then Hello at boot; Hello in reply to each station Hello, which also resets the accepted
  ThrusterCommand sequence number. Commands are only accepted after a compatible Hello.
* SensorSample at the vehicle's sensor rate (20 Hz for the L2ROV), Heartbeat at 5 Hz, Status at
  2 Hz and at once on any change. Output is paced as a 115200-baud line would carry it (a pty
  has no baud rate of its own), so each frame arrives its line time after it was sent.
* The thruster watchdog: a command is held for at most 0.5 s of vehicle time; then the thrust
  is zero and Status carries ``WATCHDOG_TRIPPED`` and ``FAILSAFE`` until the next valid
  command. Those two bits are the board's report that the applied thrust is zero; the device
  also logs each change on stderr with its vehicle time.

Physics runs in steps of at most 10 ms, so a command takes effect within 10 ms of its arrival
(zero-order hold, as an ESC does), and sensor samples fall on an exact grid of vehicle time.

:class:`Faults` injects vehicle-side failures (leak, a failing depth sensor, battery sag, a
board that goes silent, a foreign protocol version) so the station's failsafes can be
exercised end to end. The protocol logic (:class:`VirtualVehicle`) does no I/O and reads no
clock; :func:`serve` drives it in real time over a transport.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import fcntl
import math
import os
import queue
import select
import signal
import sys
import termios
import threading
import time
import tty
from dataclasses import dataclass

import numpy as np
from cobs import cobs

from gcs.link import protocol as proto
from gcs.link.samples import to_wire
from sim.sensors import SensorSample
from sim.simulator import Simulator
from sim.vehicle import Vehicle, load_vehicle

WATCHDOG_S = 0.5
HEARTBEAT_S = 0.2
STATUS_S = 0.5
MAX_PHYSICS_STEP_S = 0.01
REFUSED_ACKS_PER_S = 2.0
BOARD_LOW_BATTERY_V = 42.0
#: the simulator's battery reading (it models no battery), which --battery-sag lowers
NOMINAL_BATTERY_V = next(f.default for f in dataclasses.fields(SensorSample) if f.name == "battery_v")
CAPABILITIES = (proto.Capability.PRESSURE | proto.Capability.DEPTH | proto.Capability.WATER_TEMPERATURE
                | proto.Capability.ATTITUDE | proto.Capability.BODY_RATES | proto.Capability.BATTERY
                | proto.Capability.LEAK_SENSOR | proto.Capability.INTERNAL_ENVIRONMENT
                | proto.Capability.THRUSTERS)


@dataclass(frozen=True)
class Faults:
    """Vehicle-side failures, each starting at a vehicle time (s) or off (None).

    The same object corrupts the samples of the real-time device and of the simulator link in
    the stepped-clock tests, so both exercise one definition of each fault.
    """

    leak_after_s: float | None = None
    depth_fails_after_s: float | None = None  # pressure and depth become NaN (not measured)
    battery_sag_vps: float = 0.0  # battery voltage drops this many volts per second
    silent_after_s: float | None = None  # the board stops sending anything (the port stays open)

    @staticmethod
    def _after(t: float, start: float | None) -> bool:
        return start is not None and t >= start - 1e-9

    def apply(self, s: SensorSample) -> SensorSample:
        changes = {}
        if self._after(s.t, self.leak_after_s):
            changes["leak"] = True
        if self._after(s.t, self.depth_fails_after_s):
            changes["pressure_pa"] = changes["depth_m"] = math.nan
        if self.battery_sag_vps:
            changes["battery_v"] = max(0.0, s.battery_v - self.battery_sag_vps * s.t)
        return dataclasses.replace(s, **changes) if changes else s

    def leaking(self, t: float) -> bool:
        return self._after(t, self.leak_after_s)

    def silent(self, t: float) -> bool:
        return self._after(t, self.silent_after_s)

    def depth_failed(self, t: float) -> bool:
        return self._after(t, self.depth_fails_after_s)


NO_FAULTS = Faults()


def frame(msg: proto.Message, version: int = proto.PROTOCOL_VERSION) -> bytes:
    """One frame; a ``version`` other than the station's re-stamps the header (and CRC), to play
    a board of another protocol version."""
    wire = proto.encode_frame(msg)
    if version == proto.PROTOCOL_VERSION:
        return wire
    payload = bytearray(cobs.decode(wire[:-1]))
    payload[1] = version
    body = bytes(payload[:-2])
    crc = proto.crc16(body)
    return cobs.encode(body + bytes((crc & 0xFF, crc >> 8))) + b"\x00"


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
        return max(0.0, NOMINAL_BATTERY_V - self.faults.battery_sag_vps * self.t)

    # --- output ------------------------------------------------------------------------------
    def _next(self, cls) -> int:
        seq = self._seq[cls]
        self._seq[cls] = (seq + 1) & 0xFFFFFFFF
        return seq

    def _frame(self, msg) -> bytes:
        return frame(msg, self.version)

    def hello(self) -> bytes:
        return self._frame(proto.Hello(protocol_version=self.version, role=proto.Role.VEHICLE,
                                       capabilities=CAPABILITIES, name=self.name[:16]))

    def status(self) -> bytes:
        state = self.state()
        self._state_sent = int(state)
        self._next_status_t = self.t + STATUS_S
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
        hb_steps = max(1, round(HEARTBEAT_S / self.dt))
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


# --------------------------------------------------------------------------------------------
# Transports and the real-time driver


class PtyTransport:
    """The master side of a pseudo-terminal; the station opens the slave.

    Linux reports EIO on the master while no process has the slave open. Nothing is written
    then: the kernel would buffer it, and a station opening the port later would first read
    seconds-old frames.
    """

    def __init__(self, master_fd: int, slave_path: str):
        self.fd = master_fd
        self.path = slave_path
        self.attached = False
        fl = fcntl.fcntl(master_fd, fcntl.F_GETFL)
        fcntl.fcntl(master_fd, fcntl.F_SETFL, fl | os.O_NONBLOCK)

    @classmethod
    def open(cls) -> PtyTransport:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line editing: a byte pipe, like a UART
        attrs = termios.tcgetattr(slave)
        attrs[3] &= ~termios.ECHO
        termios.tcsetattr(slave, termios.TCSANOW, attrs)
        path = os.ttyname(slave)
        os.close(slave)
        return cls(master, path)

    def read(self, timeout: float) -> bytes:
        if not self.attached:
            # select() reports a master without a slave as readable at once; poll gently
            try:
                data = os.read(self.fd, 4096)
                self.attached = True
                return data
            except BlockingIOError:
                self.attached = True
                return b""
            except OSError as exc:
                if exc.errno != errno.EIO:
                    raise
                time.sleep(min(timeout, 0.01))
                return b""
        r, _, _ = select.select([self.fd], [], [], max(0.0, timeout))
        if not r:
            return b""
        try:
            return os.read(self.fd, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            self.attached = False  # the station closed the port
            return b""

    def write(self, data: bytes) -> bool:
        if not self.attached:
            return False
        try:
            os.write(self.fd, data)
            return True
        except BlockingIOError:
            return False  # the station is not reading: drop, as a UART would overrun
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            self.attached = False
            return False

    def close(self) -> None:
        os.close(self.fd)


class SerialTransport:
    """A real serial port through pyserial."""

    def __init__(self, port: str, baud: int):
        import serial

        self.path = port
        self.attached = True
        self.port = serial.serial_for_url(port, baudrate=baud, timeout=0.005, write_timeout=0.1)

    def read(self, timeout: float) -> bytes:
        return self.port.read(self.port.in_waiting or 1)

    def write(self, data: bytes) -> bool:
        import serial

        try:
            self.port.write(data)
            return True
        except serial.SerialTimeoutException:
            return False

    def close(self) -> None:
        self.port.close()


class PacedWriter:
    """Writes frames in order from its own thread, each after its line time at ``baud``."""

    def __init__(self, transport, baud: int):
        self.transport = transport
        self.byte_s = proto.BITS_PER_BYTE / baud
        self.q: queue.Queue[bytes | None] = queue.Queue(maxsize=256)
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name="device-writer", daemon=True)
        self._thread.start()

    def put(self, data: bytes) -> None:
        if not data:
            return
        try:
            self.q.put_nowait(data)
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        free_at = time.monotonic()
        while (data := self.q.get()) is not None:
            now = time.monotonic()
            free_at = max(now, free_at) + len(data) * self.byte_s
            time.sleep(max(0.0, free_at - now))
            if not self.transport.write(data):
                self.dropped += 1

    def close(self) -> None:
        self.q.put(None)
        self._thread.join(timeout=1.0)


def serve(transport, vv: VirtualVehicle, *, baud: int, stop: threading.Event) -> None:
    """Run the virtual vehicle in real time until ``stop`` is set."""
    writer = PacedWriter(transport, baud)
    t0 = time.monotonic()
    was_attached = False
    try:
        while not stop.is_set():
            data = transport.read(max(0.0, t0 + vv.t + vv.dt - time.monotonic()))
            if transport.attached and not was_attached:
                # A pty shows a station arriving, which a UART cannot: start a fresh session
                # and announce the board as it would at boot.
                vv.handshake_ok, vv.last_seq = False, None
                writer.put(vv.boot())
            was_attached = transport.attached
            if data:
                writer.put(vv.receive(data))
            now = time.monotonic() - t0
            if now - vv.t > 1.0:  # the process was suspended: carry on from here, do not race
                vv.log(f"t={vv.t:.3f} device fell {now - vv.t:.1f} s behind real time")
                t0 += now - vv.t
                now = vv.t
            writer.put(vv.advance(now))
    finally:
        writer.close()


# --------------------------------------------------------------------------------------------
# Command line


def add_arguments(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--pty", action="store_true",
                       help="create a pseudo-terminal; its path is the first line of stdout")
    where.add_argument("--port", help="serve a real serial port, e.g. /dev/ttyUSB0")
    p.add_argument("--symlink", metavar="PATH",
                   help="with --pty: also make PATH a symlink to it (a stable path across restarts)")
    p.add_argument("--baud", type=int, default=proto.DEFAULT_BAUD, help="line rate, also the pty's pacing (115200)")
    p.add_argument("--vehicle", default="l2rov", help="preset name or vehicle file")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    p.add_argument("--initial-depth", type=float, default=0.0, help="start depth, m")
    p.add_argument("--rate", type=float, default=None, help="sensor rate, Hz (default: the vehicle's)")
    p.add_argument("--name", default=None, help="board name in Hello (default: the vehicle's)")
    p.add_argument("--pressure-only", action="store_true", help="send depth_m as NaN: the station derives it")
    f = p.add_argument_group("fault injection (vehicle time, s)")
    f.add_argument("--leak-after", type=float, metavar="S", help="the leak sensor goes wet")
    f.add_argument("--depth-fails-after", type=float, metavar="S", help="pressure and depth become NaN")
    f.add_argument("--battery-sag", type=float, default=0.0, metavar="V_PER_S", help="battery voltage drop rate")
    f.add_argument("--silent-after", type=float, metavar="S", help="the board stops sending (port stays open)")
    f.add_argument("--protocol-version", type=int, default=proto.PROTOCOL_VERSION,
                   help="play a board of another protocol version")


def _symlink(target: str, link: str) -> None:
    tmp = f"{link}.{os.getpid()}.tmp"
    os.symlink(target, tmp)
    os.replace(tmp, link)  # atomic: a station never sees the path missing mid-restart


def main(args: argparse.Namespace) -> int:
    def log(msg: str) -> None:
        print(f"gcs device: {msg}", file=sys.stderr, flush=True)

    try:
        vehicle = load_vehicle(args.vehicle)
        if args.baud <= 0:
            raise ValueError(f"baud = {args.baud} must be a positive integer")
        faults = Faults(leak_after_s=args.leak_after, depth_fails_after_s=args.depth_fails_after,
                        battery_sag_vps=args.battery_sag, silent_after_s=args.silent_after)
        vv = VirtualVehicle(vehicle, seed=args.seed, initial_depth_m=args.initial_depth, faults=faults,
                            sensor_rate_hz=args.rate, name=args.name or vehicle.name,
                            protocol_version=args.protocol_version, pressure_only=args.pressure_only,
                            log=log)
    except ValueError as exc:
        print(f"gcs device: {exc}", file=sys.stderr)
        return 2
    from sim.dynamics import warm_up

    warm_up()
    try:
        transport = PtyTransport.open() if args.pty else SerialTransport(args.port, args.baud)
    except Exception as exc:
        print(f"gcs device: cannot open port: {exc}", file=sys.stderr)
        return 1
    path = transport.path
    if args.pty and args.symlink:
        _symlink(transport.path, args.symlink)
        path = args.symlink
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    print(path, flush=True)
    log(f"{vehicle.name} on {transport.path}, {args.baud} baud, sensors at {1 / vv.sensor_period_s:g} Hz, "
        f"protocol version {vv.version}")
    try:
        serve(transport, vv, baud=args.baud, stop=stop)
    finally:
        transport.close()
        if args.pty and args.symlink:
            try:
                if os.readlink(args.symlink) == transport.path:
                    os.unlink(args.symlink)
            except OSError:
                pass
        log("stopped")
    return 0
