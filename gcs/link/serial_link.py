"""The vehicle link over a serial port (pyserial): the same interface as the simulator link.

``gcs run --link serial:PATH[?baud=N]`` flies a vehicle board (or ``gcs device``) through this
class. The control loop must never wait on the port, so two threads do the I/O:

* the reader owns the connection: it opens the port, sends 0x00 and Hello (docs/protocol.md,
  section 3), feeds every byte to a :class:`~gcs.link.protocol.StreamDecoder`, keeps the
  newest sensor sample, sends heartbeats at 5 Hz, and when the port fails (device killed, pty
  closed, USB unplugged) closes it and reopens the path with exponential backoff;
* the writer sends what the loop and the reader queue: only the newest ThrusterCommand
  matters, so a command waiting to be written is replaced rather than queued behind.

``read()`` and ``send()`` only touch memory, under a lock held for microseconds.

``ok`` is the connection's own view (port open and a compatible Hello received). Whether
frames are still arriving in time is the failsafe monitor's call (:mod:`gcs.flight.failsafe`), which
combines the two into the station's ``link.ok``.

The past is refused: a sensor frame whose sequence number or vehicle time does not move forward
(a duplicate, a reordered or replayed frame) is dropped and counted (``sensor_frames_stale``),
never flown on and never counted as frames lost. A board that reboots is noticed, by a Hello it
sends unasked while the handshake stands, by a Status that no longer knows the station, or by a
vehicle clock that restarted across a reconnection; each raises ``vehicle_restarted`` (a note
the failsafes turn into auto modes off: a freshly booted board is not handed the old set-points
until the pilot engages them again), and the sequence and time checks start afresh.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import serial
from numpy.typing import ArrayLike, NDArray

from gcs.link import protocol as proto
from gcs.link.reconnect import BACKOFF_S, reopen, start_threads, stop_threads
from gcs.link.samples import from_wire
from sim.errors import RangeError
from sim.sensors import ATMOSPHERE_PA, SensorSample

if TYPE_CHECKING:
    from gcs.link.mavlink.url import MavlinkUrl

log = logging.getLogger(__name__)

LINK_FORMS = "sim, serial:PATH[?baud=N], mavlink:URL"
SERIAL_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
                1000000, 1500000, 2000000)
HELLO_RETRY_S = 0.5
#: A vehicle Hello this long after the station's own is not a reply: the board booted.
REPLY_WINDOW_S = 1.0
READ_TIMEOUT_S = 0.01
WRITE_TIMEOUT_S = 0.05


@dataclass(frozen=True)
class LinkSpec:
    """A parsed ``--link`` value."""

    kind: str  # "sim", "serial" or "mavlink"
    path: str | None = None
    baud: int = proto.DEFAULT_BAUD
    mavlink: MavlinkUrl | None = None  # kind "mavlink"


def parse_link_spec(spec: str) -> LinkSpec:
    """``sim`` or ``serial:PATH[?baud=N]``; RangeError naming the field, value and allowed values."""
    if spec == "sim":
        return LinkSpec("sim")
    scheme, sep, rest = spec.partition(":")
    if scheme == "mavlink":
        from gcs.link.mavlink.url import parse_mavlink_url

        return LinkSpec("mavlink", mavlink=parse_mavlink_url(spec))
    if not sep or scheme != "serial":
        raise RangeError("link", spec, LINK_FORMS, f"link = {spec!r} is not a known link; allowed: {LINK_FORMS}")
    path, _, query = rest.partition("?")
    if not path:
        raise RangeError("link", spec, LINK_FORMS,
                         f"link = {spec!r} names no port; allowed: {LINK_FORMS}, e.g. serial:/dev/ttyUSB0")
    baud = proto.DEFAULT_BAUD
    for item in filter(None, query.split("&")):
        key, eq, value = item.partition("=")
        if key != "baud" or not eq:
            raise RangeError(f"link.{key}", value, "baud",
                             f"link option {key!r} is not known; allowed: baud=N")
        try:
            baud = int(value)
        except ValueError:
            baud = -1  # not a baud: refused below
        if baud not in SERIAL_BAUDS:
            raise RangeError("baud", value, ", ".join(map(str, SERIAL_BAUDS)),
                             f"baud = {value} is not allowed; allowed: {', '.join(map(str, SERIAL_BAUDS))}")
    return LinkSpec("serial", path, baud)


def check_budget(baud: int, sensor_rate_hz: float) -> float:
    """The vehicle-to-station line load at this baud; refuses a line that cannot carry it."""
    rates: dict[type[proto.Message] | proto.MessageType, float] = {
        proto.SensorSample: sensor_rate_hz, proto.Status: 1.0 / proto.STATUS_S,
        proto.Heartbeat: 1.0 / proto.HEARTBEAT_S}
    load = proto.link_load(rates, baud)
    if load > 0.9:
        ok = [b for b in SERIAL_BAUDS if proto.link_load(rates, b) <= 0.9]
        raise RangeError("baud", baud, ", ".join(map(str, ok)),
                         f"baud = {baud} cannot carry {sensor_rate_hz:g} Hz telemetry "
                         f"({load:.0%} of the line); allowed: {', '.join(map(str, ok))}")
    return load


class SerialLinkError(RuntimeError):
    """The port could not be opened at start-up."""


class SerialLink:
    kind = "serial"
    simulated = False

    def __init__(self, path: str, *, baud: int = proto.DEFAULT_BAUD, rho_g: float,
                 surface_pressure_pa: float = ATMOSPHERE_PA, sensor_rate_hz: float = 20.0,
                 name: str = "gcs") -> None:
        if baud not in SERIAL_BAUDS:
            raise RangeError("baud", baud, ", ".join(map(str, SERIAL_BAUDS)))
        self.load = check_budget(baud, sensor_rate_hz)
        self.path = path
        self.baud = baud
        self.rho_g = rho_g
        self.surface_pressure_pa = surface_pressure_pa
        self.name = name
        self.decoder = proto.StreamDecoder()
        #: link happenings for the station's event log, (code, severity, message); the
        #: station drains it from the loop (deque appends and pops are thread-safe)
        self.notes: deque[tuple[str, str, str]] = deque(maxlen=100)
        self._lock = threading.Condition()
        self._port: serial.Serial | None = None
        self._gen = 0  # connection generation: frames queued for an old connection are dropped
        self._ctrl: list[bytes] = []
        self._cmd: NDArray[np.float64] | None = None
        self._cmd_seq = 0
        self._write_error: Exception | None = None
        self._closing = False
        self._wake = threading.Event()  # cuts a reconnection wait short when closing
        self._threads: list[threading.Thread] = []
        self.io_realtime = False  # the reader and writer in SCHED_FIFO (start_threads)
        self._latest: SensorSample | None = None
        self._latest_rx = -math.inf
        self._last_sensor_seq: int | None = None
        self._last_sensor_t: float | None = None  # vehicle time of the newest frame accepted
        self._t_before: float | None = None  # ... as it was when the previous connection ended
        self._hello_sent = -math.inf
        self.handshake = "none"  # none | pending | ok | mismatch
        self.problem: str | None = "not opened"
        self.vehicle: dict[str, Any] | None = None
        self.vehicle_state = proto.StateFlag(0)
        self.vehicle_error: int = proto.ErrorCode.NONE
        self.sensor_frames = 0
        self.sensor_frames_lost = 0
        self.sensor_frames_stale = 0
        self.vehicle_restarts = 0
        self.commands_sent = 0
        self.commands_invalid = 0
        self.write_timeouts = 0
        self.acks_refused = 0
        self.connects = 0
        self.port_losses = 0

    # --- the link interface ------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        return self._port is not None and self.handshake == "ok"

    def read(self) -> SensorSample | None:
        """The newest sensor sample of the present connection, or None; never waits."""
        return self._latest if self.ok else None

    def send(self, commands: ArrayLike) -> None:
        """Queue six normalised commands; replaces a command not yet written."""
        c = np.asarray(commands, dtype=float)
        if c.shape != (6,) or not np.all(np.isfinite(c)):
            self.commands_invalid += 1  # never send a NaN thrust: neutral instead
            c = np.zeros(6)
        with self._lock:
            self._cmd = np.clip(c, -1.0, 1.0)
            self._lock.notify()

    def neutral(self) -> None:
        self.send(np.zeros(6))

    # --- life cycle --------------------------------------------------------------------------
    def open(self) -> None:
        """Open the port once, synchronously (SerialLinkError with the OS's reason if that
        fails), then start the reader and writer threads, which keep it open from then on."""
        try:
            port = self._open_port()
        except (serial.SerialException, OSError, ValueError) as exc:
            raise SerialLinkError(f"cannot open serial port {self.path}: {exc}") from None
        self._attach(port)
        start_threads(self, ((self._reader, "serial-reader"), (self._writer, "serial-writer")))

    def close(self) -> None:
        """Write what is queued (the station queues neutral first), then stop and close."""
        stop_threads(self)
        self._detach(None)

    def _open_port(self) -> serial.Serial:
        return serial.serial_for_url(self.path, baudrate=self.baud, timeout=READ_TIMEOUT_S,
                                     write_timeout=WRITE_TIMEOUT_S)

    def _attach(self, port: serial.Serial) -> None:
        with self._lock:
            self._port = port
            self._gen += 1
            self._ctrl.clear()
            self._cmd = None
            self._cmd_seq = 0  # the board resets its sequence check on our Hello
            self._write_error = None
            self._latest = None
            self._last_sensor_seq = None
            if self._last_sensor_t is not None:
                self._t_before = self._last_sensor_t
            self._last_sensor_t = None
            self.problem = "waiting for the vehicle's Hello"
        self.decoder.reset()
        self.connects += 1
        self.notes.append(("serial_connected", "info", f"serial port {self.path} open at {self.baud} baud"))
        self._send_hello()

    def _detach(self, reason: str | None) -> None:
        with self._lock:
            port, self._port = self._port, None
            self._gen += 1
            self._latest = None
            self.handshake = "none"
            if reason:
                self.problem = reason
        if port is not None:
            try:
                port.close()
            except Exception:
                pass
        if reason:
            self.port_losses += 1
            self.notes.append(("serial_lost", "critical", reason))
            log.warning("%s", reason)

    def _queue(self, data: bytes) -> None:
        with self._lock:
            self._ctrl.append(data)
            self._lock.notify()

    def _send_hello(self) -> None:
        self._hello_sent = time.monotonic()
        if self.handshake != "mismatch":
            self.handshake = "pending"
        self._queue(b"\x00" + proto.encode_frame(proto.Hello(role=proto.Role.STATION, name=self.name)))

    # --- threads -----------------------------------------------------------------------------
    def _reader(self) -> None:
        backoff = BACKOFF_S[0]
        next_hb = time.monotonic()
        hb_seq = 0
        while not self._closing:
            port = self._port
            if port is None:
                port, backoff, closing = reopen(self._wake, backoff, self._open_port,
                                                (serial.SerialException, OSError, ValueError))
                if closing:
                    break
                if port is not None:
                    self._attach(port)
                continue
            try:
                if self._write_error is not None:
                    raise self._write_error
                data = port.read(port.in_waiting or 1)
            except (serial.SerialException, OSError, TypeError) as exc:
                # TypeError: pyserial's read on a port closed under it
                why = "the device went away" if "returned no data" in str(exc) else str(exc)
                self._detach(f"serial port {self.path} lost: {why}")
                continue
            if data:
                for msg in self.decoder.feed(data):
                    self._handle(msg)
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + proto.HEARTBEAT_S
                self._queue(proto.encode_frame(proto.Heartbeat(seq=hb_seq, time_s=now)))
                hb_seq = (hb_seq + 1) & 0xFFFFFFFF
            if self.handshake == "pending" and now - self._hello_sent > HELLO_RETRY_S:
                self._send_hello()

    def _restarted(self, why: str) -> None:
        """The board rebooted: say so (the failsafes switch the auto modes off) and check its
        frames afresh."""
        self.vehicle_restarts += 1
        self._last_sensor_seq = None
        self._last_sensor_t = None
        self._t_before = None
        name = (self.vehicle or {}).get("name", "the vehicle")
        self.notes.append(("vehicle_restarted", "critical",
                           f"vehicle {name!r} restarted ({why}): auto modes off until the pilot engages them again"))
        log.warning("vehicle %r restarted (%s)", name, why)

    def _stale(self, msg: proto.SensorSample) -> bool:
        """A frame from the past (duplicate, reordered, replayed): not to be flown on."""
        if self._last_sensor_seq is None:
            return False
        gap = proto.seq_delta(self._last_sensor_seq, msg.seq)
        return gap == 0 or gap >= 1 << 31 or (self._last_sensor_t is not None and msg.time_s <= self._last_sensor_t)

    def _handle(self, msg: proto.Message) -> None:
        if isinstance(msg, proto.SensorSample):
            if self._last_sensor_seq is None and self._t_before is not None:
                before, self._t_before = self._t_before, None
                if msg.time_s < before:
                    self._restarted(f"its clock restarted: t = {msg.time_s:.2f} s after {before:.2f} s "
                                    "before the reconnection")
            if self._stale(msg):
                self.sensor_frames_stale += 1
                if self.sensor_frames_stale == 1 or self.sensor_frames_stale % 1000 == 0:
                    self.notes.append(("sensor_frames_stale", "warning",
                                       f"sensor frame seq {msg.seq} at t = {msg.time_s:.2f} s is older than the "
                                       f"last one (t = {self._last_sensor_t:.2f} s): dropped "
                                       f"({self.sensor_frames_stale} so far)"))
                return
            if self._last_sensor_seq is not None:
                gap = proto.seq_delta(self._last_sensor_seq, msg.seq)
                if gap > 1:
                    self.sensor_frames_lost += gap - 1
            self._last_sensor_seq = msg.seq
            self._last_sensor_t = msg.time_s
            self.sensor_frames += 1
            self._latest = from_wire(msg, rho_g=self.rho_g, surface_pressure_pa=self.surface_pressure_pa)
            self._latest_rx = time.monotonic()
        elif isinstance(msg, proto.Hello):
            self._on_hello(msg)
        elif isinstance(msg, proto.Status):
            self.vehicle_state, self.vehicle_error = proto.StateFlag(msg.state), msg.error_code
            restarted = self.handshake == "ok" and not msg.state & proto.StateFlag.HANDSHAKE_OK
            if restarted and time.monotonic() - self._hello_sent > HELLO_RETRY_S:
                # the board lost our Hello (it rebooted): introduce ourselves again
                self._restarted("it no longer knows the station")
                self._send_hello()
        elif isinstance(msg, proto.Ack) and msg.result != proto.AckResult.OK:
            self.acks_refused += 1

    def _on_hello(self, msg: proto.Hello) -> None:
        if msg.role != proto.Role.VEHICLE:
            return
        self.vehicle = {
            "name": msg.name,
            "protocol_version": msg.protocol_version,
            "capabilities": [c.name for c in proto.Capability if msg.capabilities & c],
        }
        if msg.protocol_version != proto.PROTOCOL_VERSION:
            if self.handshake != "mismatch":
                self.problem = (f"vehicle {msg.name!r} speaks protocol version {msg.protocol_version}, "
                                f"this station speaks version {proto.PROTOCOL_VERSION}: not flying")
                self.notes.append(("version_mismatch", "critical", self.problem))
            self.handshake = "mismatch"
            return
        if self.handshake != "ok":
            self.handshake = "ok"
            self.problem = None
            self.notes.append(("vehicle_hello", "info",
                               f"vehicle {msg.name!r} (protocol version {msg.protocol_version}) on {self.path}"))
        elif time.monotonic() - self._hello_sent > REPLY_WINDOW_S:
            # a Hello nobody asked for while the handshake stands: the board booted
            self._restarted("it said Hello again, as a board does when it boots")
            self._send_hello()

    def _writer(self) -> None:
        while True:
            with self._lock:
                while not (self._closing or self._ctrl or self._cmd is not None):
                    self._lock.wait()
                port, gen = self._port, self._gen
                frames, self._ctrl = self._ctrl, []
                cmd, self._cmd = self._cmd, None
                closing = self._closing
                data = b"".join(frames)
                if cmd is not None and self.handshake == "ok" and port is not None:
                    data += proto.encode_frame(proto.ThrusterCommand(
                        seq=self._cmd_seq, commands=cmd))  # type: ignore[arg-type]  # stored as a tuple (__post_init__)
                    self._cmd_seq = (self._cmd_seq + 1) & 0xFFFFFFFF
                    self.commands_sent += 1
            if port is not None and data and gen == self._gen:
                try:
                    port.write(data)
                except serial.SerialTimeoutException:
                    self.write_timeouts += 1  # the far end is not reading; the next command replaces this one
                except (serial.SerialException, OSError, TypeError) as exc:
                    self._write_error = exc
            if closing:
                return

    # --- views -------------------------------------------------------------------------------
    def health(self) -> dict[str, Any]:
        """Connection state and counters, for the station status under ``link``."""
        age = time.monotonic() - self._latest_rx
        return {
            "port": self.path,
            "baud": self.baud,
            "line_load": round(self.load, 4),
            "connected": self._port is not None,
            "handshake": self.handshake,
            "problem": self.problem,
            "vehicle": self.vehicle,
            "vehicle_state": [f.name for f in proto.StateFlag if self.vehicle_state & f],
            "vehicle_error": getattr(self.vehicle_error, "name", self.vehicle_error),
            **self.decoder.counters(),
            "sensor_frames": self.sensor_frames,
            "sensor_frames_lost": self.sensor_frames_lost,
            "sensor_frames_stale": self.sensor_frames_stale,
            "vehicle_restarts": self.vehicle_restarts,
            "commands_sent": self.commands_sent,
            "commands_invalid": self.commands_invalid,
            "write_timeouts": self.write_timeouts,
            "acks_refused": self.acks_refused,
            "connects": self.connects,
            "port_losses": self.port_losses,
            "last_frame_age_s": round(age, 4) if math.isfinite(age) else None,
        }
