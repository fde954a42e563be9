"""HTTP connections that cannot hold the server: header and body deadlines, a cap per address.

uvicorn's h11 protocol has a keep-alive timeout between requests but none while a request is
being read: a client sending its headers one byte a second keeps its socket (and a slot of the
server) forever, and nothing bounds how many sockets one address opens. :func:`protocol` builds
a subclass of uvicorn's ``H11Protocol`` that

* closes a connection whose request headers are not complete ``header_timeout_s`` after it
  opened (or after its previous response), answering 408;
* closes a connection whose request body is not complete ``body_timeout_s`` after its headers;
* refuses (closes at once) a connection from an address that already has
  ``max_per_address`` open, websockets included (a websocket leaves this protocol on upgrade,
  so open connections are counted by their transports, not by this object's life).

Each refusal is logged once with the address. The deadlines are timers on the event loop: no
thread, no polling, nothing on the control loop's path.
"""

from __future__ import annotations

import logging

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

log = logging.getLogger(__name__)

HEADER_TIMEOUT_S = 10.0
BODY_TIMEOUT_S = 30.0
MAX_PER_ADDRESS = 128

_BODY_408 = b'{"detail": "the request was not sent in time; closing"}'
_TIMEOUT_408 = (b"HTTP/1.1 408 Request Timeout\r\ncontent-type: application/json\r\n"
                b"connection: close\r\ncontent-length: %d\r\n\r\n" % len(_BODY_408)) + _BODY_408


def protocol(header_timeout_s: float = HEADER_TIMEOUT_S, body_timeout_s: float = BODY_TIMEOUT_S,
             max_per_address: int = MAX_PER_ADDRESS) -> type[H11Protocol]:
    """An ``H11Protocol`` class with these limits (give it to uvicorn as ``http=``)."""
    open_by_address: dict[str, set] = {}

    class GuardedH11Protocol(H11Protocol):
        _deadline = None

        def connection_made(self, transport) -> None:
            super().connection_made(transport)
            addr = self.client[0] if self.client else "unknown"
            live = open_by_address.setdefault(addr, set())
            for t in [t for t in live if t.is_closing()]:
                live.discard(t)
            if len(live) >= max_per_address:
                log.warning("refused a connection from %s: %d already open (at most %d per address)",
                            addr, len(live), max_per_address)
                transport.close()
                return
            live.add(transport)
            self._arm(header_timeout_s, "headers")

        def connection_lost(self, exc) -> None:
            self._disarm()
            addr = self.client[0] if self.client else "unknown"
            live = open_by_address.get(addr)
            if live is not None:
                live.discard(self.transport)
                if not live:
                    open_by_address.pop(addr, None)
            super().connection_lost(exc)

        def handle_events(self) -> None:
            super().handle_events()
            if self.transport.is_closing() or self.transport.get_protocol() is not self:
                self._disarm()  # closed, or upgraded to a websocket (its pings take over)
                return
            state = self.conn.their_state
            if state is h11.SEND_BODY and self._deadline_for != "body":
                self._arm(body_timeout_s, "body")
            elif state is h11.DONE or state is h11.MUST_CLOSE:
                self._disarm()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing() and self.conn.their_state is h11.IDLE:
                self._arm(header_timeout_s, "headers")

        # --- deadlines ---------------------------------------------------------------------
        _deadline_for = None

        def _arm(self, after_s: float, what: str) -> None:
            self._disarm()
            self._deadline_for = what
            self._deadline = self.loop.call_later(after_s, self._expired, what, after_s)

        def _disarm(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
            self._deadline = None
            self._deadline_for = None

        def _expired(self, what: str, after_s: float) -> None:
            self._deadline = None
            if self.transport.is_closing() or self.transport.get_protocol() is not self:
                return
            addr = self.client[0] if self.client else "unknown"
            log.warning("closed a connection from %s: request %s not complete within %g s", addr, what, after_s)
            if self.cycle is None or not self.cycle.response_started:
                self.transport.write(_TIMEOUT_408)
            if self.cycle is not None:
                self.cycle.disconnected = True
                self.cycle.message_event.set()
            self.transport.close()

    return GuardedH11Protocol
