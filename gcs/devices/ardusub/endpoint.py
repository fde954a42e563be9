"""The virtual ArduSub in real time, behind a TCP or UDP endpoint.

The forms are the ones a MAVLink user knows from ArduPilot's SITL and BlueOS:

* ``tcp:HOST:PORT``: listen (SITL's ``tcp:127.0.0.1:5760``); the newest ground station that
  connects is served;
* ``udpout:HOST:PORT`` (or ``udp:``): send to a ground station listening there, as BlueOS sends
  to ``udpin:0.0.0.0:14550``; its answers come back to the same socket;
* ``udpin:HOST:PORT``: listen for a ground station that sends first (``--link mavlink:udpout:``);
* ``pty``: a pseudo-terminal, its path printed (``--link mavlink:serial:PATH``), as the USB serial
  port of a Pixhawk or Navigator; ``serial:PATH`` serves a real serial port.

The loop reads what arrives until the next message falls due, answers it, and advances the
vehicle to the wall clock: the vehicle's streams keep their own grid, as ArduSub's scheduler does.
"""

from __future__ import annotations

import select
import socket
import threading
import time

from gcs.devices.ardusub.vehicle import VirtualArduSub
from sim.errors import RangeError

ENDPOINT_FORMS = "tcp:HOST:PORT, udpout:HOST:PORT (udp:HOST:PORT), udpin:HOST:PORT, pty, serial:PATH"


def parse_endpoint(spec: str) -> tuple[str, str, int]:
    if spec == "pty":
        return "pty", "", 0
    scheme, _, rest = spec.partition(":")
    if scheme == "serial" and rest:
        return "serial", rest, 115200
    host, sep, port_s = rest.rpartition(":")
    scheme = "udpout" if scheme == "udp" else scheme
    if scheme not in ("tcp", "udpout", "udpin") or not sep or not host or not port_s.isdigit() \
            or not 0 <= int(port_s) <= 65535:
        raise RangeError("mavlink", spec, ENDPOINT_FORMS,
                         f"mavlink = {spec!r} is not an endpoint; allowed: {ENDPOINT_FORMS}")
    return scheme, host, int(port_s)


class TcpEndpoint:
    """Listens; serves the newest client."""

    def __init__(self, host: str, port: int):
        self.listener = socket.create_server((host, port), reuse_port=False)
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()
        self.client: socket.socket | None = None

    def read(self, timeout: float) -> bytes:
        socks = [self.listener] + ([self.client] if self.client else [])
        r, _, _ = select.select(socks, [], [], timeout)
        data = b""
        for s in r:
            if s is self.listener:
                conn, _ = self.listener.accept()
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                conn.settimeout(0.05)
                if self.client is not None:
                    self.client.close()
                self.client = conn
            else:
                try:
                    chunk = s.recv(65536)
                except (BlockingIOError, TimeoutError):
                    continue
                except OSError:
                    chunk = b""
                if not chunk:
                    s.close()
                    self.client = None
                else:
                    data += chunk
        return data

    def write(self, data: bytes) -> None:
        if data and self.client is not None:
            try:
                self.client.sendall(data)
            except OSError:
                self.client.close()
                self.client = None

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        self.listener.close()


class UdpEndpoint:
    """``udpout``: sends to a fixed peer; ``udpin``: binds and answers the last sender."""

    def __init__(self, scheme: str, host: str, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.peer: tuple[str, int] | None = None
        if scheme == "udpin":
            self.sock.bind((host, port))
        else:
            self.sock.bind(("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0))
            self.peer = (host, port)
        self.address = self.sock.getsockname()
        self.fixed = scheme == "udpout"
        self.sock.setblocking(False)

    def read(self, timeout: float) -> bytes:
        r, _, _ = select.select([self.sock], [], [], timeout)
        data = b""
        while r:
            try:
                chunk, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, ConnectionRefusedError):
                break
            if not self.fixed:
                self.peer = addr
            data += chunk
        return data

    def write(self, data: bytes) -> None:
        if data and self.peer is not None:
            try:
                self.sock.sendto(data, self.peer)
            except OSError:  # nobody listening yet (ECONNREFUSED): the next datagram tries again
                pass

    def close(self) -> None:
        self.sock.close()


class SerialEndpoint:
    """A pseudo-terminal or a serial port, through the virtual board's transports."""

    def __init__(self, transport):
        self.transport = transport
        self.address = ("serial", transport.path)

    def read(self, timeout: float) -> bytes:
        return self.transport.read(timeout)

    def write(self, data: bytes) -> None:
        if data:
            self.transport.write(data)

    def close(self) -> None:
        self.transport.close()


def open_endpoint(spec: str):
    from gcs.devices.board.transports import PtyTransport, SerialTransport

    scheme, host, port = parse_endpoint(spec)
    if scheme == "pty":
        return SerialEndpoint(PtyTransport.open())
    if scheme == "serial":
        return SerialEndpoint(SerialTransport(host, port))
    return TcpEndpoint(host, port) if scheme == "tcp" else UdpEndpoint(scheme, host, port)


#: a wake-up this late (s) is logged: the vehicle's messages left late, whatever the station does
LATE_WAKEUP_S = 0.02


def serve(endpoint, vv: VirtualArduSub, stop: threading.Event, *, inject=None, log=None) -> None:
    """Run ``vv`` in real time until ``stop`` is set. ``inject()`` may return raw bytes to write
    as well (the tests' garbage). The vehicle's own lateness (how long after a message fell due
    the process woke to send it) goes to ``vv.late``, and each wake-up later than LATE_WAKEUP_S
    to ``log``: a station that saw a gap in the vehicle's stream can then tell whether the
    vehicle sent late or the transport and the station's side held it back."""
    t0 = time.monotonic() - vv.t
    while not stop.is_set():
        due = vv.next_due()
        pending = vv.t < due <= vv.t + 0.01  # a message falls due within this wait
        nxt = min(vv.t + 0.01, max(due, vv.t))
        data = endpoint.read(max(0.0, t0 + nxt - time.monotonic()))
        if data:
            endpoint.write(vv.receive(data))
        now = time.monotonic() - t0
        if pending:
            late = now - nxt
            vv.late_max_s = max(vv.late_max_s, late)
            if late > LATE_WAKEUP_S:
                vv.late.append((round(nxt, 3), round(late, 4)))
                if log is not None:
                    log(f"woke {1e3 * late:.0f} ms after a message fell due (vehicle time {nxt:.3f} s)")
        if now - vv.t > 1.0:  # the process was suspended: carry on from here
            t0 += now - vv.t
            now = vv.t
        endpoint.write(vv.advance(now))
        if inject is not None:
            endpoint.write(inject())


class EndpointThread:
    """The virtual vehicle serving in a thread of this process (tests, the benchmark)."""

    def __init__(self, vv: VirtualArduSub, spec: str):
        self.vv = vv
        self.endpoint = open_endpoint(spec)
        self.stop_event = threading.Event()
        self.garbage: list[bytes] = []
        self._lock = threading.Lock()
        self.thread = threading.Thread(target=serve, args=(self.endpoint, vv, self.stop_event),
                                       kwargs={"inject": self._inject}, name="virtual-ardusub", daemon=True)
        self.thread.start()

    @property
    def port(self) -> int:
        return self.endpoint.address[1]

    def inject(self, data: bytes) -> None:
        with self._lock:
            self.garbage.append(data)

    def _inject(self) -> bytes:
        with self._lock:
            data, self.garbage = b"".join(self.garbage), []
        return data

    def stop(self) -> None:
        self.stop_event.set()
        self.thread.join(timeout=2.0)
        self.endpoint.close()
