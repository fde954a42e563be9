"""The stream decoder: bytes as a serial port returns them in, messages out.

A port read returns whatever arrived, so this is where frames are cut at their 0x00
delimiters, damaged ones are counted and dropped, and nothing raised while decoding reaches the
read loop of the station or of the virtual board.
"""

from __future__ import annotations

from gcs.link.protocol.constants import MAX_ENCODED_SIZE
from gcs.link.protocol.errors import FrameError, ProtocolError, UnknownMessageTypeError
from gcs.link.protocol.framing import decode_frame
from gcs.link.protocol.messages import Message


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
