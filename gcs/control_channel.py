"""The channel between the server process and the control process: small, bounded, non-blocking.

A Unix ``SOCK_SEQPACKET`` socket: reliable, ordered, and message-preserving, so a send either
hands over one whole message or fails at once with ``EAGAIN`` (no partial writes, no framing
to resynchronise). Messages are pickled tuples; both ends are the same program on the same
machine, started by the same user, and the socket file is private to that user (0600 in a 0700
runtime directory).

The control side never waits on it: :meth:`Channel.send` drops telemetry when the server is not
reading (a slow server costs samples, never a tick) and keeps other messages (replies, events,
alarms) in a bounded backlog that is retried after each tick.
"""

from __future__ import annotations

import os
import pickle
import socket
from collections import deque
from pathlib import Path

#: Big enough for a trajectory of the API's largest body (256 KiB of JSON) after pickling.
MAX_MESSAGE = 1 << 20
BACKLOG = 10_000
DROPPABLE = frozenset({"telemetry", "status"})


def listen(path: Path) -> socket.socket:
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    old = os.umask(0o177)
    try:
        s.bind(str(path))
    finally:
        os.umask(old)
    s.listen(2)
    s.setblocking(False)
    return s


def connect(path: Path) -> socket.socket:
    """A connected, non-blocking socket (ConnectionRefusedError / FileNotFoundError if nobody
    listens there)."""
    s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    try:
        s.connect(str(path))
    except OSError:
        s.close()
        raise
    tune(s)
    return s


def tune(s: socket.socket) -> None:
    s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 * MAX_MESSAGE)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * MAX_MESSAGE)
    s.setblocking(False)


class Closed(Exception):
    """The other end went away."""


class Channel:
    def __init__(self, sock: socket.socket):
        self.sock = sock
        self.backlog: deque[bytes] = deque()
        self.dropped = 0  # telemetry/status not sent because the other end was not reading
        self.lost = 0  # other messages given up because the backlog was full
        self.closed = False

    def send(self, *message) -> None:
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        if len(data) > MAX_MESSAGE:
            raise ValueError(f"message of {len(data)} bytes exceeds the channel's {MAX_MESSAGE}")
        if self.closed:
            return
        if self.backlog and not self.flush():
            self._keep(message[0], data)
            return
        try:
            self.sock.send(data)
        except (BlockingIOError, InterruptedError):
            self._keep(message[0], data)
        except OSError as exc:
            self._closed(exc)

    def _keep(self, kind: str, data: bytes) -> None:
        if kind in DROPPABLE:
            self.dropped += 1
            return
        if len(self.backlog) >= BACKLOG:
            self.backlog.popleft()
            self.lost += 1
        self.backlog.append(data)

    def flush(self) -> bool:
        """Send what was held back; True when nothing is left."""
        while self.backlog and not self.closed:
            try:
                self.sock.send(self.backlog[0])
            except (BlockingIOError, InterruptedError):
                return False
            except OSError as exc:
                self._closed(exc)
                return False
            self.backlog.popleft()
        return not self.backlog

    def receive(self) -> list[tuple]:
        """Every message waiting now (never blocks). Raises Closed when the other end is gone."""
        out = []
        while True:
            try:
                data = self.sock.recv(MAX_MESSAGE)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError as exc:
                self._closed(exc)
                if out:
                    return out
                raise Closed(str(exc)) from None
            if not data:
                self._closed(None)
                if out:
                    return out
                raise Closed("closed by the other end")
            out.append(pickle.loads(data))

    def _closed(self, exc) -> None:
        self.closed = True

    def close(self) -> None:
        self.closed = True
        try:
            self.sock.close()
        except OSError:
            pass
