"""The dashboard websocket: telemetry and status out, pilot input and rate requests in.

The security middleware has already checked the token and the Origin. Here each connection gets
a client id (sent first, in a ``hello`` with its role and who holds control); a pilot's
connection takes the control lease if nobody holds it and gives it back when it closes. Pilot
input counts only from the lease holder; observers' input is refused. Incoming messages are
rate-limited per connection, so a flood costs the sender an error message, not the loop.
A frame the station cannot take (binary, not JSON, nested too deep, a number too long, a value
no field can hold) is answered with an error message naming it, logged, and closed with 1003,
1007 or 1008; an ordinary out-of-range value (``surge: 2``) is only answered.

A pilot's websocket that drops without a close (no close frame, a ping unanswered) while it
holds control is kept *away* for the lease's grace (gcs.server.auth.ControlLease): the same
page reconnecting with ``?resume=<its client secret>`` gets its client id, secret and lease back,
and nobody else is handed the lease meanwhile. A close the page sends (1000, 1001), or one the
station sends, lets go at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import secrets
import time
from collections.abc import Collection
from dataclasses import dataclass

from fastapi import FastAPI, WebSocket, WebSocketDisconnect

from gcs.flight.commands import PilotInput
from gcs.server.api.control import NAME_MAX
from gcs.server.api.errors import problem
from gcs.server.api.json_limits import JsonRefused
from gcs.server.api.json_limits import check as check_json
from gcs.server.auth import LeaseConflict, RateLimiter, Role
from gcs.server.hub import Subscriber
from sim.errors import RangeError

log = logging.getLogger(__name__)

STATUS_PERIOD_S = 1.0
MESSAGE_RATE_HZ = 50.0
MESSAGE_BURST = 100
MAX_MESSAGE_BYTES = 64 * 1024
#: The slowest telemetry a dashboard may ask for: one sample every 10 s. Slower is no live view
#: (a rate of 1e-300 Hz was a client that never heard telemetry again), and a client that wants
#: none can close its websocket; the fastest is the control rate.
MIN_TELEMETRY_HZ = 0.1
#: Close codes (RFC 6455 7.4.1): a binary frame; a text frame that is not JSON; a JSON message
#: beyond the limits of gcs.server.api.json_limits or holding a value no field can take.
CLOSE_UNSUPPORTED, CLOSE_INVALID, CLOSE_POLICY = 1003, 1007, 1008
#: Closes a page sends on purpose (closed, navigated away): no grace, the lease is free at once.
CLOSED_ON_PURPOSE = frozenset({1000, 1001})
#: How long the receiver is given to read the close code after the sender failed.
CLOSE_CODE_WAIT_S = 1.0


@dataclass(eq=False)
class WsClient:
    client_id: str
    name: str
    role: Role
    sub: Subscriber
    secret: str = ""

    def send(self, obj: dict) -> None:
        """Queue a message for this client only (drop-oldest, like telemetry)."""
        self.sub.offer(json.dumps(obj))


def default_name(role: Role, host: str, taken: Collection[str]) -> str:
    """The label of a dashboard that gave none: its role, a short id and its address
    (``pilot-3f2a@192.168.1.20``), none of ``taken`` (the connected dashboards' names), so two
    dashboards, even two tabs of one laptop, and a pilot and an observer, are told apart in the
    control holder and the event log. At most NAME_MAX, as a take-control request's name."""
    while (name := f"{role.value}-{secrets.token_hex(2)}@{host}"[:NAME_MAX]) in taken:
        pass
    return name


def install(app: FastAPI, station) -> None:
    @app.websocket("/api/v1/ws")
    async def ws(websocket: WebSocket):
        role: Role = websocket.state.role
        host = websocket.client.host if websocket.client else "unknown"
        name = ((websocket.query_params.get("name") or "").strip()[:NAME_MAX]
                or default_name(role, host, {c.name for c in station.ws_clients.values()}))
        await websocket.accept()
        # registered before the hello goes out (and with no await in between): the browser may
        # use its client id at once, to take control, and the station must already know that id
        # is this websocket. The lease is settled first, so the others hear of it and this one
        # learns it from its hello.
        resumed = station.ws_resume(websocket.query_params.get("resume"), role)
        if resumed is not None:  # a dropped page back in time: its identity and lease
            client = resumed
            cid, secret, name = client.client_id, client.secret, client.name
            client.sub = station.hub.subscribe()
        else:
            cid = f"ws-{secrets.token_hex(6)}"
            secret = secrets.token_urlsafe(24)  # this websocket's REST identity: told to it alone
            client = WsClient(cid, name, role, station.hub.subscribe(), secret)
            if role is Role.PILOT:
                station.lease.connect(cid, name)
        station.ws_clients[cid] = client
        station.ws_secrets[secret] = cid
        limiter = RateLimiter(MESSAGE_RATE_HZ, MESSAGE_BURST)
        last_rate_warning = -math.inf
        #: how it ended: the page's close code, or None (dropped, or closed by the station)
        closed_by_page: int | None = None
        refused = False

        async def sender():
            loop = asyncio.get_running_loop()
            next_status = loop.time()
            while True:
                timeout = max(0.0, next_status - loop.time())
                try:
                    async with asyncio.timeout(timeout):  # not wait_for: it can swallow a cancel (3.11)
                        text = await client.sub.queue.get()
                    await websocket.send_text(text)
                except TimeoutError:
                    pass
                if loop.time() >= next_status:
                    next_status = loop.time() + STATUS_PERIOD_S
                    await websocket.send_text(station.status_message())

        async def refuse_and_close(code: int, field: str, value, msg: str) -> None:
            """A frame the station cannot take: say why, log it, close with ``code``."""
            nonlocal refused
            refused = True
            log.warning("websocket %s (%s) closed with %d: %s", cid, name, code, msg)
            with contextlib.suppress(Exception):
                await websocket.send_text(json.dumps({"type": "error", "detail": [problem(field, value, msg)]}))
            with contextlib.suppress(Exception):
                await websocket.close(code, msg[:120])

        async def receiver():
            nonlocal last_rate_warning, closed_by_page
            while True:
                frame = await websocket.receive()
                if frame["type"] == "websocket.disconnect":
                    closed_by_page = frame.get("code", 1000)
                    raise WebSocketDisconnect(closed_by_page)
                text = frame.get("text")
                if text is None:
                    size = len(frame.get("bytes") or b"")
                    return await refuse_and_close(CLOSE_UNSUPPORTED, "message", f"{size} bytes",
                                                  "binary frames are not accepted: send JSON text")
                if not limiter.allow():
                    now = time.monotonic()
                    if now - last_rate_warning >= 1.0:
                        last_rate_warning = now
                        client.send({"type": "error", "detail": [problem(
                            "rate", None, f"more than {MESSAGE_RATE_HZ:g} messages/s (bursts of "
                            f"{MESSAGE_BURST}): messages are being dropped")]})
                    continue
                try:
                    msg = check_json(text, "message")
                except JsonRefused as exc:
                    code = CLOSE_INVALID if exc.kind == "malformed" else CLOSE_POLICY
                    return await refuse_and_close(code, exc.field, exc.value, exc.msg)
                try:
                    handle(msg)
                except RangeError as exc:
                    client.send({"type": "error", "detail": [problem(exc.field, exc.value, str(exc))]})
                except (OverflowError, ValueError, TypeError) as exc:  # a value no field can hold
                    return await refuse_and_close(CLOSE_POLICY, "message", text[:80], f"message refused: {exc}")

        def answered(reply) -> None:
            """The loop's answer to this client's pilot input: only refusals are told."""
            if reply[0] == "error":
                client.send({"type": "error", "detail": [problem(reply[2] or "input", reply[3], reply[5])]})

        def handle(msg: dict) -> None:
            kind = msg.get("type")
            if kind == "input":
                if role is not Role.PILOT:
                    raise RangeError("role", role.value, "pilot", "an observer token commands nothing")
                command = PilotInput(**{k: msg.get(k, 0.0) for k in ("surge", "sway", "heave", "yaw")})
                try:
                    station.send(command, client_id=cid, name=name, via="websocket", reply=answered)
                except LeaseConflict as exc:
                    raise RangeError("control", None, "the control lease", str(exc)) from None
            elif kind == "rate":
                hz = msg.get("hz")
                top = station.config.rate_hz
                if isinstance(hz, bool) or not isinstance(hz, (int, float)) or not math.isfinite(hz) \
                        or not MIN_TELEMETRY_HZ <= hz <= top:
                    raise RangeError("hz", hz, f"[{MIN_TELEMETRY_HZ:g}, {top:g}] Hz",
                                     f"hz = {hz!r} is outside the allowed range [{MIN_TELEMETRY_HZ:g}, {top:g}] Hz "
                                     f"(at least a sample every {1 / MIN_TELEMETRY_HZ:g} s, at most the "
                                     f"control rate)")
                client.sub.min_interval_s = 1.0 / hz
            else:
                raise RangeError("type", kind, "input, rate", f"type = {kind!r}: allowed: input, rate")

        tasks = []
        try:
            await websocket.send_text(json.dumps({"type": "hello", "client_id": cid, "client_secret": secret,
                                                  "role": role.value,
                                                  "name": name, "control": station.control_state(cid)}))
            tasks = [asyncio.create_task(sender(), name="ws-sender"),
                     asyncio.create_task(receiver(), name="ws-receiver")]
            done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            if tasks[1] in pending:
                # the sender failed first (the page closed while telemetry was going out): the
                # receiver reads how it closed, on purpose or dropped, before it is cancelled
                more, _ = await asyncio.wait(pending, timeout=CLOSE_CODE_WAIT_S)
                done |= more
            for t in done:
                exc = t.exception()
                if exc is not None and not isinstance(exc, WebSocketDisconnect):
                    log.warning("websocket %s (%s) ended: %s failed: %r", cid, name, t.get_name(), exc)
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError, Exception):
                    await t
            station.hub.unsubscribe(client.sub)
            dropped = not refused and closed_by_page not in CLOSED_ON_PURPOSE
            if not (dropped and role is Role.PILOT and station.ws_dropped(client, secret)):
                station.ws_clients.pop(cid, None)
                station.ws_secrets.pop(secret, None)
                station.lease.release(cid)
