"""The numeric codes the messages carry: message type ids, roles, capability and state bits,
error and acknowledgement codes.

Their values are the wire's, shared with board firmware, so they are kept together where a
renumbering would be noticed.
"""

from __future__ import annotations

import enum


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


def as_enum(cls: type[enum.IntEnum], value: int) -> int:
    """Known values become enum members (readable logs); unknown ones stay plain ints.

    Enum values may be added without a version bump, so an unknown value from newer firmware is
    carried through rather than rejected.
    """
    try:
        return cls(value)
    except ValueError:
        return value
