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

The package is split by job: :mod:`~.constants` (version, line rate, sizes, periods),
:mod:`~.enums` (the numeric codes), :mod:`~.messages` (the typed messages and their bodies),
:mod:`~.framing` (header, CRC, COBS), :mod:`~.decoding` (the stream decoder),
:mod:`~.budget` (line-time arithmetic) and :mod:`~.errors`. Everything public is re-exported
here, so ``from gcs.link import protocol as proto; proto.SensorSample`` is the way to use it.
"""

from gcs.link.protocol.budget import encoded_size, link_load, transmit_time_s
from gcs.link.protocol.constants import (
    BITS_PER_BYTE,
    DEFAULT_BAUD,
    HEARTBEAT_S,
    HELLO_NAME_MAX_BYTES,
    MAX_ENCODED_SIZE,
    MAX_PAYLOAD_SIZE,
    PROTOCOL_VERSION,
    STATUS_S,
)
from gcs.link.protocol.decoding import StreamDecoder
from gcs.link.protocol.enums import AckResult, Capability, ErrorCode, MessageType, Role, StateFlag
from gcs.link.protocol.errors import (
    CrcError,
    FieldValueError,
    FrameError,
    ProtocolError,
    UnknownMessageTypeError,
    VersionMismatchError,
)
from gcs.link.protocol.framing import crc16, decode_frame, encode_frame
from gcs.link.protocol.messages import (
    MESSAGE_CLASSES,
    Ack,
    Heartbeat,
    Hello,
    Message,
    SensorSample,
    Status,
    ThrusterCommand,
    seq_delta,
)

__all__ = [
    "PROTOCOL_VERSION",
    "DEFAULT_BAUD",
    "BITS_PER_BYTE",
    "MAX_PAYLOAD_SIZE",
    "MAX_ENCODED_SIZE",
    "HELLO_NAME_MAX_BYTES",
    "HEARTBEAT_S",
    "STATUS_S",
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
