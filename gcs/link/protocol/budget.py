"""Line-time arithmetic: how many bytes a frame takes and how much of the line a set of rates
uses.

Exact rather than estimated, because bodies are fixed-size; the serial link uses it to refuse
a baud rate that cannot carry the telemetry.
"""

from __future__ import annotations

from collections.abc import Mapping

from gcs.link.protocol.constants import BITS_PER_BYTE, DEFAULT_BAUD
from gcs.link.protocol.enums import MessageType
from gcs.link.protocol.framing import OVERHEAD
from gcs.link.protocol.messages import MESSAGE_CLASSES, Message


def _message_class(message: type[Message] | MessageType | int) -> type[Message]:
    if isinstance(message, type):
        return message
    return MESSAGE_CLASSES[MessageType(message)]


def encoded_size(message: type[Message] | MessageType | int) -> int:
    """Bytes on the wire for one frame of this type, delimiter included.

    Exact, not an estimate: bodies are fixed-size and payloads stay under 255 bytes, where COBS
    always adds exactly one byte.
    """
    return _message_class(message)._BODY.size + OVERHEAD + 1 + 1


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
