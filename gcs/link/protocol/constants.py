"""The numbers both ends of the link must agree on: version, line rate, sizes and periods.

They live apart from the messages and the framing because the station's serial link, the
virtual board and the size arithmetic all read them, and a board author looks for them in one
place (docs/protocol.md states the same values).
"""

from __future__ import annotations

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

#: Heartbeat period of both ends (5 Hz), also while nothing else is sent.
HEARTBEAT_S = 0.2

#: The board's Status period (2 Hz); it also sends Status at once on any change.
STATUS_S = 0.5
