"""The Foxglove port (``--foxglove-port``, 8765 by default): the station's rules in front of the
Foxglove SDK's server, which has none of its own.

Foxglove's WebSocket protocol carries no credential, but its clients open the URL they are
given, query included, so the token travels as it does for the dashboard:
``ws://HOST:8765/?token=<pilot or observer token>`` (or ``Authorization: Bearer``). Here, before
the WebSocket handshake completes:

* no token or a wrong one is answered 401 (a wrong one counts towards the station's lockout of
  the address, :class:`gcs.server.auth.LoginThrottle`, shared with the dashboard and REST), a
  locked-out address 429;
* the subprotocol is ``foxglove.sdk.v1`` (the SDK's) or ``foxglove.websocket.v1`` (the older
  name of the same messages, which Foxglove's client library offers).

After it, every message is relayed as it is to a connection of its own on the SDK's loopback
port, except a client's ``setParameters``, which is handled here: an observer is refused (a
``status`` error naming why), a pilot's values become the commands REST would send
(:mod:`gcs.server.foxglove.parameters`), under the control lease like any pilot command (the
Foxglove client takes a free lease and holds it until it disconnects; a lease held by another
pilot refuses it with the holder named). The answer is the protocol's own: ``parameterValues``
for a request with an ``id``, a ``status`` error otherwise.

What this cannot protect: the connection is plain ``ws://`` (the token and the data cross the
network in clear, as the HTTP port's do without a TLS proxy), and the SDK's own port is on the
loopback address without a token (as viser's is), so a local user of the computer can read the
data there; it refuses parameter sets.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
from http import HTTPStatus
from urllib.parse import parse_qs, urlsplit

from websockets.asyncio.client import connect
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed

from gcs.server.auth import LeaseConflict, Role
from gcs.server.foxglove import parameters
from gcs.shared.errors import Refusal
from sim.errors import RangeError

log = logging.getLogger(__name__)

#: What clients may offer: the SDK's own, and the protocol's first name, which Foxglove's
#: ws-protocol client library (0.8) still offers. The SDK (0.30) accepts only the first and
#: its messages are those of the second, so either is relayed to it as the first.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
UPSTREAM_SUBPROTOCOL = "foxglove.sdk.v1"
#: Foxglove's status levels.
STATUS_ERROR = 2
#: The SDK's messages can be large (a scene update, a backlog of them); the station's own limit
#: on what a client sends stays small.
MAX_CLIENT_MESSAGE_BYTES = 1 << 20


class FoxgloveFront:
    def __init__(self, station, bridge, host: str, port: int) -> None:
        self.station, self.bridge = station, bridge
        self.host, self.port = host, port
        self.server: Server | None = None
        self._ids = itertools.count(1)
        self.roles: dict[ServerConnection, Role] = {}

    async def start(self) -> int:
        """Listen (OSError when the port is taken); returns the port listened on."""
        self.server = await serve(self._relay, self.host, self.port, process_request=self._admit,
                                  subprotocols=list(SUBPROTOCOLS), max_size=MAX_CLIENT_MESSAGE_BYTES,
                                  ping_interval=20, ping_timeout=20, compression=None)
        self.port = self.server.sockets[0].getsockname()[1]
        return self.port

    async def stop(self) -> None:
        if self.server is not None:
            self.server.close()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.server.wait_closed(), 2.0)
            self.server = None

    # --- before the handshake ------------------------------------------------------------------
    def _admit(self, conn: ServerConnection, request):
        who = conn.remote_address[0] if conn.remote_address else "?"
        throttle = self.station.throttle
        wait = throttle.retry_after(who)
        if wait > 0:
            return conn.respond(HTTPStatus.TOO_MANY_REQUESTS, f"too many wrong tokens from {who}: "
                                                              f"try again in {wait:.0f} s\n")
        token = None
        auth = request.headers.get("Authorization", "")
        if auth.lower().startswith("bearer "):
            token = auth[7:].strip()
        else:
            given = parse_qs(urlsplit(request.path).query).get("token")
            token = given[0] if given else None
        role = self.station.tokens.role_of(token)
        if role is None:
            if token:
                throttle.failed(who)
            return conn.respond(HTTPStatus.UNAUTHORIZED, "the Foxglove port needs the station's token: "
                                                         "ws://HOST:PORT/?token=<pilot or observer token>\n")
        self.roles[conn] = role
        return None

    # --- after it ------------------------------------------------------------------------------
    async def _relay(self, ws: ServerConnection) -> None:
        role = self.roles.pop(ws, None)
        if role is None or ws.subprotocol is None or self.bridge.port is None:
            await ws.close(1008, "no Foxglove subprotocol offered" if ws.subprotocol is None else "not admitted")
            return
        who = ws.remote_address[0] if ws.remote_address else "?"
        client_id = f"foxglove-{next(self._ids)}"
        name = f"Foxglove ({who})"
        try:
            async with connect(f"ws://127.0.0.1:{self.bridge.port}/", subprotocols=[UPSTREAM_SUBPROTOCOL],
                               max_size=None, open_timeout=5, ping_interval=None, compression=None) as up:
                down_task = asyncio.create_task(self._down(up, ws))
                up_task = asyncio.create_task(self._up(ws, up, role, client_id, name))
                done, pending = await asyncio.wait({down_task, up_task}, return_when=asyncio.FIRST_COMPLETED)
                for t in pending:
                    t.cancel()
                for t in pending:
                    with contextlib.suppress(asyncio.CancelledError, ConnectionClosed):
                        await t
                for t in done:  # a side that closed without a close frame: the relay ends too
                    with contextlib.suppress(ConnectionClosed):
                        t.result()
        except (OSError, TimeoutError, ConnectionClosed) as exc:
            log.warning("Foxglove client %s: the bridge did not answer (%s)", who, exc)
        finally:
            self.station.lease.release(client_id)

    @staticmethod
    async def _down(up, ws: ServerConnection) -> None:
        async for message in up:
            await ws.send(message)

    async def _up(self, ws: ServerConnection, up, role: Role, client_id: str, name: str) -> None:
        async for message in ws:
            if isinstance(message, str):
                try:
                    d = json.loads(message)
                except ValueError:
                    d = None
                if isinstance(d, dict) and d.get("op") == "setParameters":
                    await self._set(ws, d, role, client_id, name)
                    continue
            elif role is not Role.PILOT:
                continue  # a client's binary messages publish data: observers publish nothing
            await up.send(message)

    async def _set(self, ws: ServerConnection, d: dict, role: Role, client_id: str, name: str) -> None:
        rid = d.get("id")
        if role is not Role.PILOT:
            await self._status(ws, "an observer cannot set parameters: connect with the pilot token", rid)
            return
        given = d.get("parameters")
        if not isinstance(given, list) or not all(isinstance(p, dict) and isinstance(p.get("name"), str)
                                                  for p in given):
            await self._status(ws, "setParameters: parameters must be a list of {name, value}", rid)
            return
        changes = {p["name"]: p.get("value") for p in given}
        try:
            commands = parameters.commands_for(changes, self.station.state())
            for c in commands:
                await self.station.command(c, client_id=client_id, name=name, via="foxglove", source="foxglove")
        except (RangeError, LeaseConflict, Refusal) as exc:
            await self._status(ws, str(getattr(exc, "detail", None) or exc), rid)
            return
        self.bridge.refresh_parameters()
        if rid is not None:
            await ws.send(json.dumps({"op": "parameterValues", "id": rid,
                                      "parameters": self.bridge.parameter_json(list(changes))}))

    @staticmethod
    async def _status(ws: ServerConnection, message: str, rid) -> None:
        out = {"op": "status", "level": STATUS_ERROR, "message": message}
        if rid is not None:
            out["id"] = str(rid)
        await ws.send(json.dumps(out))
