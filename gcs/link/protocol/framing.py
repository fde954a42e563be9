"""One frame on the wire: header, body, CRC, COBS and the 0x00 delimiter, both ways.

:func:`encode_frame` is the only place a frame is put together, for the station's serial link
and for the virtual vehicle board alike (which passes ``version`` to play a board of another
protocol version), so the two ends cannot drift apart in how they frame.
"""

from __future__ import annotations

import binascii
import struct

from cobs import cobs

from gcs.link.protocol.constants import MAX_ENCODED_SIZE, MAX_PAYLOAD_SIZE, PROTOCOL_VERSION
from gcs.link.protocol.enums import MessageType
from gcs.link.protocol.errors import CrcError, FrameError, UnknownMessageTypeError, VersionMismatchError
from gcs.link.protocol.messages import MESSAGE_CLASSES, Message

HEADER = struct.Struct("<BB")  # message type, protocol version
CRC = struct.Struct("<H")
OVERHEAD = HEADER.size + CRC.size  # payload bytes that are not body

# Checked at import so a layout change that breaks the size bound cannot ship unnoticed.
assert all(c._BODY.size + OVERHEAD <= MAX_PAYLOAD_SIZE for c in MESSAGE_CLASSES.values())


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(msg: Message, *, version: int = PROTOCOL_VERSION) -> bytes:
    """The bytes to write to the port: COBS(type, version, body, CRC) followed by 0x00.

    ``version`` is the header's protocol version; only a test double of another protocol
    version (``gcs device --protocol-version``) passes anything but this station's.
    Raises ValueError (naming the field) if the message holds values that may not be sent.
    """
    payload = HEADER.pack(msg.TYPE, version) + msg.encode()
    payload += CRC.pack(crc16(payload))
    encoded: bytes = cobs.encode(payload)  # cobs has no types
    return encoded + b"\x00"


def decode_frame(frame: bytes) -> Message:
    """Decode one COBS-encoded frame given without its 0x00 delimiter.

    Checks run in the order damage is most likely: COBS, length, CRC, then version and type
    (only meaningful once the CRC proves the bytes are the sender's), then body length and
    field values.
    Raises a :class:`~gcs.link.protocol.errors.ProtocolError` subclass describing the first
    failure.
    """
    if len(frame) > MAX_ENCODED_SIZE:
        raise FrameError(f"frame is {len(frame)} bytes, longer than {MAX_ENCODED_SIZE}")
    try:
        payload = cobs.decode(bytes(frame))
    except cobs.DecodeError as exc:
        raise FrameError(f"bad COBS encoding: {exc}") from None
    if len(payload) < OVERHEAD:
        raise FrameError(f"payload is {len(payload)} bytes, shorter than {OVERHEAD}")
    (sent_crc,) = CRC.unpack_from(payload, len(payload) - CRC.size)
    got_crc = crc16(payload[: -CRC.size])
    if sent_crc != got_crc:
        raise CrcError(f"CRC mismatch: frame says 0x{sent_crc:04X}, computed 0x{got_crc:04X}")
    type_id, version = HEADER.unpack_from(payload)
    # Hello's layout is the same in every version, so it is read whatever the version byte.
    if type_id != MessageType.HELLO and version != PROTOCOL_VERSION:
        raise VersionMismatchError(type_id, version)
    try:
        cls = MESSAGE_CLASSES[MessageType(type_id)]
    except ValueError:
        raise UnknownMessageTypeError(type_id) from None
    return cls.decode(payload[HEADER.size : -CRC.size])
