"""Why a received frame did not become a message.

The kinds are told apart because the stream decoder counts them apart: line damage, a newer
board's unknown message, and an intact frame that is refused mean different things on the
link-health display.
"""

from __future__ import annotations

from gcs.link.protocol.constants import PROTOCOL_VERSION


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
