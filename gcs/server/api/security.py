"""The REST and websocket gate: tokens and roles, login throttling, body size, Origin.

A pure ASGI middleware, so it sees websocket handshakes as well as HTTP requests and can refuse
either before any route runs. Everything under ``/api/`` and the 3D view (``/view3d``) needs a
token, except the health check; the dashboard's static files and the API docs do not (they hold no vehicle data). The
token comes in ``Authorization: Bearer ...`` or, for browsers' websockets and the 3D view's
frame, a ``token`` query parameter (downloads use one-use tickets instead: ``OPEN_PREFIXES``).
Observers may only read: any other method is 403.

Throttling counts wrong tokens per address, but a request carrying a valid token is never
refused because of them: the lockout stops guessing, not the pilot behind the same NAT.
Request bodies are checked against :mod:`gcs.server.api.json_limits` here, before any route parses
them, so a body nested a thousand deep is a 422 and never reaches a parser or an error handler.
A dashboard's REST identity is the per-connection secret its websocket was given
(``X-GCS-Client``); a value that is no live secret is refused with 403, so the public client id
shown to everyone cannot be used to act as its dashboard. It must come at most once: with two,
which one is the caller would be a guess, so the request is refused (400 naming the header).
A JSON body must be valid UTF-8 (422 naming the first bad byte), never decoded with replacement.
"""

from __future__ import annotations

import json
import math
from urllib.parse import parse_qs, urlsplit

from gcs.server.api.errors import problem
from gcs.server.api.json_limits import JsonRefused
from gcs.server.api.json_limits import check as check_json
from gcs.server.auth import LoginThrottle, Role, Tokens

OPEN_PATHS = {"/api/v1/health"}
#: downloads by one-use ticket, which is their credential (gcs/server/api/tickets.py): a
#: browser's download cannot send the token in a header, and in the URL it would leak. They
#: need no token; every other check of the gate still applies to them.
OPEN_PREFIXES = ("/api/v1/downloads/",)
#: what needs a token: the API, and the 3D view relayed from viser (gcs/server/api/view3d_proxy.py)
GUARDED_PREFIXES = ("/api/", "/view3d")
READ_METHODS = {"GET", "HEAD", "OPTIONS"}
MAX_BODY_BYTES = 256 * 1024
#: bodies that are not JSON (mission files in YAML); their routes parse and bound them
TEXT_BODY_TYPES = frozenset({"application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml", "text/plain"})


def utf8_text(body: bytes, where: str = "body") -> str:
    """``body`` decoded as UTF-8, or :class:`JsonRefused` naming the first byte that is not
    (decoding with replacement would hand a handler text its sender never wrote)."""
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise JsonRefused(where, body[exc.start:exc.start + 4].hex(" "), f"{where} is not valid UTF-8: "
                          f"byte {exc.start} ({body[exc.start]:#04x}) {exc.reason}", "malformed") from None


def _headers(scope) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}


def presented_token(scope) -> str | None:
    return token_in(_headers(scope).get("authorization", ""), scope.get("query_string", b"").decode("latin-1"))


def token_in(authorization: str, query: str) -> str | None:
    """The token a request presents: ``Authorization: Bearer``, else the ``token`` query parameter
    (the dashboard's requests, REST, and the Foxglove port's handshake alike)."""
    if authorization.lower().startswith("bearer "):
        return authorization[7:].strip()
    vals = parse_qs(query).get("token")
    return vals[0] if vals else None


def credentials_sent_twice(scope) -> tuple[str, int] | None:
    """(what, how many times) when the Authorization header or the ``token`` query parameter
    comes more than once, else None."""
    n = sum(1 for k, _ in scope.get("headers", []) if k.lower() == b"authorization")
    if n > 1:
        return "Authorization", n
    q = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if len(q.get("token", [])) > 1:
        return "token", len(q["token"])
    return None


def client_address(scope) -> str:
    c = scope.get("client")
    return c[0] if c else "unknown"


def client_id(scope, identify=None) -> str | None:
    """Who is asking, for the control lease: the dashboard sends the secret its websocket was
    given (``X-GCS-Client``) and acts as that websocket's client id; a script that sends none is
    identified by its address. None: the header holds no secret this station gave out."""
    given = _headers(scope).get("x-gcs-client", "").strip()
    if not given:
        return f"rest@{client_address(scope)}"
    return identify(given) if identify is not None else None


def origin_allowed(scope, allowed: set[str]) -> bool:
    """Cross-site websocket hijacking guard: a browser's Origin must be this station's own
    host:port (or listed); clients that send no Origin (scripts) are not browsers."""
    h = _headers(scope)
    origin = h.get("origin")
    if origin is None:
        return True
    if origin in allowed:
        return True
    o = urlsplit(origin)
    return o.netloc != "" and o.netloc.lower() == h.get("host", "").lower()


class SecurityMiddleware:
    def __init__(self, app, *, tokens: Tokens, throttle: LoginThrottle,
                 max_body_bytes: int = MAX_BODY_BYTES, allowed_origins: set[str] | None = None,
                 identify=None, impostor=None):
        """``identify(secret)``: the client id of the websocket given that secret, or None;
        ``impostor(value, address)``: told when an ``X-GCS-Client`` value is no live secret."""
        self.app = app
        self.identify = identify
        self.impostor = impostor
        self.tokens = tokens
        self.throttle = throttle
        self.max_body_bytes = max_body_bytes
        self.allowed_origins = allowed_origins or set()

    async def __call__(self, scope, receive, send):
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        path = scope["path"]
        if not path.startswith(GUARDED_PREFIXES) or path in OPEN_PATHS:
            return await self.app(scope, receive, send)
        ticketed = path.startswith(OPEN_PREFIXES)  # no token, and every other check of the gate
        who = client_address(scope)
        twice = credentials_sent_twice(scope)
        if twice is not None:  # which one counts would be a guess; none is made
            return await self._refuse_problem(scope, receive, send, 400, problem(
                twice[0], f"{twice[1]} times", f"{twice[0]} was sent {twice[1]} times: send one credential, once"))
        token = presented_token(scope)
        role = self.tokens.role_of(token)
        if role is None and not ticketed:
            # a valid token is never refused for failures that were not its own; only requests
            # that would fail anyway wait out their address's lockout
            wait = self.throttle.retry_after(who)
            if wait > 0:
                return await self._refuse(scope, receive, send, 429,
                                          f"too many wrong tokens from {who}; retry in {math.ceil(wait)} s",
                                          [(b"retry-after", str(math.ceil(wait)).encode())])
            if token:
                self.throttle.failed(who)
            msg = "wrong token" if token else "missing token: send Authorization: Bearer <token> or ?token="
            return await self._refuse(scope, receive, send, 401, msg,
                                      [(b"www-authenticate", b'Bearer realm="gcs"')])
        # a valid request does not wipe the address's failures: behind one NAT, a working
        # dashboard must not reset the count of someone guessing tokens
        if kind == "websocket" and not origin_allowed(scope, self.allowed_origins):
            return await self._refuse(scope, receive, send, 403,
                                      f"origin {_headers(scope).get('origin')} may not open this websocket")
        if kind == "http" and scope["method"] not in READ_METHODS and role is Role.OBSERVER:
            return await self._refuse(scope, receive, send, 403,
                                      "an observer token sees everything and commands nothing")
        state = scope.setdefault("state", {})
        state["role"] = role
        given = [v for k, v in scope.get("headers", []) if k.lower() == b"x-gcs-client"]
        if len(given) > 1:  # which one would be "the" identity is a guess; none is made
            return await self._refuse_problem(scope, receive, send, 400, problem(
                "X-GCS-Client", f"{len(given)} headers", f"X-GCS-Client was sent {len(given)} times: send it "
                "once (this dashboard's client_secret) or not at all"))
        cid = client_id(scope, self.identify)
        if cid is None:
            given = _headers(scope).get("x-gcs-client", "").strip()
            if self.impostor is not None:
                self.impostor(given, who)
            return await self._refuse(scope, receive, send, 403,
                                      "X-GCS-Client is not a client secret of an open websocket: send the "
                                      "client_secret of this dashboard's hello, or no X-GCS-Client at all")
        state["client_id"] = cid
        if kind == "http":
            length = _headers(scope).get("content-length")
            if length is not None and (not length.isdigit() or int(length) > self.max_body_bytes):
                return await self._too_large(scope, receive, send)
            # a body without a length (chunked) is read here, up to the limit, then handed on
            body = bytearray()
            while True:
                msg = await receive()
                if msg["type"] != "http.request":
                    return
                body += msg.get("body", b"")
                if len(body) > self.max_body_bytes:
                    return await self._too_large(scope, receive, send)
                if not msg.get("more_body", False):
                    break
            ctype = _headers(scope).get("content-type", "").split(";")[0].strip().lower()
            # a mission file may come as YAML (gcs/server/api/missions.py), parsed by its own bounded
            # loader; every other body is JSON and checked here before any parser goes deep
            if body.strip() and ctype not in TEXT_BODY_TYPES:
                try:
                    check_json(utf8_text(bytes(body)))
                except JsonRefused as exc:
                    return await self._unprocessable(send, exc)
            receive = _replay_body(bytes(body), receive)
        await self.app(scope, receive, send)

    async def _unprocessable(self, send, exc: JsonRefused):
        """The API's one 422 shape (gcs.server.api.errors), for a body refused before parsing."""
        body = json.dumps({"detail": [problem(exc.field, exc.value, exc.msg)]}).encode()
        await send({"type": "http.response.start", "status": 422,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})

    async def _refuse_problem(self, scope, receive, send, status: int, item: dict):
        """A refusal in the API's one problem shape (``detail``: field, value, msg)."""
        await self._refuse(scope, receive, send, status, [item])

    async def _too_large(self, scope, receive, send):
        await self._refuse(scope, receive, send, 413,
                           f"request body is larger than the allowed {self.max_body_bytes} bytes")

    async def _refuse(self, scope, receive, send, status: int, msg: str | list, headers=()):
        body = json.dumps({"detail": msg}).encode()
        hdrs = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                *headers]
        if scope["type"] == "websocket":
            first = await receive()
            if first["type"] != "websocket.connect":
                return
            await send({"type": "websocket.http.response.start", "status": status, "headers": hdrs})
            await send({"type": "websocket.http.response.body", "body": body})
            return
        await send({"type": "http.response.start", "status": status, "headers": hdrs})
        await send({"type": "http.response.body", "body": body})


def _replay_body(body: bytes, receive):
    """A receive() that gives the already-read body once, then defers to the real one."""
    sent = False

    async def wrapped():
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return wrapped
