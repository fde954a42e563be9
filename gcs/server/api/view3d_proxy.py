"""The 3D view through the station's own port, behind its tokens: ``/view3d/``.

viser has no access control: whoever reaches its port gets the live scene, and its websocket
takes GUI input from anyone. So viser binds the loopback address only (gcs.server.run.make_view),
and browsers reach it here, where :class:`gcs.server.api.security.SecurityMiddleware` has already
checked the token (pilot or observer, ``?token=`` or ``Authorization: Bearer``), the address's
wrong-token lockout and, for the websocket, the Origin, exactly as for ``/api/``:

* ``GET /view3d/`` serves viser's web client, the single self-contained file viser itself
  answers ``GET /`` with (:data:`gcs.server.view3d.view.CLIENT_PAGE`), with one script of the
  dashboard's put first in its head (:data:`FRAME_SCRIPT`: in the dashboard's frame it draws only
  the pixels the card shows, and at most the frames a second the dashboard asks for where the
  browser draws 3D in software). That page opens its websocket
  at the URL of its ``websocket`` query parameter, or at its own address without the query; the
  token would be lost on the way, so a page request without the right ``websocket`` parameter
  is redirected to one that names ``/view3d/?token=...`` on the host the browser used.
* ``/view3d/`` as a websocket is relayed, frame for frame and in both directions, to viser's
  websocket on the loopback port, with viser's own subprotocol (``viser-v<version>``, which
  viser checks against its version) passed through. The relay uses the ``websockets`` client
  (already the station's dependency) and Starlette's websocket; it reads one frame ahead at most
  in each direction, so a slow browser slows its own relay, not the server.

Observers may watch: nothing in the 3D view commands the vehicle. Its only control is each
viewer's own "Follow vehicle", which moves that viewer's camera and nobody else's
(gcs.server.view3d.view); the station never reads viser's GUI or scene events into commands.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
from urllib.parse import urlencode

import websockets
from fastapi import FastAPI, HTTPException, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse
from starlette.websockets import WebSocketDisconnect
from websockets.asyncio.client import connect

from gcs.server.api.security import presented_token

log = logging.getLogger(__name__)

#: Where the 3D view lives on the station's port (the security middleware guards it).
PATH = "/view3d/"
#: viser's own limit on a websocket message (its server is built with it): the relay must not
#: be the narrower pipe.
MAX_FRAME_BYTES = 50 * 1024 * 1024
#: The dashboard's script run first in viser's page (web/js/view3d_frame.js).
FRAME_SCRIPT = "/js/view3d_frame.js"
#: viser on the loopback address answers at once; longer means it is gone.
OPEN_TIMEOUT_S = 5.0
#: Close codes a websocket endpoint may send; anything else from viser (1006: its connection
#: dropped) reaches the browser as 1011, "the server could not go on".
_SENDABLE_CLOSE = {1000, 1001, 1002, 1003, 1007, 1008, 1009, 1010, 1011, 1012, 1013, 1014}


def websocket_url(request: Request) -> str:
    """The websocket URL this page must open: ``/view3d/`` on the host and scheme the browser
    used (``wss`` behind a TLS proxy that says so), carrying the token the page was asked with."""
    scheme = "wss" if request.url.scheme == "https" else "ws"
    host = request.headers.get("host") or f"{request.url.hostname}:{request.url.port}"
    query = urlencode({"token": presented_token(request.scope) or ""})
    return f"{scheme}://{host}{PATH}?{query}"


def page_url(request: Request) -> str:
    """``/view3d/`` with the token and the ``websocket`` parameter viser's page needs."""
    query = {"token": presented_token(request.scope) or "", "websocket": websocket_url(request)}
    return f"{PATH}?{urlencode(query)}"


def install(app: FastAPI, station) -> None:
    """Add ``/view3d/`` (page and websocket) to ``app``; ``station.view`` is the viser view, or
    None when the station runs without one (then both answer that there is none)."""

    @app.get("/view3d", include_in_schema=False)
    async def bare(request: Request):
        return RedirectResponse(page_url(request), status_code=307)

    @app.get(PATH, include_in_schema=False)
    async def page(request: Request):
        if station.view is None:
            raise HTTPException(404, "this station runs without the 3D view (--no-view)")
        # Anything but our own websocket URL is replaced: a link may not point the page at
        # another server, and a page without it would connect without the token.
        if request.query_params.get("websocket") != websocket_url(request):
            return RedirectResponse(page_url(request), status_code=307)
        # The address holds the token: never sent on as a Referer, never kept in a cache.
        return HTMLResponse(_client_page(),
                            headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"})

    async def relay(ws: WebSocket) -> None:
        view = station.view
        if view is None:
            await ws.close(code=1008, reason="this station runs without the 3D view")
            return
        offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
        try:
            upstream = await connect(f"ws://127.0.0.1:{view.port}/", subprotocols=offered or None,
                                     max_size=MAX_FRAME_BYTES, compression=None,
                                     open_timeout=OPEN_TIMEOUT_S, ping_interval=None, proxy=None)
        except (OSError, TimeoutError, websockets.InvalidHandshake) as exc:
            log.warning("3D view: viser on 127.0.0.1:%s did not accept the relay: %s", view.port, exc)
            await ws.close(code=1011, reason="the 3D view is not answering")
            return
        try:
            await ws.accept(subprotocol=upstream.subprotocol)
            code, reason = await _pump(ws, upstream)
        finally:
            await upstream.close()
        if code is not None:
            with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                await ws.close(code=code if code in _SENDABLE_CLOSE else 1011, reason=reason[:120])

    app.add_api_websocket_route(PATH, relay)
    app.add_api_websocket_route("/view3d", relay)


@functools.cache
def _client_page() -> str:
    """viser's web client with :data:`FRAME_SCRIPT` first in its head, read once (viser imported
    here, not at module level: a station with ``--no-view`` need not load viser)."""
    from gcs.server.view3d.view import CLIENT_PAGE

    html = CLIENT_PAGE.read_text(encoding="utf-8")
    head = html.find("<head>")
    if head < 0:
        raise RuntimeError(f"viser's page {CLIENT_PAGE} has no <head>: cannot add {FRAME_SCRIPT}")
    at = head + len("<head>")
    return f'{html[:at]}\n    <script src="{FRAME_SCRIPT}"></script>{html[at:]}'


async def _pump(ws: WebSocket, upstream) -> tuple[int | None, str]:
    """Relay frames both ways until one side ends; the close code and reason to give the
    browser (None: the browser left, nothing to tell it)."""

    async def down() -> tuple[int | None, str]:
        # viser -> browser; its frames are binary, text is passed on as text all the same
        try:
            async for frame in upstream:
                if isinstance(frame, bytes):
                    await ws.send_bytes(frame)
                else:
                    await ws.send_text(frame)
        except websockets.ConnectionClosed:
            pass
        return upstream.close_code or 1011, upstream.close_reason or ""

    async def up() -> tuple[int | None, str]:
        # browser -> viser (camera reports, GUI input)
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return None, ""
            data = msg.get("bytes")
            if data is None:
                data = msg.get("text")
            if data is not None:
                try:
                    await upstream.send(data)
                except websockets.ConnectionClosed:
                    return upstream.close_code or 1011, upstream.close_reason or ""

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
    try:
        return next(iter(done)).result()
    except Exception as exc:  # noqa: BLE001 - the browser went away mid-send, however it shows
        log.debug("3D view relay ended: %r", exc)
        return None, ""
