"""The typed messages of the wire protocol, one frozen dataclass per message type.

Each class knows its own fixed-size body: ``encode()`` checks every field and packs the body,
``decode()`` unpacks one and refuses values a sender should not have sent. The header, CRC and
COBS framing around the body are :mod:`gcs.link.protocol.framing`'s. Field order in each class
is the wire order.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

from gcs.link.protocol.constants import HELLO_NAME_MAX_BYTES, PROTOCOL_VERSION
from gcs.link.protocol.enums import AckResult, Capability, ErrorCode, MessageType, Role, StateFlag, as_enum
from gcs.link.protocol.fields import build_received, check_f32, check_f64, check_uint, to_float, unpack_body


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
        version = check_uint(o, "protocol_version", self.protocol_version, 8)
        role = check_uint(o, "role", self.role, 8)
        caps = check_uint(o, "capabilities", self.capabilities, 32)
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
        version, role, caps, raw = unpack_body(cls, cls._BODY, body)

        def build() -> Hello:
            name = raw.split(b"\0", 1)[0].decode("utf-8")
            return cls(
                protocol_version=version,
                role=as_enum(Role, role),
                capabilities=Capability(caps),
                name=name,
            )

        return build_received(build)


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
        seq = check_uint(o, "seq", self.seq, 32)
        t = check_f64(o, "time_s", self.time_s)
        floats = [check_f32(o, n, getattr(self, n), allow_nan=True) for n in self._FLOATS]
        flags = self._LEAK_BIT if self.leak else 0
        return self._BODY.pack(seq, t, *floats, flags)

    @classmethod
    def decode(cls, body: bytes) -> SensorSample:
        seq, t, *rest = unpack_body(cls, cls._BODY, body)
        *floats, flags = rest

        def build() -> SensorSample:
            o = "SensorSample"
            values = {
                n: check_f32(o, n, v, allow_nan=True)
                for n, v in zip(cls._FLOATS, floats, strict=True)
            }
            return cls(
                seq=seq,
                time_s=check_f64(o, "time_s", t),
                leak=bool(flags & cls._LEAK_BIT),  # other bits reserved: ignored
                **values,
            )

        return build_received(build)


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
        seq = check_uint(o, "seq", self.seq, 32)
        if len(self.commands) != self.COUNT:
            raise ValueError(f"{o}.commands has {len(self.commands)} values, expected {self.COUNT}")
        out = []
        for i, value in enumerate(self.commands):
            v = to_float(o, f"commands[{i}]", value)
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
        seq, *values = unpack_body(cls, cls._BODY, body)

        def build() -> ThrusterCommand:
            msg = cls(seq=seq, commands=tuple(values))
            msg._checked()
            return msg

        return build_received(build)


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
            check_uint(o, "seq", self.seq, 32), check_f64(o, "time_s", self.time_s)
        )

    @classmethod
    def decode(cls, body: bytes) -> Heartbeat:
        seq, t = unpack_body(cls, cls._BODY, body)
        return build_received(lambda: cls(seq=seq, time_s=check_f64("Heartbeat", "time_s", t)))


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
            check_uint(o, "seq", self.seq, 32),
            check_uint(o, "state", self.state, 16),
            check_uint(o, "error_code", self.error_code, 16),
        )

    @classmethod
    def decode(cls, body: bytes) -> Status:
        seq, state, error = unpack_body(cls, cls._BODY, body)
        return cls(seq=seq, state=StateFlag(state), error_code=as_enum(ErrorCode, error))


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
            check_uint(o, "acked_type", self.acked_type, 8),
            check_uint(o, "acked_seq", self.acked_seq, 32),
            check_uint(o, "result", self.result, 8),
        )

    @classmethod
    def decode(cls, body: bytes) -> Ack:
        acked_type, acked_seq, result = unpack_body(cls, cls._BODY, body)
        return cls(
            acked_type=as_enum(MessageType, acked_type),
            acked_seq=acked_seq,
            result=as_enum(AckResult, result),
        )


Message = Hello | SensorSample | ThrusterCommand | Heartbeat | Status | Ack

MESSAGE_CLASSES: Mapping[MessageType, type[Message]] = {
    cls.TYPE: cls for cls in (Hello, SensorSample, ThrusterCommand, Heartbeat, Status, Ack)
}


def seq_delta(previous: int, current: int) -> int:
    """Messages advanced from ``previous`` to ``current``, modulo the uint32 wrap.

    1 means consecutive; n > 1 means n - 1 frames were lost; 0 is a duplicate. A large value
    (above 2**31) means ``current`` is older, i.e. reordered or a sender restart.
    """
    return (current - previous) % (1 << 32)
