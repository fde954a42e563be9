"""The MAVLink transport: the connection to the vehicle and the two threads that own it.

Kept apart from the vehicle session (:mod:`.session`) because the two change for different
reasons and are read with different questions: this module is bytes and sockets (pymavlink's
``udpin:``/``udpout:``/``tcp:``/serial connections, the select-and-read loop, the parser's
recovery from garbage, reconnection with backoff, the writer's queue), and knows nothing of
what a message means. It hands each parsed message up through :meth:`MavlinkTransport._handle`
and lets the layer above act once per reader pass; the layer above only queues messages. The
control loop never touches the socket: what it calls only touches memory.

* The reader thread owns the connection: it parses every datagram or byte with pymavlink's
  parser (robust parsing: garbage and truncated packets become parser errors and cost only
  themselves), sends the station's HEARTBEAT at 1 Hz, and reopens a TCP or serial connection
  that failed, with backoff.
* The writer thread sends what is queued: the newest MANUAL_CONTROL replaces one not yet
  written (only the newest matters), other messages keep their order.
"""

from __future__ import annotations

import select
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.conventions import MavConnection, MavMessage, mav, mavutil
from gcs.link.mavlink.url import MavlinkUrl
from gcs.link.reconnect import BACKOFF_S, reopen, start_threads, stop_threads

HEARTBEAT_S = 1.0

#: the pilot's input for the next MANUAL_CONTROL: (x, y, z, r, arrival time of the sample it
#: was computed from, or None)
Manual = tuple[int, int, int, int, float | None]


def plausible_header(buf: bytes | bytearray, i: int) -> bool:
    """Could the frame that starts at ``buf[i]`` be a real one, as far as its header is read?
    A known message id, a payload no longer than that message's, no unknown incompatibility
    flag (MAVLink 2: only signing). True while too little of the header has arrived to say."""
    n = len(buf) - i
    stx = buf[i]
    if stx == mav.PROTOCOL_MARKER_V2:
        if n < mav.HEADER_LEN_V2:
            return True
        length, flags = buf[i + 1], buf[i + 2]
        msgid = buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16
        if flags & ~mav.MAVLINK_IFLAG_SIGNED:
            return False
    elif stx == mav.PROTOCOL_MARKER_V1:
        if n < mav.HEADER_LEN_V1:
            return True
        length, msgid = buf[i + 1], buf[i + 5]
    else:
        return True  # not a start marker: the parser skips it as a bad prefix
    cls = mav.mavlink_map.get(msgid)
    return cls is not None and length <= cls.unpacker.size


class MavlinkLinkError(RuntimeError):
    """The connection could not be opened at start-up."""


class MavlinkTransport:
    """The connection, the reader and the writer. The layer above overrides the hooks at the
    end (what a message means, what each reader pass does, how the pilot's input is written)."""

    def __init__(self, url: MavlinkUrl, *, clock: Callable[[], float] = time.monotonic) -> None:
        self.url = url
        self.clock = clock
        self.notes: deque[tuple[str, str, str]] = deque(maxlen=200)
        self._conn: MavConnection | None = None
        self._lock = threading.Condition()
        self._out: list[MavMessage] = []
        self._manual: Manual | None = None
        self._closing = False
        self._wake = threading.Event()
        self._threads: list[threading.Thread] = []
        self.problem: str | None = "not opened"
        self.connects = 0
        self.losses = 0
        self.io_realtime = False
        self.datagrams_cut = 0  # UDP datagrams that ended inside a packet
        self.rescans = 0  # failed frames whose bytes were given back to the parser
        self.param_lists_asked = 0  # PARAM_REQUEST_LIST the writer sent (the station never asks: must stay 0)

    # --- life cycle --------------------------------------------------------------------------
    def open(self) -> None:
        try:
            self._conn = self._connect()
        except (OSError, ValueError) as exc:
            raise MavlinkLinkError(f"cannot open MAVLink connection {self.url}: {exc}") from None
        self.connects += 1
        self.problem = "waiting for the vehicle's HEARTBEAT"
        self.notes.append(("mavlink_open", "info", f"MAVLink connection {self.url} open"))
        start_threads(self, ((self._reader, "mavlink-reader"), (self._writer, "mavlink-writer")))

    def close(self) -> None:
        """The threads stopped (the writer drains what is queued first), then the connection."""
        stop_threads(self)
        conn, self._conn = self._conn, None
        if conn is not None:
            try:
                conn.close()
            except OSError:
                pass

    def _connect(self) -> MavConnection:
        u = self.url
        kw: dict[str, Any] = dict(source_system=ardusub.GCS_SYSTEM, source_component=ardusub.GCS_COMPONENT,
                  dialect="ardupilotmega", robust_parsing=True)
        if u.scheme == "serial":
            return mavutil.mavlink_connection(u.path, baud=u.baud, **kw)
        if u.scheme == "tcp":
            return mavutil.mavlink_connection(u.device, retries=0, **kw)
        return mavutil.mavlink_connection(u.device, **kw)

    # --- sending -----------------------------------------------------------------------------
    def _queue(self, msg: MavMessage) -> None:
        with self._lock:
            self._out.append(msg)
            self._lock.notify()

    def _writer(self) -> None:
        while True:
            with self._lock:
                while not (self._closing or self._out or self._manual is not None):
                    self._lock.wait()
                out, self._out = self._out, []
                manual, self._manual = self._manual, None
                closing = self._closing
            conn = self._conn
            if conn is not None:
                try:
                    if manual is not None and (msg := self._manual_message(manual)) is not None:
                        conn.mav.send(msg)
                        self._manual_written(manual)
                    for m in out:
                        if m.get_type() == "PARAM_REQUEST_LIST":
                            self.param_lists_asked += 1  # what the tests check stays 0
                        conn.mav.send(m)
                except OSError as exc:
                    self._fail(f"MAVLink write failed: {exc}")
            if closing:
                return

    # --- the reader --------------------------------------------------------------------------
    def _fail(self, why: str) -> None:
        if self.url.scheme in ("udpin", "udpout"):
            return  # a UDP socket has no connection to lose: the heartbeat timeout says it
        conn, self._conn = self._conn, None
        if conn is not None:
            self.losses += 1
            self.problem = why
            self.notes.append(("mavlink_lost", "critical", why))
            try:
                conn.close()
            except OSError:
                pass

    def _recv(self, conn: MavConnection) -> bytes:
        fd = conn.port.fileno() if hasattr(conn.port, "fileno") else conn.fd
        r, _, _ = select.select([fd], [], [], 0.01)
        if not r:
            return b""
        if self.url.scheme == "tcp":
            try:
                data: bytes = conn.port.recv(65536)
            except (BlockingIOError, InterruptedError):
                return b""
            if not data:
                raise ConnectionError("closed by the vehicle")
            return data
        chunk: bytes = conn.recv(65536) or b""
        return chunk

    def _parse(self, conn: MavConnection, data: bytes) -> list[MavMessage]:
        """The messages in ``data``, through pymavlink's parser, so that garbage costs only itself.

        * A frame that fails (bad CRC, a truncated packet completed by the next one's bytes, a
          false start marker in noise) has consumed the length its header claimed; the bytes
          after its first one are given back to the parser, so a real packet among them is
          still found (pymavlink's robust mode alone would skip them all).
        * Over UDP a datagram holds whole packets (MAVLink never splits one across datagrams),
          so what a datagram leaves unfinished is counted as an error and dropped at its end,
          instead of waiting for the next datagram's bytes."""
        p = conn.mav
        out = []
        m = p.parse_char(data)
        while True:
            if m is None:
                if p.buf_len() == 0 or plausible_header(p.buf, p.buf_index):
                    break
                # a start marker whose header no real frame has (an unknown message, a length
                # beyond the message's): skip it now rather than wait for the bytes it claims,
                # which would hold up every real frame behind it (a stream has no datagrams)
                p.buf_index += 1
                p.expected_length = mav.HEADER_LEN_V1 + 2
                self.rescans += 1
                m = p.parse_char(b"")
                continue
            if m.get_type() == "BAD_DATA" and m.reason != "Bad prefix" and len(m.data) > 1:
                p.buf = bytearray(m.data[1:]) + p.buf[p.buf_index:]
                p.buf_index, p.expected_length = 0, mav.HEADER_LEN_V1 + 2
                self.rescans += 1
            out.append(m)
            m = p.parse_char(b"")
        if self.url.scheme in ("udpin", "udpout") and p.buf_len() > 0:
            p.buf, p.buf_index, p.expected_length = bytearray(), 0, mav.HEADER_LEN_V1 + 2
            p.total_receive_errors += 1
            self.datagrams_cut += 1
        return out

    def _reader(self) -> None:
        backoff = BACKOFF_S[0]
        next_hb = 0.0
        while not self._closing:
            conn = self._conn
            if conn is None:
                conn, backoff, closing = reopen(self._wake, backoff, self._connect, (OSError, ValueError))
                if closing:
                    return
                if conn is None:
                    continue
                self._conn = conn
                self.connects += 1
                self._reconnected()
                self.notes.append(("mavlink_open", "info", f"MAVLink connection {self.url} open again"))
                continue
            try:
                data = self._recv(conn)
            except (OSError, ConnectionError, ValueError) as exc:
                self._fail(f"MAVLink connection {self.url} lost: {exc}")
                continue
            if data:
                for m in self._parse(conn, data):
                    if m.get_type() != "BAD_DATA":
                        conn.post_message(m)  # pymavlink's per-system sequence-loss count
                    self._handle(m)
            now = self.clock()
            if now >= next_hb:
                next_hb = now + HEARTBEAT_S
                self._queue(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID,
                                                          0, 0, mav.MAV_STATE_ACTIVE, 3))
            self._each_pass(now)

    # --- what the layer above supplies -------------------------------------------------------
    def _handle(self, m: MavMessage) -> None:
        """One message the parser produced (BAD_DATA included), on the reader's thread."""

    def _each_pass(self, now: float) -> None:
        """Once per pass of the reader (about every 10 ms, more often while data arrives)."""

    def _reconnected(self) -> None:
        """A lost connection is open again: whatever was known of the vehicle is stale."""

    def _manual_message(self, manual: Manual) -> MavMessage | None:
        """The MANUAL_CONTROL to write for the newest ``_manual``, or None to drop it."""
        return None

    def _manual_written(self, manual: Manual) -> None:
        """``_manual_message(manual)`` has been written."""
