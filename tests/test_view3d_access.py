"""The 3D view behind the station's tokens, on a real `gcs run` over real sockets.

viser checks no token, so it must listen on the loopback address only (even with ``--host
0.0.0.0``) and browsers reach it through the station's ``/view3d/``, where the pilot and observer
tokens are checked as for the API. "Follow vehicle" is each viewer's own: two viewers on the
relay, one turns it on, and only that one's camera is moved.

The viewers here speak viser's wire protocol themselves (the browser's side of it): frames from
viser are zstd-compressed msgpack behind a 16-byte header, frames to it plain msgpack of a
message's fields and its ``type``; a viewer counts as connected once it has reported its camera.
"""

from __future__ import annotations

import asyncio
import socket
import struct
import time
from pathlib import Path

import httpx
import msgspec
import pytest
import viser
import websockets
import zstandard
from viser import _messages as vm
from websockets.asyncio.client import connect

from tests.stations import running

pytestmark = pytest.mark.station

SUBPROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def station():
    # every address: the station's own port is then reachable from the network, viser's must not be
    yield from running("--host", "0.0.0.0", view=True)


def viser_port(station) -> int:
    return station.client.get("/api/v1/status").json()["viser_port"]


def view_ws(station, token: str | None) -> str:
    q = f"?token={token}" if token is not None else ""
    return f"ws://127.0.0.1:{station.port}/view3d/{q}"


def decode(frame: bytes) -> list[dict]:
    """The messages of one frame from viser (binary arrays left as their placeholders)."""
    raw_len, packed_len = struct.unpack_from("<QQ", frame, 0)
    packed = zstandard.ZstdDecompressor().decompress(frame[16:16 + packed_len], max_output_size=raw_len)
    return msgspec.msgpack.decode(packed)["messages"]


def encode(message: vm.Message) -> bytes:
    return msgspec.msgpack.encode(message.as_serializable_dict())


def camera(look_at=(5.0, 5.0, 5.0), position=(7.0, 7.0, 7.0)) -> bytes:
    """A viewer's camera report, looking at a point well away from the vehicle."""
    return encode(vm.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=position, fov=1.0, near=0.01, far=1000.0,
        image_height=600, image_width=800, look_at=look_at, up_direction=(0.0, 0.0, 1.0)))


class Viewer:
    """One viser client on the relay: every message it was sent, with its arrival time."""

    def __init__(self, ws):
        self.ws = ws
        self.received: list[tuple[float, dict]] = []
        self._task = asyncio.create_task(self._read())

    async def _read(self):
        try:
            async for frame in self.ws:
                now = time.monotonic()
                self.received.extend((now, m) for m in decode(frame))
        except websockets.ConnectionClosed:
            pass

    def messages(self, kind: str, since: float = 0.0) -> list[dict]:
        return [m for t, m in self.received if m["type"] == kind and t >= since]

    async def wait_for(self, pred, what: str, timeout: float = 10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = [m for _, m in self.received if pred(m)]
            if found:
                return found[0]
            await asyncio.sleep(0.02)
        raise AssertionError(f"timed out waiting for {what}; got {sorted({m['type'] for _, m in self.received})}")

    def follow_box(self) -> dict | None:
        boxes = [m for m in self.messages("GuiCheckboxMessage") if m["props"]["label"] == "Follow vehicle"]
        return boxes[0] if boxes else None

    async def close(self):
        await self.ws.close()
        await self._task


def test_no_token_reaches_the_3d_view(station):
    # viser itself listens on the loopback address only, though the station was given 0.0.0.0
    port = viser_port(station)
    listening = listeners(port)
    assert listening, f"nothing listens on viser's port {port}"
    assert listening == {"127.0.0.1"}, listening
    outside = non_loopback_address()
    if outside is not None:
        with socket.create_connection((outside, station.port), timeout=2.0):
            pass  # the station's own port is on the network, as asked ...
        with pytest.raises(OSError), socket.create_connection((outside, port), timeout=2.0):
            pass  # ... viser's is not

    # the relay refuses the handshake without a token, or with a wrong one
    for token in (None, "not-a-token"):
        with pytest.raises(websockets.InvalidStatus) as refused:
            asyncio.run(_open_and_close(view_ws(station, token)))
        assert refused.value.response.status_code == 401
    # and so does the page
    r = httpx.get(f"{station.url}/view3d/", timeout=5.0)
    assert r.status_code == 401


async def _open_and_close(url: str) -> None:
    async with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=5.0, proxy=None):
        pass


def test_an_observer_watches_the_scene_through_the_station(station):
    async def watch():
        async with connect(view_ws(station, station.observer_token), subprotocols=[SUBPROTOCOL],
                           open_timeout=5.0, proxy=None, max_size=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL  # viser's own version check passed through
            v = Viewer(ws)
            await ws.send(camera())
            built = await v.wait_for(lambda m: m.get("name") == "/vehicle" and "Frame" in m["type"],
                                     "the vehicle's frame in the scene")
            # the live pose keeps arriving (sensor noise moves it on every draw), not only the
            # scene as it was when this viewer connected
            t0 = time.monotonic()
            await asyncio.sleep(1.0)
            poses = [m for m in v.messages("SetPositionMessage", since=t0) if m["name"] == "/vehicle"]
            assert len(poses) >= 5, f"{len(poses)} poses of the vehicle in 1 s"
            box = await v.wait_for(lambda m: m["type"] == "GuiCheckboxMessage", "the follow checkbox")
            # the view's only control is this viewer's own camera-follow, off until asked for:
            # nothing in it commands the vehicle, so there is nothing to refuse an observer
            controls = [m for _, m in v.received if m["type"].startswith("Gui") and m["type"].endswith("Message")
                        and "props" in m]
            assert [c["props"]["label"] for c in controls] == ["Follow vehicle"]
            assert box["value"] is False
            await v.close()
            return built, t0

    built, _ = asyncio.run(watch())
    assert built["name"] == "/vehicle"

    # the page too, with the websocket address viser's page needs pointing back at the relay
    r = httpx.get(f"{station.url}/view3d/?token={station.observer_token}", timeout=5.0, follow_redirects=True)
    assert r.status_code == 200 and "<title>Viser</title>" in r.text
    assert r.url.params["websocket"] == f"ws://127.0.0.1:{station.port}/view3d/?token={station.observer_token}"
    assert r.headers["cache-control"] == "no-store" and r.headers["referrer-policy"] == "no-referrer"
    # viser's page as viser answers it, with the dashboard's frame script put first in its head
    # (it must run before viser's own code), and that script served
    own = httpx.get(f"http://127.0.0.1:{viser_port(station)}/", timeout=5.0).text
    script = '<script src="/js/view3d_frame.js"></script>'
    head = own.index("<head>") + len("<head>")
    assert r.text == own[:head] + "\n    " + script + own[head:]
    js = httpx.get(f"{station.url}/js/view3d_frame.js", timeout=5.0)
    assert js.status_code == 200 and "devicePixelRatio" in js.text


def test_follow_moves_only_the_camera_of_the_viewer_who_asked(station):
    pose = station.client.get("/api/v1/telemetry").json()
    # NED into viser's z-up world (the station reports no horizontal position: drawn at 0, 0)
    vehicle = (pose.get("x_m", 0.0), -pose.get("y_m", 0.0), -pose["depth_m"])

    async def two_viewers():
        url_a = view_ws(station, station.token)
        url_b = view_ws(station, station.observer_token)
        async with connect(url_a, subprotocols=[SUBPROTOCOL], open_timeout=5.0, proxy=None, max_size=None) as a_ws, \
                connect(url_b, subprotocols=[SUBPROTOCOL], open_timeout=5.0, proxy=None, max_size=None) as b_ws:
            a, b = Viewer(a_ws), Viewer(b_ws)
            for ws in (a_ws, b_ws):
                await ws.send(camera())
            for v in (a, b):
                await v.wait_for(lambda m: m["type"] == "GuiCheckboxMessage", "each viewer's own checkbox")
            box_a, box_b = a.follow_box(), b.follow_box()
            assert box_a["uuid"] != box_b["uuid"]  # one checkbox per viewer, not one for all
            assert a.messages("GuiCheckboxMessage")[0]["value"] is False
            # the vehicle is drawn 20 times a second: before anyone follows, no camera is moved
            await asyncio.sleep(1.0)
            assert not moved(a) and not moved(b)

            since = time.monotonic()
            await a_ws.send(encode(vm.GuiUpdateMessage(uuid=box_a["uuid"], updates={"value": True})))
            look = await a.wait_for(lambda m: m["type"] == "SetCameraLookAtMessage" and not m["initial"],
                                    "viewer A's camera turned to the vehicle")
            await asyncio.sleep(1.5)  # many draws later ...
            b_moved = moved(b)
            a_moves = [m for m in a.messages("SetCameraPositionMessage", since) if not m["initial"]]
            await a.close()
            await b.close()
            return look, a_moves, b_moved

    look, a_moves, b_moved = asyncio.run(two_viewers())
    assert look["look_at"] == pytest.approx(vehicle, abs=0.1)
    # the camera kept the viewer's offset (2, 2, 2) from where it looked
    assert a_moves and a_moves[0]["position"] == pytest.approx(
        tuple(c + 2.0 for c in look["look_at"]), abs=1e-6)
    assert b_moved == [], "the other viewer's camera was moved"


def moved(v: Viewer) -> list[dict]:
    """The camera moves a viewer was sent (not the initial camera every viewer gets)."""
    return [m for _, m in v.received
            if m["type"] in ("SetCameraLookAtMessage", "SetCameraPositionMessage") and not m["initial"]]


# --------------------------------------------------------------------------- the machine's sockets


def listeners(port: int) -> set[str]:
    """The addresses on which a TCP socket listens on ``port`` (from /proc/net/tcp and tcp6)."""
    found = set()
    for name, width in (("tcp", 8), ("tcp6", 32)):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state = fields[1], fields[3]
            addr, hexport = local.split(":")
            if state != "0A" or int(hexport, 16) != port:
                continue
            raw = bytes.fromhex(addr)
            if width == 8:
                found.add(socket.inet_ntop(socket.AF_INET, raw[::-1]))
            else:
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                found.add(socket.inet_ntop(socket.AF_INET6, words))
    return found


def non_loopback_address() -> str | None:
    """An IPv4 address of this machine other than loopback (the one its default route uses)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.254", 9))  # no packet is sent: this only picks the source address
        except OSError:
            return None
        addr = s.getsockname()[0]
    return None if addr.startswith("127.") else addr
