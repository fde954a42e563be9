"""A small MAVLink router over UDP: a stand-in for mavlink-router, the router BlueOS runs.

It follows mavlink-router's forwarding rule, routing by the system ids each endpoint has been
seen sending from; it is written for the tests and is not a copy of mavlink-router:

* every endpoint remembers the (system, component) pairs of the messages it received;
* a message with no target, or target system 0, goes to every *other* endpoint;
* a message targeted at system S (component C) goes only to the other endpoints that have been
  seen sending from S (and, when C is not 0, from S/C); when no endpoint has, it is dropped
  (counted in :attr:`Router.unroutable`);
* the target is read from the message's ``target_system``/``target_component`` fields;
  MANUAL_CONTROL names its target system ``target``, which counts as a target system too
  (mavlink-router reads the target's offset from the message's CRC-extra metadata);
* a message is never sent back to the endpoint it came from;
* the bytes forwarded are the message's own (``get_msgbuf()``): sequence numbers, source ids
  and signatures stay as the sender wrote them. What does not parse is not forwarded.

Endpoints, as mavlink-router's UDP endpoints:

* ``udpin:HOST:PORT`` (mavlink-router's ``Mode = Server``): binds HOST:PORT (port 0: the
  kernel's choice) and answers the last address it received from; before anyone has sent,
  what would go there is dropped;
* ``udpout:HOST:PORT`` (``Mode = Normal``): sends to HOST:PORT from an ephemeral port; what
  comes back to that port is read as well.

``python -m gcs.devices.ardusub.router udpin:127.0.0.1:0 udpout:127.0.0.1:14550`` prints the bound
address of each endpoint (``udpin:127.0.0.1:PORT``), one a line in the order given, serves until
SIGINT or SIGTERM, then prints one JSON line of per-endpoint counts. As a process it asks for
SCHED_FIFO at :data:`ROUTER_PRIORITY` where allowed, as ``gcs device`` does: the router on a
vehicle's companion computer does not share the topside's CPU.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import sys
import threading
from dataclasses import dataclass, field

from gcs.link.mavlink.conventions import mav


def parse_spec(spec: str) -> tuple[str, str, int]:
    scheme, _, rest = spec.partition(":")
    host, sep, port_s = rest.rpartition(":")
    if scheme not in ("udpin", "udpout") or not sep or not host or not port_s.isdigit() \
            or not 0 <= int(port_s) <= 65535:
        raise ValueError(f"endpoint {spec!r} is not udpin:HOST:PORT or udpout:HOST:PORT")
    return scheme, host, int(port_s)


def targets(m) -> tuple[int, int]:
    """(target system, target component) of a message; 0 where it has none (broadcast)."""
    names = m.get_fieldnames()
    if "target_system" in names:
        system = m.target_system
    elif "target" in names:  # MANUAL_CONTROL
        system = m.target
    else:
        system = 0
    return system, (m.target_component if "target_component" in names else 0)


@dataclass
class Endpoint:
    spec: str
    scheme: str
    sock: socket.socket
    peer: tuple[str, int] | None
    parser: object
    #: (system, component) pairs seen sending on this endpoint
    seen: set[tuple[int, int]] = field(default_factory=set)
    received: int = 0  # messages in
    sent: int = 0  # messages out
    received_by_type: dict[str, int] = field(default_factory=dict)
    sent_by_type: dict[str, int] = field(default_factory=dict)
    #: what was sent to this endpoint by source: {"255/240": {"MANUAL_CONTROL": 32, ...}}
    sent_by_source: dict[str, dict[str, int]] = field(default_factory=dict)
    bad: int = 0  # BAD_DATA from pymavlink's parser
    local: tuple[str, int] = ("", 0)  # the address bound (kept: it outlives the socket)

    def __post_init__(self):
        self.local = self.sock.getsockname()[:2]

    @property
    def address(self) -> str:
        return f"{self.scheme}:{self.local[0]}:{self.local[1]}"

    @property
    def systems(self) -> set[int]:
        return {s for s, _ in self.seen}

    def accepts(self, system: int, component: int) -> bool:
        """mavlink-router's rule for a message targeted at system/component."""
        if system == 0:
            return True
        if system not in self.systems:
            return False
        return component == 0 or (system, component) in self.seen

    def counts(self) -> dict:
        return {"endpoint": self.address, "peer": f"{self.peer[0]}:{self.peer[1]}" if self.peer else None,
                "systems": sorted(f"{s}/{c}" for s, c in self.seen), "received": self.received,
                "sent": self.sent, "received_by_type": dict(self.received_by_type),
                "sent_by_type": dict(self.sent_by_type),
                "sent_by_source": {k: dict(v) for k, v in self.sent_by_source.items()}, "bad": self.bad}


def open_endpoint(spec: str) -> Endpoint:
    scheme, host, port = parse_spec(spec)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if scheme == "udpin":
        sock.bind((host, port))
        peer = None
    else:
        sock.bind(("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0))
        peer = (host, port)
    sock.setblocking(False)
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    return Endpoint(spec, scheme, sock, peer, parser)


class Router:
    """The router in a thread: ``Router(["udpin:127.0.0.1:0", ...]).start()``, ``.stop()``."""

    def __init__(self, endpoints: list[str]):
        if len(endpoints) < 2:
            raise ValueError("a router needs at least two endpoints")
        self.endpoints: list[Endpoint] = []
        try:
            for spec in endpoints:
                self.endpoints.append(open_endpoint(spec))
        except BaseException:
            self._close()
            raise
        self.unroutable = 0  # targeted at a system no endpoint has been seen sending from
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    @property
    def ports(self) -> list[int]:
        """The local port of each endpoint, in the order given (a udpin's is the one it listens on)."""
        return [e.local[1] for e in self.endpoints]

    @property
    def addresses(self) -> list[str]:
        return [e.address for e in self.endpoints]

    def start(self, priority: int | None = None) -> Router:
        """Serve in a thread; ``priority``: ask SCHED_FIFO at it first (a router on a companion
        computer has a CPU of its own; here it must not queue behind the station's work)."""
        def run():
            if priority is not None:
                try:
                    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
                except (OSError, AttributeError):
                    pass
            self.serve()

        self._thread = threading.Thread(target=run, name="mavlink-router", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._close()

    def _close(self) -> None:
        for e in self.endpoints:
            e.sock.close()

    def counts(self) -> list[dict]:
        with self._lock:
            return [e.counts() for e in self.endpoints]

    def serve(self) -> None:
        socks = {e.sock: e for e in self.endpoints}
        while not self._stop.is_set():
            r, _, _ = select.select(list(socks), [], [], 0.05)
            for s in r:
                self._read(socks[s])

    def _read(self, src: Endpoint) -> None:
        while True:
            try:
                data, addr = src.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ECONNREFUSED from an earlier send to a udpout peer not listening
                continue
            if src.scheme == "udpin":
                src.peer = addr
            for m in src.parser.parse_buffer(data) or ():
                with self._lock:
                    self._route(src, m)

    def _route(self, src: Endpoint, m) -> None:
        kind = m.get_type()
        if kind == "BAD_DATA":
            src.bad += 1
            return
        src.received += 1
        src.received_by_type[kind] = src.received_by_type.get(kind, 0) + 1
        src.seen.add((m.get_srcSystem(), m.get_srcComponent()))
        source = f"{m.get_srcSystem()}/{m.get_srcComponent()}"
        system, component = targets(m)
        buf = bytes(m.get_msgbuf())
        routed = False
        for dst in self.endpoints:
            if dst is src or not dst.accepts(system, component):
                continue
            routed = True
            if dst.peer is None:
                continue
            try:
                dst.sock.sendto(buf, dst.peer)
            except OSError:  # nobody listening there (yet)
                continue
            dst.sent += 1
            dst.sent_by_type[kind] = dst.sent_by_type.get(kind, 0) + 1
            by = dst.sent_by_source.setdefault(source, {})
            by[kind] = by.get(kind, 0) + 1
        if system != 0 and not routed:
            self.unroutable += 1


#: the router process's real-time priority: the virtual vehicle's, below the station's loop
ROUTER_PRIORITY = 5


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 2 or any(a in ("-h", "--help") for a in argv):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        router = Router(argv)
    except (ValueError, OSError) as exc:
        print(f"router: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    for a in router.addresses:
        print(a, flush=True)
    router.start(priority=ROUTER_PRIORITY)
    while not stop.wait(0.2):
        pass
    router.stop()
    print(json.dumps({"endpoints": router.counts(), "unroutable": router.unroutable}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
