"""Versioned serial wire protocol between the station and a vehicle board.

The link is a plain UART (USB-serial or a tether modem) that can drop, duplicate or flip bytes
and that either side may join mid-stream. The framing is chosen so that damage costs exactly the
frame it hits and nothing more:

* COBS encoding removes every 0x00 from a frame, so a single 0x00 can mark the end of each frame.
  A receiver that loses sync simply waits for the next 0x00; no length field can be corrupted
  into swallowing the following frames.
* A CRC-16/CCITT-FALSE over the un-encoded payload rejects flipped bits. It is the CRC that
  small MCUs ship in their HAL and that Python has in :func:`binascii.crc_hqx`.
* Every payload carries the protocol version, so a frame is never parsed with the wrong layout
  even if the receiver missed the :class:`Hello` handshake (for example, the station opened the
  port after the board had already booted and announced itself).

Payload layout (before COBS; all multi-byte values little-endian, including the CRC)::

    offset 0   u8   message type   (MessageType)
    offset 1   u8   protocol version (PROTOCOL_VERSION)
    offset 2   ...  body, fixed size per message type (struct, no padding)
    end-2      u16  CRC-16/CCITT-FALSE over offsets 0 .. end-3

Every body has a fixed size and every payload is at most :data:`MAX_PAYLOAD_SIZE` bytes, so the
COBS encoding adds exactly one byte and the receiver's buffer has a hard upper bound.

docs/protocol.md is the reference for the vehicle-side implementation; keep the two in step.
"""

from __future__ import annotations

import binascii
import enum
import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import ClassVar, TypeVar

from cobs import cobs

__all__ = [
    "PROTOCOL_VERSION",
    "DEFAULT_BAUD",
    "BITS_PER_BYTE",
    "MAX_PAYLOAD_SIZE",
    "MAX_ENCODED_SIZE",
    "HELLO_NAME_MAX_BYTES",
    "MessageType",
    "Role",
    "Capability",
    "StateFlag",
    "ErrorCode",
    "AckResult",
    "Hello",
    "SensorSample",
    "ThrusterCommand",
    "Heartbeat",
    "Status",
    "Ack",
    "Message",
    "MESSAGE_CLASSES",
    "ProtocolError",
    "FrameError",
    "CrcError",
    "UnknownMessageTypeError",
    "VersionMismatchError",
    "FieldValueError",
    "crc16",
    "encode_frame",
    "decode_frame",
    "encoded_size",
    "transmit_time_s",
    "link_load",
    "seq_delta",
    "StreamDecoder",
]

#: Bumped whenever any body layout or the framing changes. Adding a new message type, enum value
#: or flag bit does not bump it: receivers must ignore unknown flag bits and carry unknown enum
#: values through, and unknown message types are counted and skipped.
PROTOCOL_VERSION = 1

#: 115200 8N1 is the fastest rate every USB-serial bridge and MCU UART in use handles reliably.
DEFAULT_BAUD = 115_200

#: 8N1: one start bit, eight data bits, one stop bit.
BITS_PER_BYTE = 10

#: Largest un-encoded payload (type + version + body + CRC). Up to 254 bytes COBS needs exactly
#: one overhead byte, which keeps firmware buffers and the size arithmetic trivial.
MAX_PAYLOAD_SIZE = 254

#: Largest COBS-encoded frame, excluding the 0x00 delimiter. Bounds the decoder's buffer.
MAX_ENCODED_SIZE = MAX_PAYLOAD_SIZE + 1

#: The Hello name is a fixed-size field so the body size stays fixed.
HELLO_NAME_MAX_BYTES = 16

_HEADER = struct.Struct("<BB")
_CRC = struct.Struct("<H")
_F32 = struct.Struct("<f")
_OVERHEAD = _HEADER.size + _CRC.size  # payload bytes that are not body
_M = TypeVar("_M")


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR)."""
    return binascii.crc_hqx(data, 0xFFFF)


# --------------------------------------------------------------------------------------------
# Errors


class ProtocolError(ValueError):
    """A received frame could not be turned into a message.

    A ValueError so callers that treat any bad input alike need not know this module.
    """


class FrameError(ProtocolError):
    """The frame itself is damaged: bad COBS, too short, CRC mismatch or wrong body length.

    These are what line noise and torn frames produce, so the decoder counts them as
    ``frames_bad``.
    """


class CrcError(FrameError):
    """The CRC did not match; the payload is not what the sender sent."""


class UnknownMessageTypeError(ProtocolError):
    """An intact frame of a type this station does not know (likely newer firmware)."""

    def __init__(self, type_id: int) -> None:
        super().__init__(f"unknown message type 0x{type_id:02X}")
        self.type_id = type_id


class VersionMismatchError(ProtocolError):
    """An intact frame sent with a protocol version whose layouts this station cannot read."""

    def __init__(self, type_id: int, version: int) -> None:
        super().__init__(
            f"message type 0x{type_id:02X} uses protocol version {version}, "
            f"this station speaks version {PROTOCOL_VERSION}"
        )
        self.type_id = type_id
        self.version = version


class FieldValueError(ProtocolError):
    """An intact frame whose field values are not allowed (e.g. a thruster command of 3.0).

    Rejected on receipt as well as on sending, because a CRC only proves the bytes arrived as
    sent, not that the sender was right to send them.
    """


# --------------------------------------------------------------------------------------------
# Enumerations


class MessageType(enum.IntEnum):
    """Fixed numeric ids. Never reuse or renumber an id; retire it instead.

    0x00 and 0xFF are reserved as never-valid so that blank or erased buffers do not parse.
    """

    HELLO = 0x01
    HEARTBEAT = 0x02
    STATUS = 0x03
    ACK = 0x04
    SENSOR_SAMPLE = 0x10
    THRUSTER_COMMAND = 0x20


class Role(enum.IntEnum):
    """Which end of the link sent a Hello. 0 is reserved so a zeroed field is not a role."""

    STATION = 1
    VEHICLE = 2


class Capability(enum.IntFlag):
    """What a vehicle board provides, announced in its Hello. A station sends 0.

    The station uses these to decide which SensorSample fields to expect as NaN and whether the
    board will act on ThrusterCommand at all.
    """

    PRESSURE = 1 << 0  # fills SensorSample.pressure_pa
    DEPTH = 1 << 1  # fills SensorSample.depth_m (computed on board)
    WATER_TEMPERATURE = 1 << 2
    ATTITUDE = 1 << 3  # roll, pitch, yaw
    BODY_RATES = 1 << 4  # p, q, r
    BATTERY = 1 << 5
    LEAK_SENSOR = 1 << 6
    INTERNAL_ENVIRONMENT = 1 << 7  # internal pressure and temperature
    THRUSTERS = 1 << 8  # accepts ThrusterCommand


class StateFlag(enum.IntFlag):
    """Vehicle state bits reported in Status (16 bits on the wire)."""

    ARMED = 1 << 0  # thrusters may be driven by ThrusterCommand
    WATCHDOG_TRIPPED = 1 << 1  # commands stopped arriving; thrusters forced to zero
    LEAK = 1 << 2
    LOW_BATTERY = 1 << 3
    FAILSAFE = 1 << 4  # thrusters held at zero for any reason
    SENSOR_FAULT = 1 << 5
    HANDSHAKE_OK = 1 << 6  # a compatible station Hello has been received


class ErrorCode(enum.IntEnum):
    """The most recent fault reported in Status (16 bits). 0 means no fault."""

    NONE = 0
    INTERNAL = 1
    SENSOR_FAILURE = 2
    THRUSTER_FAULT = 3
    LEAK = 4
    LOW_BATTERY = 5
    WATCHDOG = 6
    OVER_TEMPERATURE = 7
    VERSION_MISMATCH = 8


class AckResult(enum.IntEnum):
    """Outcome carried by Ack (8 bits)."""

    OK = 0
    NOT_ARMED = 1  # command understood but the vehicle is disarmed
    STALE = 2  # sequence number older than one already applied
    UNSUPPORTED = 3  # the board does not implement this message
    BUSY = 4
    INVALID = 5  # field values refused
    FAILSAFE = 6  # refused because a failsafe is active


def _as_enum(cls: type[enum.IntEnum], value: int) -> int:
    """Known values become enum members (readable logs); unknown ones stay plain ints.

    Enum values may be added without a version bump, so an unknown value from newer firmware is
    carried through rather than rejected.
    """
    try:
        return cls(value)
    except ValueError:
        return value


# --------------------------------------------------------------------------------------------
# Field checks shared by encode (refuse to send) and decode (refuse to accept)


def _check_uint(owner: str, name: str, value: object, bits: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{owner}.{name} = {value!r} must be an integer")
    hi = (1 << bits) - 1
    if not 0 <= value <= hi:
        raise ValueError(f"{owner}.{name} = {value!r} is outside the allowed range [0, {hi}]")
    return value


def _to_float(owner: str, name: str, value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {value!r} must be a number") from None


def _check_f32(owner: str, name: str, value: object, *, allow_nan: bool) -> float:
    """A finite value that fits float32, or NaN where NaN means "not measured"."""
    v = _to_float(owner, name, value)
    if math.isnan(v):
        if allow_nan:
            return v
        raise ValueError(f"{owner}.{name} = {value!r} must be finite")
    if math.isinf(v):
        allowed = "finite or NaN" if allow_nan else "finite"
        raise ValueError(f"{owner}.{name} = {value!r} must be {allowed}")
    try:
        _F32.pack(v)
    except OverflowError:
        raise ValueError(f"{owner}.{name} = {value!r} does not fit in float32") from None
    return v


def _check_f64(owner: str, name: str, value: object) -> float:
    v = _to_float(owner, name, value)
    if not math.isfinite(v):
        raise ValueError(f"{owner}.{name} = {value!r} must be finite")
    return v


def _validated(cls: type, body_struct: struct.Struct, body: bytes) -> tuple:
    """Unpack a body, refusing a wrong length as frame damage."""
    if len(body) != body_struct.size:
        raise FrameError(f"{cls.__name__} body is {len(body)} bytes, expected {body_struct.size}")
    return body_struct.unpack(body)


def _from_wire(build: Callable[[], _M]) -> _M:
    """Run a decode-side constructor, reporting refused values as FieldValueError."""
    try:
        return build()
    except (ValueError, TypeError) as exc:
        raise FieldValueError(str(exc)) from exc


# --------------------------------------------------------------------------------------------
# Messages. ``encode()`` returns the body only; ``encode_frame`` adds header, CRC and framing.
# Field order in each class is the wire order.


@dataclass(frozen=True, slots=True, kw_only=True)
class Hello:
    """Version handshake, sent by each side when the link comes up.

    Its type id and body layout are frozen for all protocol versions, so two ends that speak
    different versions can still read each other's Hello and report the mismatch clearly
    instead of silently dropping every frame.
    """

    TYPE: ClassVar[MessageType] = MessageType.HELLO
    _BODY: ClassVar[struct.Struct] = struct.Struct(f"<BBI{HELLO_NAME_MAX_BYTES}s")

    protocol_version: int = PROTOCOL_VERSION
    role: Role | int
    capabilities: Capability | int = 0
    name: str = ""

    def encode(self) -> bytes:
        o = "Hello"
        version = _check_uint(o, "protocol_version", self.protocol_version, 8)
        role = _check_uint(o, "role", self.role, 8)
        caps = _check_uint(o, "capabilities", self.capabilities, 32)
        if not isinstance(self.name, str):
            raise ValueError(f"{o}.name = {self.name!r} must be a str")
        raw = self.name.encode("utf-8")
        if len(raw) > HELLO_NAME_MAX_BYTES or "\0" in self.name:
            raise ValueError(
                f"{o}.name = {self.name!r} must be at most {HELLO_NAME_MAX_BYTES} UTF-8 bytes "
                "with no NUL characters"
            )
        return self._BODY.pack(version, role, caps, raw)

    @classmethod
    def decode(cls, body: bytes) -> Hello:
        version, role, caps, raw = _validated(cls, cls._BODY, body)

        def build() -> Hello:
            name = raw.split(b"\0", 1)[0].decode("utf-8")
            return cls(
                protocol_version=version,
                role=_as_enum(Role, role),
                capabilities=Capability(caps),
                name=name,
            )

        return _from_wire(build)


@dataclass(frozen=True, slots=True, kw_only=True)
class SensorSample:
    """One reading of every vehicle sensor, sent at the sensor rate (typically 20 Hz).

    Any float32 field may be NaN, meaning "not measured in this sample" (the sensor is absent,
    failed, or not updated). In particular the board may send ``pressure_pa``, ``depth_m`` or
    both; the station derives depth from pressure when ``depth_m`` is NaN. Using NaN rather
    than a separate validity mask keeps one source of truth per value.

    Angles are ZYX Euler angles of the body frame (x forward, y starboard, z down) relative to
    North-East-Down; p, q, r are body-axis rates. Depth is positive down; pressures are absolute.
    Float32 fields arrive rounded to float32 precision (about 7 significant digits, e.g. 0.06 Pa
    at 1 MPa), which is far below sensor noise.
    """

    TYPE: ClassVar[MessageType] = MessageType.SENSOR_SAMPLE
    _BODY: ClassVar[struct.Struct] = struct.Struct("<Id12fB")
    _FLOATS: ClassVar[tuple[str, ...]] = (
        "pressure_pa",
        "depth_m",
        "water_temp_c",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
        "p_radps",
        "q_radps",
        "r_radps",
        "battery_v",
        "internal_pressure_pa",
        "internal_temp_c",
    )
    _LEAK_BIT: ClassVar[int] = 0x01

    seq: int
    time_s: float
    pressure_pa: float = math.nan
    depth_m: float = math.nan
    water_temp_c: float = math.nan
    roll_rad: float = math.nan
    pitch_rad: float = math.nan
    yaw_rad: float = math.nan
    p_radps: float = math.nan
    q_radps: float = math.nan
    r_radps: float = math.nan
    battery_v: float = math.nan
    internal_pressure_pa: float = math.nan
    internal_temp_c: float = math.nan
    leak: bool = False

    def encode(self) -> bytes:
        o = "SensorSample"
        seq = _check_uint(o, "seq", self.seq, 32)
        t = _check_f64(o, "time_s", self.time_s)
        floats = [_check_f32(o, n, getattr(self, n), allow_nan=True) for n in self._FLOATS]
        flags = self._LEAK_BIT if self.leak else 0
        return self._BODY.pack(seq, t, *floats, flags)

    @classmethod
    def decode(cls, body: bytes) -> SensorSample:
        seq, t, *rest = _validated(cls, cls._BODY, body)
        *floats, flags = rest

        def build() -> SensorSample:
            o = "SensorSample"
            values = {
                n: _check_f32(o, n, v, allow_nan=True)
                for n, v in zip(cls._FLOATS, floats, strict=True)
            }
            return cls(
                seq=seq,
                time_s=_check_f64(o, "time_s", t),
                leak=bool(flags & cls._LEAK_BIT),  # other bits reserved: ignored
                **values,
            )

        return _from_wire(build)


@dataclass(frozen=True, slots=True, kw_only=True)
class ThrusterCommand:
    """Six normalised thruster commands in [-1, 1], index order as in the vehicle description.

    Normalised rather than in newtons so the board, which knows its ESCs, owns the mapping to
    PWM and the station never sends something the hardware cannot do. Out-of-range and
    non-finite values are refused at both ends: a clipped NaN is not a safe thrust.
    """

    TYPE: ClassVar[MessageType] = MessageType.THRUSTER_COMMAND
    _BODY: ClassVar[struct.Struct] = struct.Struct("<I6f")
    COUNT: ClassVar[int] = 6

    seq: int
    commands: tuple[float, float, float, float, float, float]

    def __post_init__(self) -> None:
        # Accept lists and numpy arrays but store a tuple, so equality and hashing behave.
        object.__setattr__(self, "commands", tuple(self.commands))

    def _checked(self) -> tuple[int, list[float]]:
        o = "ThrusterCommand"
        seq = _check_uint(o, "seq", self.seq, 32)
        if len(self.commands) != self.COUNT:
            raise ValueError(f"{o}.commands has {len(self.commands)} values, expected {self.COUNT}")
        out = []
        for i, value in enumerate(self.commands):
            v = _to_float(o, f"commands[{i}]", value)
            if not (math.isfinite(v) and -1.0 <= v <= 1.0):
                raise ValueError(
                    f"{o}.commands[{i}] = {value!r} is not a finite value "
                    "in the allowed range [-1, 1]"
                )
            out.append(v)
        return seq, out

    def encode(self) -> bytes:
        seq, values = self._checked()
        return self._BODY.pack(seq, *values)

    @classmethod
    def decode(cls, body: bytes) -> ThrusterCommand:
        seq, *values = _validated(cls, cls._BODY, body)

        def build() -> ThrusterCommand:
            msg = cls(seq=seq, commands=tuple(values))
            msg._checked()
            return msg

        return _from_wire(build)


@dataclass(frozen=True, slots=True, kw_only=True)
class Heartbeat:
    """Liveness in both directions, also while nothing else is being sent (e.g. disarmed).

    ``time_s`` is the sender's monotonic clock, which lets the receiver spot a reboot (time
    jumps back) and estimate clock offset.
    """

    TYPE: ClassVar[MessageType] = MessageType.HEARTBEAT
    _BODY: ClassVar[struct.Struct] = struct.Struct("<Id")

    seq: int
    time_s: float

    def encode(self) -> bytes:
        o = "Heartbeat"
        return self._BODY.pack(
            _check_uint(o, "seq", self.seq, 32), _check_f64(o, "time_s", self.time_s)
        )

    @classmethod
    def decode(cls, body: bytes) -> Heartbeat:
        seq, t = _validated(cls, cls._BODY, body)
        return _from_wire(lambda: cls(seq=seq, time_s=_check_f64("Heartbeat", "time_s", t)))


@dataclass(frozen=True, slots=True, kw_only=True)
class Status:
    """Vehicle state bits and latest fault, sent periodically and immediately on any change."""

    TYPE: ClassVar[MessageType] = MessageType.STATUS
    _BODY: ClassVar[struct.Struct] = struct.Struct("<IHH")

    seq: int
    state: StateFlag | int = 0
    error_code: ErrorCode | int = ErrorCode.NONE

    def encode(self) -> bytes:
        o = "Status"
        return self._BODY.pack(
            _check_uint(o, "seq", self.seq, 32),
            _check_uint(o, "state", self.state, 16),
            _check_uint(o, "error_code", self.error_code, 16),
        )

    @classmethod
    def decode(cls, body: bytes) -> Status:
        seq, state, error = _validated(cls, cls._BODY, body)
        return cls(seq=seq, state=StateFlag(state), error_code=_as_enum(ErrorCode, error))


@dataclass(frozen=True, slots=True, kw_only=True)
class Ack:
    """Acknowledges one received message, identified by its type and sequence number.

    Messages without a sequence number (Hello) are acknowledged with ``acked_seq = 0``.
    """

    TYPE: ClassVar[MessageType] = MessageType.ACK
    _BODY: ClassVar[struct.Struct] = struct.Struct("<BIB")

    acked_type: MessageType | int
    acked_seq: int
    result: AckResult | int = AckResult.OK

    def encode(self) -> bytes:
        o = "Ack"
        return self._BODY.pack(
            _check_uint(o, "acked_type", self.acked_type, 8),
            _check_uint(o, "acked_seq", self.acked_seq, 32),
            _check_uint(o, "result", self.result, 8),
        )

    @classmethod
    def decode(cls, body: bytes) -> Ack:
        acked_type, acked_seq, result = _validated(cls, cls._BODY, body)
        return cls(
            acked_type=_as_enum(MessageType, acked_type),
            acked_seq=acked_seq,
            result=_as_enum(AckResult, result),
        )


Message = Hello | SensorSample | ThrusterCommand | Heartbeat | Status | Ack

MESSAGE_CLASSES: Mapping[MessageType, type[Message]] = {
    cls.TYPE: cls for cls in (Hello, SensorSample, ThrusterCommand, Heartbeat, Status, Ack)
}

# Checked at import so a layout change that breaks the size bound cannot ship unnoticed.
assert all(c._BODY.size + _OVERHEAD <= MAX_PAYLOAD_SIZE for c in MESSAGE_CLASSES.values())


# --------------------------------------------------------------------------------------------
# Framing


def encode_frame(msg: Message) -> bytes:
    """The bytes to write to the port: COBS(type, version, body, CRC) followed by 0x00.

    Raises ValueError (naming the field) if the message holds values that may not be sent.
    """
    payload = _HEADER.pack(msg.TYPE, PROTOCOL_VERSION) + msg.encode()
    payload += _CRC.pack(crc16(payload))
    return cobs.encode(payload) + b"\x00"


def decode_frame(frame: bytes) -> Message:
    """Decode one COBS-encoded frame given without its 0x00 delimiter.

    Checks run in the order damage is most likely: COBS, length, CRC, then version and type
    (only meaningful once the CRC proves the bytes are the sender's), then body length and
    field values.
    Raises a :class:`ProtocolError` subclass describing the first failure.
    """
    if len(frame) > MAX_ENCODED_SIZE:
        raise FrameError(f"frame is {len(frame)} bytes, longer than {MAX_ENCODED_SIZE}")
    try:
        payload = cobs.decode(bytes(frame))
    except cobs.DecodeError as exc:
        raise FrameError(f"bad COBS encoding: {exc}") from None
    if len(payload) < _OVERHEAD:
        raise FrameError(f"payload is {len(payload)} bytes, shorter than {_OVERHEAD}")
    (sent_crc,) = _CRC.unpack_from(payload, len(payload) - _CRC.size)
    got_crc = crc16(payload[: -_CRC.size])
    if sent_crc != got_crc:
        raise CrcError(f"CRC mismatch: frame says 0x{sent_crc:04X}, computed 0x{got_crc:04X}")
    type_id, version = _HEADER.unpack_from(payload)
    # Hello's layout is the same in every version, so it is read whatever the version byte.
    if type_id != MessageType.HELLO and version != PROTOCOL_VERSION:
        raise VersionMismatchError(type_id, version)
    try:
        cls = MESSAGE_CLASSES[MessageType(type_id)]
    except ValueError:
        raise UnknownMessageTypeError(type_id) from None
    return cls.decode(payload[_HEADER.size : -_CRC.size])


def _message_class(message: type[Message] | MessageType | int) -> type[Message]:
    if isinstance(message, type):
        return message
    return MESSAGE_CLASSES[MessageType(message)]


def encoded_size(message: type[Message] | MessageType | int) -> int:
    """Bytes on the wire for one frame of this type, delimiter included.

    Exact, not an estimate: bodies are fixed-size and payloads stay under 255 bytes, where COBS
    always adds exactly one byte.
    """
    return _message_class(message)._BODY.size + _OVERHEAD + 1 + 1


def transmit_time_s(message: type[Message] | MessageType | int, baud: int = DEFAULT_BAUD) -> float:
    """Time one frame occupies the line at ``baud`` (8N1)."""
    return encoded_size(message) * BITS_PER_BYTE / baud


def link_load(
    rates_hz: Mapping[type[Message] | MessageType, float], baud: int = DEFAULT_BAUD
) -> float:
    """Fraction of one direction's capacity used by messages sent at the given rates.

    Keep it well below 1 (docs/protocol.md budgets 50 %) so that bursts, and the latency a
    USB-serial bridge adds, do not back up the transmit queue.
    """
    return sum(rate * transmit_time_s(m, baud) for m, rate in rates_hz.items())


def seq_delta(previous: int, current: int) -> int:
    """Messages advanced from ``previous`` to ``current``, modulo the uint32 wrap.

    1 means consecutive; n > 1 means n - 1 frames were lost; 0 is a duplicate. A large value
    (above 2**31) means ``current`` is older, i.e. reordered or a sender restart.
    """
    return (current - previous) % (1 << 32)


# --------------------------------------------------------------------------------------------
# Stream decoding


class StreamDecoder:
    """Turns a byte stream from the port into messages, one ``feed`` per read.

    Reads from a serial port return whatever arrived: part of a frame, several frames, or the
    tail of one frame and the head of the next. The decoder buffers bytes up to each 0x00 and
    decodes each delimited frame on its own, so a damaged frame is counted and dropped and the
    next frame starts clean. Nothing raised while decoding escapes ``feed``: a noisy line must
    not take the station's read loop down.

    Counters (monotonic, for link-health display):

    * ``frames_ok``: frames turned into messages.
    * ``frames_bad``: damaged frames (COBS, CRC, length errors, and over-long runs).
    * ``frames_unknown_type``: intact frames of a type this station does not know.
    * ``frames_rejected``: intact frames with a foreign protocol version or refused values.
    * ``bytes_received``: every byte fed.
    * ``bytes_discarded``: non-delimiter bytes that did not become a message.

    Empty frames (consecutive 0x00) are not counted: a sender may emit a 0x00 before its first
    frame to flush whatever partial frame the receiver holds.
    """

    def __init__(self, max_frame_size: int = MAX_ENCODED_SIZE) -> None:
        # The default is the largest valid frame, so a buffer that fills is already garbage.
        self.max_frame_size = max_frame_size
        self._buf = bytearray()
        self._overflowed = False
        self.frames_ok = 0
        self.frames_bad = 0
        self.frames_unknown_type = 0
        self.frames_rejected = 0
        self.bytes_received = 0
        self.bytes_discarded = 0
        #: The most recent decoding failure, for diagnostics; never raised.
        self.last_error: ProtocolError | None = None

    @property
    def buffered(self) -> int:
        """Bytes of an unfinished frame currently held (at most ``max_frame_size``)."""
        return len(self._buf)

    def counters(self) -> dict[str, int]:
        """Counter snapshot for telemetry and logs."""
        return {
            "frames_ok": self.frames_ok,
            "frames_bad": self.frames_bad,
            "frames_unknown_type": self.frames_unknown_type,
            "frames_rejected": self.frames_rejected,
            "bytes_received": self.bytes_received,
            "bytes_discarded": self.bytes_discarded,
        }

    def reset(self) -> None:
        """Drop any partial frame (e.g. after reopening the port); counters are kept."""
        self.bytes_discarded += len(self._buf)
        self._buf.clear()
        self._overflowed = False

    def feed(self, data: bytes) -> list[Message]:
        """Consume ``data`` (any length, any split) and return the messages it completed."""
        data = bytes(data)
        self.bytes_received += len(data)
        out: list[Message] = []
        start = 0
        while True:
            end = data.find(0, start)
            if end < 0:
                self._append(data[start:])
                return out
            self._append(data[start:end])
            self._finish_frame(out)
            start = end + 1

    def _append(self, chunk: bytes) -> None:
        if not chunk:
            return
        if self._overflowed:
            self.bytes_discarded += len(chunk)
        elif len(self._buf) + len(chunk) > self.max_frame_size:
            # No valid frame is this long: drop it now rather than hold it, and skip to the
            # next delimiter. The run is counted as one bad frame when that delimiter arrives.
            self.bytes_discarded += len(self._buf) + len(chunk)
            self._buf.clear()
            self._overflowed = True
        else:
            self._buf += chunk

    def _finish_frame(self, out: list[Message]) -> None:
        if self._overflowed:
            self._overflowed = False
            self.frames_bad += 1
            self.last_error = FrameError(f"more than {self.max_frame_size} bytes without a 0x00")
            return
        if not self._buf:
            return
        frame = bytes(self._buf)
        self._buf.clear()
        try:
            msg = decode_frame(frame)
        except ProtocolError as exc:
            self.last_error = exc
            self.bytes_discarded += len(frame)
            if isinstance(exc, FrameError):
                self.frames_bad += 1
            elif isinstance(exc, UnknownMessageTypeError):
                self.frames_unknown_type += 1
            else:
                self.frames_rejected += 1
        else:
            self.frames_ok += 1
            out.append(msg)
