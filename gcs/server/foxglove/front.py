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

After it, each client has a connection of its own to the SDK's loopback port, and the front
passes the messages between the two, except a client's ``setParameters``, which is handled
here: an observer is refused (a ``status`` error naming why), a pilot's values become the
commands REST would send (:mod:`gcs.server.foxglove.parameters`), under the control lease like
any pilot command (the Foxglove client takes a free lease and holds it until it disconnects; a
lease held by another pilot refuses it with the holder named). The answer is the protocol's
own: ``parameterValues`` for a request with an ``id``, a ``status`` error otherwise.

Why a splice. Every message of every client crosses the front, so it must be cheap. What the
SDK sends is copied to the client as bytes, unparsed: the front only follows where each frame
ends (:class:`FrameEnds`, the header's length fields) so that what it sends itself (an answer
to a parameter set, the closing handshake, pongs) goes in between two frames. What the client
sends is parsed by the ``websockets`` library's protocol object (it is little, and the front
must read the sets) and handed on to the SDK's connection frame by frame, pings and pongs
included, so the SDK sees the client's liveness. A slow client holds back only its own upstream
connection, whose backlog the SDK bounds by dropping the oldest messages.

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
from urllib.parse import urlsplit

from websockets.client import ClientProtocol
from websockets.frames import Frame, Opcode
from websockets.http11 import Request, Response
from websockets.protocol import Protocol, State
from websockets.server import ServerProtocol
from websockets.uri import parse_uri

from gcs.server.api.security import token_in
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
#: What a client may send in one message (a parameter set is a few hundred bytes); what the SDK
#: sends is not limited.
MAX_CLIENT_MESSAGE_BYTES = 1 << 20
#: A client's handshake must arrive within this; the SDK's answer too.
HANDSHAKE_TIMEOUT_S = 10.0
READ_BYTES = 1 << 16
_DATA = (Opcode.TEXT, Opcode.BINARY, Opcode.CONT)


def _flush(proto: Protocol, writer: asyncio.StreamWriter) -> None:
    """Write what ``proto`` has to send (an empty chunk: the end of its side)."""
    for data in proto.data_to_send():
        if data:
            writer.write(data)
        elif writer.can_write_eof():
            writer.write_eof()


class FrameEnds:
    """Where frames end in a stream of WebSocket frames (RFC 6455, section 5.2), found from each
    header's payload length alone: 7 bits, or 126 then 16 bits, or 127 then 64 bits, after
    the FIN/opcode byte, and a 4-byte key when the mask bit is set."""

    def __init__(self) -> None:
        self.left = 0  # payload bytes of the current frame still to come
        self.head = b""  # a header split across reads, so far

    @property
    def between(self) -> bool:
        """The bytes so far end exactly where a frame ends."""
        return self.left == 0 and not self.head

    def feed(self, data: bytes) -> None:
        i, n = 0, len(data)
        while i < n:
            if self.left:
                step = min(self.left, n - i)
                self.left -= step
                i += step
                continue
            h = self.head + data[i:i + 14]
            size = h[1] & 0x7F if len(h) >= 2 else 0
            need = 2 + (2 if size == 126 else 8 if size == 127 else 0) + (4 if len(h) >= 2 and h[1] & 0x80 else 0)
            if len(h) < need:  # the rest of the header is in the next read
                self.head = h
                return
            if size == 126:
                size = int.from_bytes(h[2:4], "big")
            elif size == 127:
                size = int.from_bytes(h[2:10], "big")
            i += need - len(self.head)
            self.head = b""
            self.left = size


class _Client:
    """One client's side: its writer, and what the front sends it, held while a frame of the
    SDK's is half written."""

    def __init__(self, writer: asyncio.StreamWriter) -> None:
        self.writer = writer
        self.ends = FrameEnds()
        self.held: list[bytes] = []

    def send(self, proto: Protocol) -> None:
        """What ``proto`` (the client's side) has to send: now if between two frames, else
        after the current one."""
        for data in proto.data_to_send():
            if not data:
                continue  # the end of the connection is the relay's to decide
            if self.ends.between:
                self.writer.write(data)
            else:
                self.held.append(data)

    def relay(self, data: bytes) -> None:
        """Bytes of the SDK's, as they came; then what waited for a frame's end."""
        self.writer.write(data)
        self.ends.feed(data)
        if self.held and self.ends.between:
            self.writer.write(b"".join(self.held))
            self.held.clear()


class FoxgloveFront:
    def __init__(self, station, bridge, host: str, port: int) -> None:
        self.station, self.bridge = station, bridge
        self.host, self.port = host, port
        self.server: asyncio.Server | None = None
        self._ids = itertools.count(1)
        self._writers: set[asyncio.StreamWriter] = set()

    async def start(self) -> int:
        """Listen (OSError when the port is taken); returns the port listened on."""
        self.server = await asyncio.start_server(self._connection, self.host, self.port)
        self.port = self.server.sockets[0].getsockname()[1]
        return self.port

    async def stop(self) -> None:
        if self.server is not None:
            self.server.close()
            for w in list(self._writers):
                w.close()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.server.wait_closed(), 2.0)
            self.server = None

    async def _connection(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._writers.add(writer)
        try:
            await self._serve(reader, writer)
        except (OSError, TimeoutError, EOFError, asyncio.IncompleteReadError, asyncio.LimitOverrunError) as exc:
            log.info("Foxglove client %s: %s", writer.get_extra_info("peername"), exc or type(exc).__name__)
        finally:
            self._writers.discard(writer)
            writer.close()

    # --- the handshake -------------------------------------------------------------------------
    def _admit(self, request: Request, who: str) -> tuple[Role | None, Response | None]:
        """The caller's role, or the response that refuses it."""
        reply = ServerProtocol()  # only its response builder
        throttle = self.station.throttle
        wait = throttle.retry_after(who)
        if wait > 0:
            return None, reply.reject(HTTPStatus.TOO_MANY_REQUESTS,
                                      f"too many wrong tokens from {who}: try again in {wait:.0f} s\n")
        token = token_in(request.headers.get("Authorization", ""), urlsplit(request.path).query)
        role = self.station.tokens.role_of(token)
        if role is None:
            if token:
                throttle.failed(who)
            return None, reply.reject(HTTPStatus.UNAUTHORIZED, "the Foxglove port needs the station's token: "
                                                               "ws://HOST:PORT/?token=<pilot or observer token>\n")
        return role, None

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        who = (writer.get_extra_info("peername") or ("?",))[0]
        down = ServerProtocol(subprotocols=list(SUBPROTOCOLS), max_size=MAX_CLIENT_MESSAGE_BYTES)
        down.receive_data(await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HANDSHAKE_TIMEOUT_S))
        requests = [e for e in down.events_received() if isinstance(e, Request)]
        if not requests:  # not HTTP: websockets has answered 400
            _flush(down, writer)
            return
        role, refusal = self._admit(requests[0], who)
        response = refusal or down.accept(requests[0])
        down.send_response(response)
        _flush(down, writer)
        if role is None or response.status_code != HTTPStatus.SWITCHING_PROTOCOLS or self.bridge.port is None:
            return
        up_reader, up_writer = await asyncio.wait_for(
            asyncio.open_connection("127.0.0.1", self.bridge.port), HANDSHAKE_TIMEOUT_S)
        up = ClientProtocol(parse_uri(f"ws://127.0.0.1:{self.bridge.port}/"), subprotocols=[UPSTREAM_SUBPROTOCOL],
                            max_size=None)
        client_id = f"foxglove-{next(self._ids)}"
        try:
            up.send_request(up.connect())
            _flush(up, up_writer)
            first = await self._upstream_open(up, up_reader)
            if first is None:
                down.send_close(1011, "the station's Foxglove bridge did not answer")
                _flush(down, writer)
                return
            client = _Client(writer)
            for f in first:  # what came with the SDK's handshake answer, parsed with it
                client.relay(f.serialize(mask=False))
            await writer.drain()
            pumps = [asyncio.create_task(self._from_sdk(up_reader, client)),
                     asyncio.create_task(self._from_client(down, reader, client, up, up_writer, role, client_id,
                                                           f"Foxglove ({who})"))]
            done, pending = await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
            for t in pending:
                t.cancel()
            for t in pumps:
                with contextlib.suppress(asyncio.CancelledError, OSError, asyncio.IncompleteReadError):
                    await t
        finally:
            self.station.lease.release(client_id)
            up_writer.close()

    @staticmethod
    async def _upstream_open(up: ClientProtocol, up_reader: asyncio.StreamReader) -> list | None:
        """Read the SDK's handshake answer; the frames that came with it, or None if it refused."""
        async with asyncio.timeout(HANDSHAKE_TIMEOUT_S):
            while True:
                data = await up_reader.read(READ_BYTES)
                if not data:
                    return None
                up.receive_data(data)
                events = up.events_received()
                if events:
                    if not isinstance(events[0], Response) or up.state is not State.OPEN:
                        return None
                    return events[1:]

    # --- after it ------------------------------------------------------------------------------
    @staticmethod
    async def _from_sdk(up_reader: asyncio.StreamReader, client: _Client) -> None:
        while data := await up_reader.read(READ_BYTES):
            client.relay(data)
            await client.writer.drain()  # a slow client holds back its own upstream only

    async def _from_client(self, down: ServerProtocol, reader, client: _Client, up: ClientProtocol, up_writer,
                           role: Role, client_id: str, name: str) -> None:
        dropping = False  # the rest of a message an observer may not send
        closing = False  # the client began the closing handshake: the SDK's answer goes back
        while down.state is not State.CLOSED:
            data = await reader.read(READ_BYTES)
            if not data:
                down.receive_eof()
            else:
                down.receive_data(data)
            for f in down.events_received():
                if f.opcode is Opcode.CLOSE:  # the client's closing handshake: the SDK answers it
                    up.send_frame(Frame(f.opcode, f.data))
                    closing = True
                    continue
                if f.opcode not in _DATA:  # pings and pongs go on, so the SDK sees the client alive
                    up.send_frame(Frame(f.opcode, f.data))
                    continue
                if f.opcode is not Opcode.CONT:
                    dropping = f.opcode is Opcode.BINARY and role is not Role.PILOT  # publishing data
                if dropping:
                    continue
                if f.opcode is Opcode.TEXT and f.fin:
                    d = _json(f.data)
                    if isinstance(d, dict) and d.get("op") == "setParameters":
                        await self._set(down, client, d, role, client_id, name)
                        continue
                up.send_frame(Frame(f.opcode, f.data, f.fin))
            if closing:
                down.data_to_send()  # its own close answer: the SDK's is the one sent
            else:
                client.send(down)  # its own pongs, or its refusal of a message too large
            _flush(up, up_writer)
            await up_writer.drain()
            if not data:
                return

    async def _set(self, down: ServerProtocol, client: _Client, d: dict, role: Role, client_id: str,
                   name: str) -> None:
        rid = d.get("id")
        if role is not Role.PILOT:
            self._status(down, client, "an observer cannot set parameters: connect with the pilot token", rid)
            return
        given = d.get("parameters")
        if not isinstance(given, list) or not all(isinstance(p, dict) and isinstance(p.get("name"), str)
                                                  for p in given):
            self._status(down, client, "setParameters: parameters must be a list of {name, value}", rid)
            return
        changes = {p["name"]: p.get("value") for p in given}
        try:
            commands = parameters.commands_for(changes, self.station.state())
            for c in commands:
                await self.station.command(c, client_id=client_id, name=name, via="foxglove", source="foxglove")
        except (RangeError, LeaseConflict, Refusal) as exc:
            self._status(down, client, str(getattr(exc, "detail", None) or exc), rid)
            return
        self.bridge.refresh_parameters()
        if rid is not None and down.state is State.OPEN:
            down.send_text(json.dumps({"op": "parameterValues", "id": rid,
                                       "parameters": self.bridge.parameter_json(list(changes))}).encode())
            client.send(down)

    @staticmethod
    def _status(down: ServerProtocol, client: _Client, message: str, rid) -> None:
        out = {"op": "status", "level": STATUS_ERROR, "message": message}
        if rid is not None:
            out["id"] = str(rid)
        if down.state is State.OPEN:
            down.send_text(json.dumps(out).encode())
            client.send(down)


def _json(data: bytes):
    try:
        return json.loads(data)
    except ValueError:
        return None
