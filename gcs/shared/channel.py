"""The channel between the server process and the control process: small, bounded, non-blocking.

A Unix ``SOCK_SEQPACKET`` socket: reliable, ordered, and message-preserving, so a send either
hands over one whole message or fails at once with ``EAGAIN`` (no partial writes, no framing
to resynchronise). Messages are pickled tuples, and unpickling runs code: so nothing is read from
a socket before two checks. The folder holding the socket must be a real directory (not a link)
owned by this user with no access for anyone else (:func:`private_dir`): in a shared temporary
directory another user could otherwise create it first and listen there. And the peer's
credentials, from the kernel (``SO_PEERCRED``), must be this user's (:func:`check_peer`), on both
ends: a server never unpickles a hello from a process of another user, and the control process
never takes commands from one.

The control side never waits on it: :meth:`Channel.send` drops telemetry when the server is not
reading (a slow server costs samples, never a tick) and keeps other messages (replies, events,
alarms) in a bounded backlog that is retried after each tick.
"""

from __future__ import annotations

import os
import pickle
import socket
import stat
import struct
from collections import deque
from pathlib import Path
from typing import Any

#: Big enough for a trajectory of the API's largest body (256 KiB of JSON) after pickling.
MAX_MESSAGE = 1 << 20
BACKLOG = 10_000
DROPPABLE = frozenset({"telemetry", "status"})


class Untrusted(RuntimeError):
    """The socket's folder or the process at the other end is not this user's own."""


def private_dir(folder: Path) -> Path:
    """Create ``folder`` (mode 0700) if it is not there, then check it, without following a link:
    a directory, owned by this user, no permission for group or others. Untrusted otherwise,
    naming what is wrong and what is required."""
    try:
        folder.mkdir(parents=True, mode=0o700)
    except FileExistsError:
        pass
    st = os.lstat(folder)
    uid = os.getuid()
    if stat.S_ISLNK(st.st_mode):
        raise Untrusted(f"control socket folder {folder} is a symbolic link; required: a directory of its own "
                        "(remove it, or give --control-socket a path in a folder only you can write)")
    if not stat.S_ISDIR(st.st_mode):
        raise Untrusted(f"control socket folder {folder} is not a directory")
    if st.st_uid != uid:
        raise Untrusted(f"control socket folder {folder} is owned by uid {st.st_uid}, not by this user "
                        f"(uid {uid}): another user may have created it to listen there; remove it or "
                        "give --control-socket a path in a folder only you can write")
    if st.st_mode & 0o077:
        raise Untrusted(f"control socket folder {folder} has mode {stat.S_IMODE(st.st_mode):04o}; required: "
                        "0700 (no access for group or others)")
    return folder


def peer_uid(sock: socket.socket) -> int:
    """The user id of the process at the other end of a Unix socket, as the kernel says."""
    creds = sock.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i"))
    uid: int = struct.unpack("3i", creds)[1]
    return uid


def check_peer(sock: socket.socket) -> None:
    """Untrusted unless the peer runs as this user (root's peer may be root only)."""
    uid = peer_uid(sock)
    if uid != os.getuid():
        raise Untrusted(f"the process at the other end of the control socket runs as uid {uid}, not as this "
                        f"user (uid {os.getuid()}): nothing from it is read")


def listen(path: Path) -> socket.socket:
    private_dir(path.parent)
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
    private_dir(path.parent)
    s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    try:
        s.connect(str(path))
        check_peer(s)
    except (OSError, Untrusted):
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

    def send(self, *message: Any) -> None:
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

    def receive(self) -> list[tuple[Any, ...]]:
        """Every message waiting now (never blocks). Raises Closed when the other end is gone."""
        out: list[tuple[Any, ...]] = []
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

    def _closed(self, exc: OSError | None) -> None:
        self.closed = True

    def close(self) -> None:
        self.closed = True
        try:
            self.sock.close()
        except OSError:
            pass
