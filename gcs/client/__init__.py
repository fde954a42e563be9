"""A Python client of the station, for mission scripts: REST API v1 and the telemetry websocket.

    from gcs.client import Station            # or AsyncStation, the same methods awaited

    with Station() as st:                     # GCS_URL (default http://127.0.0.1:8000), GCS_TOKEN
        st.arm()
        st.set_modes(auto_depth=True, auto_heading=True)
        st.set_setpoint(depth_m=0.6)
        st.wait_settled(depth_tol=0.02, yaw_tol=2.0, for_s=2.0)
        for sample in st.telemetry():         # gcs.shared.telemetry.TelemetrySample, every tick
            ...

Every endpoint is one method (:mod:`gcs.client.endpoints`), built from the API's own request
models, so the client cannot drift from the server. A refused value raises :class:`Refused`
(``field``, ``value``, ``message``); another pilot holding control raises
:class:`ControlConflict` naming the holder; anything else is a :class:`StationError`.

Who the client is, for the control lease. REST calls are known by the script's address; a
pilot websocket opened when nobody holds control takes the lease, as a dashboard's does. While
one of the client's own websockets holds the lease, its REST calls carry ``X-GCS-Client`` with
that websocket's ``client_secret`` (its ``client_id`` on stations that send no secret), so the
script does not find itself in conflict with its own telemetry stream.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import AsyncIterator, Callable, Iterator
from pathlib import Path
from urllib.parse import quote

import httpx

from gcs.client.endpoints import API, Endpoints, sample, settings
from gcs.client.errors import ControlConflict, MissionFailed, Refused, StationError, WaitTimeout, from_response
from gcs.mission.settle import Settle
from gcs.shared.telemetry import TelemetrySample

__all__ = ["AsyncStation", "ControlConflict", "MissionFailed", "Refused", "Station", "StationError",
           "TelemetrySample", "WaitTimeout"]

MAX_MESSAGE_BYTES = 1 << 20
_DOWNLOADS = {"mcap": "mcap", "csv": "csv"}


def _decode(r: httpx.Response, method: str, path: str, parse, text: bool):
    if r.status_code >= 400:
        try:
            body = r.json()
        except ValueError:
            body = r.text
        raise from_response(r.status_code, body, method=method, path=API + path)
    if text:
        out = r.text
    else:
        out = r.json() if r.content else None
    return parse(out) if parse is not None else out


class _Socket:
    """What one of the client's websockets knows: its identity and whether it holds control."""

    def __init__(self):
        self.client_id: str | None = None
        self.secret: str | None = None
        self.holds = False
        self.status: dict | None = None

    def handle(self, text: str, live_only: bool) -> TelemetrySample | None:
        msg = json.loads(text)
        kind = msg.get("type")
        if kind == "telemetry":
            if live_only and msg.get("mode") == "replay":
                return None
            return sample(msg["data"])
        if kind == "hello":
            self.client_id = msg.get("client_id")
            self.secret = msg.get("client_secret") or self.client_id
            self.holds = bool((msg.get("control") or {}).get("you_hold"))
        elif kind == "control":
            self.holds = bool(msg.get("you_hold"))
        elif kind == "status":
            self.status = msg.get("data")
        return None


class _Base(Endpoints):
    def __init__(self, url: str | None, token: str | None, name: str, timeout: float):
        self.url, self.token = settings(url, token)
        self.name = name
        self.timeout = timeout
        self._sockets: list[_Socket] = []
        self._headers = {"Authorization": f"Bearer {self.token}", "X-GCS-Name": name}

    def _identity(self) -> dict:
        for s in self._sockets:
            if s.holds and s.secret:
                return {"X-GCS-Client": s.secret}
        return {}

    def _ws_url(self) -> str:
        base = "ws" + self.url[4:] if self.url.startswith("http") else self.url
        return f"{base}{API}/ws?name={quote(self.name)}"

    def _connect_args(self) -> tuple[str, dict]:
        """The telemetry websocket's URL and keyword arguments (the same for both clients)."""
        return self._ws_url(), {"additional_headers": {"Authorization": f"Bearer {self.token}"},
                                "max_size": MAX_MESSAGE_BYTES}

    @staticmethod
    def _rate_message(rate_hz: float | None) -> str | None:
        return json.dumps({"type": "rate", "hz": rate_hz}) if rate_hz else None

    @staticmethod
    def _settled(depth_tol: float | None, yaw_tol: float | None, for_s: float) -> Callable[[TelemetrySample], bool]:
        """The predicate of ``wait_settled``: |depth error| <= depth_tol (m) and |heading error|
        <= yaw_tol (deg) have held for ``for_s`` seconds of vehicle time (None: not checked)."""
        settle = Settle(depth_tol, yaw_tol, for_s)
        return lambda s: settle.feed(s.t, s.depth_err_m, s.yaw_err_deg)

    @staticmethod
    def _mission_follower(timeout: float | None, on_progress, raise_on_failure: bool):
        """``wait_mission``'s logic apart from its I/O: give it each state polled; it returns the
        final state once the mission has ended (None: poll again) and raises on a timeout or, if
        asked, on an outcome other than completed."""
        deadline = None if timeout is None else time.monotonic() + timeout

        def follow(state: dict) -> dict | None:
            if on_progress is not None:
                on_progress(state)
            if not state["active"]:
                if raise_on_failure and state.get("outcome") != "completed":
                    raise MissionFailed(state)
                return state
            if deadline is not None and time.monotonic() > deadline:
                raise WaitTimeout("wait_mission", timeout, state)
            return None

        return follow


class AsyncStation(_Base):
    """The asyncio client: every endpoint method is a coroutine; ``telemetry()`` an async iterator."""

    def __init__(self, url: str | None = None, token: str | None = None, *, name: str = "script",
                 timeout: float = 10.0):
        super().__init__(url, token, name, timeout)
        self._http = httpx.AsyncClient(base_url=self.url + API, timeout=timeout, headers=self._headers)

    async def __aenter__(self) -> AsyncStation:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        await self._http.aclose()

    async def _call(self, method, path, *, json=None, params=None, parse=None, content=None, headers=None,
                    text=False, timeout=None):
        r = await self._http.request(method, path, json=json, params=params, content=content,
                                     headers={**self._identity(), **(headers or {})},
                                     timeout=timeout or self.timeout)
        return _decode(r, method, path, parse, text)

    async def telemetry(self, *, rate_hz: float | None = None, live_only: bool = True
                        ) -> AsyncIterator[TelemetrySample]:
        """Every telemetry sample from now on (``rate_hz``: fewer), as the station's sample type.
        Close it when done (``async with contextlib.aclosing(st.telemetry()) as it``) or break
        out of the loop."""
        from websockets.asyncio.client import connect

        sock = _Socket()
        url, kw = self._connect_args()
        async with connect(url, **kw) as ws:
            self._sockets.append(sock)
            try:
                if (rate := self._rate_message(rate_hz)) is not None:
                    await ws.send(rate)
                async for text in ws:
                    s = sock.handle(text, live_only)
                    if s is not None:
                        yield s
            finally:
                self._sockets.remove(sock)
                await ws.close()  # 1000, on purpose: leaving the loop is not a dropped link

    async def wait_until(self, predicate: Callable[[TelemetrySample], bool], timeout: float = 30.0
                         ) -> TelemetrySample:
        """The first sample for which ``predicate`` holds; WaitTimeout after ``timeout`` wall seconds."""
        last = None
        try:
            async with asyncio.timeout(timeout), contextlib.aclosing(self.telemetry()) as it:
                async for s in it:
                    last = s
                    if predicate(s):
                        return s
        except TimeoutError:
            raise WaitTimeout("wait_until", timeout, last) from None
        raise StationError(0, "the telemetry stream ended")

    async def wait_settled(self, depth_tol: float | None = 0.02, yaw_tol: float | None = 2.0,
                           for_s: float = 2.0, timeout: float = 60.0) -> TelemetrySample:
        """Until the errors have stayed within the tolerances for ``for_s`` (:meth:`_settled`)."""
        return await self.wait_until(self._settled(depth_tol, yaw_tol, for_s), timeout)

    async def wait_mission(self, mid: str = "current", *, timeout: float | None = None, poll_s: float = 0.2,
                           on_progress: Callable[[dict], None] | None = None,
                           raise_on_failure: bool = False) -> dict:
        """Follow a mission until it ends; its final state (``outcome``: completed, aborted...)."""
        follow = self._mission_follower(timeout, on_progress, raise_on_failure)
        while (final := follow(await self.mission(mid))) is None:
            await asyncio.sleep(poll_s)
        return final

    async def download(self, rid: str, path: str | Path, kind: str = "mcap") -> Path:
        """Save a dive's MCAP file (or its CSV, ``kind="csv"``) to ``path``."""
        p = Path(path)
        async with self._http.stream("GET", f"/recordings/{rid}/{_DOWNLOADS[kind]}") as r:
            if r.status_code >= 400:
                await r.aread()
                _decode(r, "GET", f"/recordings/{rid}/{kind}", None, False)
            with p.open("wb") as f:
                async for chunk in r.aiter_bytes():
                    f.write(chunk)
        return p


class Station(_Base):
    """The blocking client: the same methods as :class:`AsyncStation`, returning their answers."""

    def __init__(self, url: str | None = None, token: str | None = None, *, name: str = "script",
                 timeout: float = 10.0):
        super().__init__(url, token, name, timeout)
        self._http = httpx.Client(base_url=self.url + API, timeout=timeout, headers=self._headers)

    def __enter__(self) -> Station:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    def _call(self, method, path, *, json=None, params=None, parse=None, content=None, headers=None, text=False,
              timeout=None):
        r = self._http.request(method, path, json=json, params=params, content=content,
                               headers={**self._identity(), **(headers or {})}, timeout=timeout or self.timeout)
        return _decode(r, method, path, parse, text)

    def telemetry(self, *, rate_hz: float | None = None, live_only: bool = True,
                  timeout: float | None = None) -> Iterator[TelemetrySample]:
        """Every telemetry sample from now on; ``timeout``: wall seconds to wait for each one."""
        return self._stream(rate_hz, live_only, lambda: timeout)

    def _stream(self, rate_hz: float | None, live_only: bool, recv_timeout: Callable[[], float | None]
                ) -> Iterator[TelemetrySample]:
        """The samples of one websocket, each awaited for at most ``recv_timeout()`` seconds."""
        from websockets.sync.client import connect

        sock = _Socket()
        url, kw = self._connect_args()
        with connect(url, **kw) as ws:
            self._sockets.append(sock)
            try:
                if (rate := self._rate_message(rate_hz)) is not None:
                    ws.send(rate)
                while True:
                    s = sock.handle(ws.recv(timeout=recv_timeout()), live_only)
                    if s is not None:
                        yield s
            finally:
                self._sockets.remove(sock)
                # 1000, on purpose: a loop left early would otherwise close with 1011, which the
                # station takes for a dropped link and keeps the lease for (gcs.server.api.ws)
                ws.close()

    def wait_until(self, predicate: Callable[[TelemetrySample], bool], timeout: float = 30.0) -> TelemetrySample:
        """The first sample for which ``predicate`` holds; WaitTimeout after ``timeout`` wall seconds."""
        deadline = time.monotonic() + timeout
        last = None
        try:
            with contextlib.closing(self._stream(None, True, lambda: max(0.0, deadline - time.monotonic()))) as it:
                for s in it:
                    last = s
                    if predicate(s):
                        return s
                    if time.monotonic() >= deadline:
                        break
        except TimeoutError:
            pass
        raise WaitTimeout("wait_until", timeout, last)

    def wait_settled(self, depth_tol: float | None = 0.02, yaw_tol: float | None = 2.0, for_s: float = 2.0,
                     timeout: float = 60.0) -> TelemetrySample:
        """Until the errors have stayed within the tolerances for ``for_s`` (:meth:`_settled`)."""
        return self.wait_until(self._settled(depth_tol, yaw_tol, for_s), timeout)

    def wait_mission(self, mid: str = "current", *, timeout: float | None = None, poll_s: float = 0.2,
                     on_progress: Callable[[dict], None] | None = None, raise_on_failure: bool = False) -> dict:
        """Follow a mission until it ends; its final state (``outcome``: completed, aborted...)."""
        follow = self._mission_follower(timeout, on_progress, raise_on_failure)
        while (final := follow(self.mission(mid))) is None:
            time.sleep(poll_s)
        return final

    def download(self, rid: str, path: str | Path, kind: str = "mcap") -> Path:
        """Save a dive's MCAP file (or its CSV, ``kind="csv"``) to ``path``."""
        p = Path(path)
        with self._http.stream("GET", f"/recordings/{rid}/{_DOWNLOADS[kind]}") as r:
            if r.status_code >= 400:
                r.read()
                _decode(r, "GET", f"/recordings/{rid}/{kind}", None, False)
            with p.open("wb") as f:
                for chunk in r.iter_bytes():
                    f.write(chunk)
        return p
