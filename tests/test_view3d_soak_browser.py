"""The 3D view on a weak client: Chromium drawing WebGL in software (SwiftShader, the GPU
disabled, as on this machine) beside a real `gcs run` holding depth in real time.

The view draws only the pixels its card shows and at most SOFTWARE_FPS frames a second there
(web/js/view3d_frame.js, web/js/viewer.js); with it shown for five minutes the dashboard's
websocket never drops, the page keeps its lease and the numbers keep moving."""

from __future__ import annotations

import time

import pytest
from playwright.sync_api import expect

from tests.pages import arm_and_hold_depth, new_page, open_dashboard
from tests.stations import running
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]

#: web/js/viewer.js SOFTWARE_FPS
SOFTWARE_FPS = 10
#: How long the view is shown in the soak (the issue's five minutes of a pilot's real day).
SOAK_S = 300.0
#: Events that would say the page's connection or its lease moved.
DROPS = {"pilot_connection_dropped", "pilot_connection_resumed", "control_taken", "control_released",
         "pilot_lost"}

#: Counts the frame's animation frames (through its own requestAnimationFrame, so through the
#: budget the dashboard asked for).
COUNT_FRAMES = """() => { window.__frames = 0;
  const tick = () => { window.__frames++; requestAnimationFrame(tick); }; requestAnimationFrame(tick); }"""


@pytest.fixture(scope="module")
def station():
    # real time: a pilot's day, the view drawing the vehicle as it holds depth
    yield from running(view=True, time_scale=1.0)


def show_the_view(pg):
    """Opt in to the view (this browser draws in software) and wait for viser's canvas: the
    frame's page."""
    pg.locator("#viewer-start").click()
    expect(pg.locator("#viewer-frame")).to_be_visible(timeout=20000)
    canvas = pg.frame_locator("#viewer-frame").locator("canvas").first
    expect(canvas).to_be_visible(timeout=30000)
    return wait_until(lambda: pg.frame(url=lambda u: "/view3d/" in u), "the view's frame", timeout=20)


def frames_per_second(frame, seconds: float) -> float:
    n0, t0 = frame.evaluate("window.__frames"), time.monotonic()
    time.sleep(seconds)
    return (frame.evaluate("window.__frames") - n0) / (time.monotonic() - t0)


def test_in_software_the_view_draws_the_cards_pixels_at_its_frame_budget(browser, station):
    with new_page(browser) as pg:
        open_dashboard(pg, station)
        frame = show_the_view(pg)
        body = pg.locator(".viewer-body").bounding_box()
        # laid out 800 px wide (viser's desktop layout) and scaled into a card narrower than that
        assert body["width"] < 800
        el = pg.locator("#viewer-frame")
        assert el.get_attribute("data-fps") == str(SOFTWARE_FPS)
        scale = float(el.get_attribute("data-scale"))
        assert scale == pytest.approx(body["width"] / 800, rel=1e-3)
        # the canvas holds at most the pixels the card shows, not the 800 px layout's: viser
        # starts at one pixel per layout pixel and takes the page's pixel ratio (the card's scale)
        # at its first resolution change, which its frame-rate monitor makes within seconds
        # in software (it may go lower still)
        size = "(() => { const c = document.querySelector('canvas[data-engine]'); return [c.width, c.height]; })()"
        w, h = wait_until(lambda: (wh := frame.evaluate(size))[0] <= body["width"] + 1 and wh,
                          "the view drawing the card's pixels", timeout=30)
        assert 0 < w <= body["width"] + 1 and 0 < h <= body["height"] + 1, (w, h, body)
        # at most SOFTWARE_FPS frames a second, and drawing
        assert "[native code]" not in frame.evaluate("String(window.requestAnimationFrame)")
        frame.evaluate(COUNT_FRAMES)
        fps = frames_per_second(frame, 5.0)
        assert 1.0 <= fps <= SOFTWARE_FPS * 1.1, fps
        # opened on its own (the "Open" link), the page is left as viser made it
        alone = pg.context.new_page()
        try:
            alone.goto(station.page_url("/view3d/"))
            expect(alone.locator("canvas").first).to_be_visible(timeout=30000)
            assert alone.evaluate("window.devicePixelRatio") == 1
            assert "[native code]" in alone.evaluate("String(window.requestAnimationFrame)")
        finally:
            alone.close()


@pytest.mark.slow
def test_five_minutes_with_the_view_shown_and_no_websocket_drop(browser, station):
    with new_page(browser) as pg:
        sockets: list = []
        pg.on("websocket", lambda ws: sockets.append(ws))
        open_dashboard(pg, station)
        cid = pg.evaluate("window.gcs.auth.clientId")
        first = station.client.get("/api/v1/events").json()
        first_id = first[-1]["id"] if first else 0
        arm_and_hold_depth(pg, 0.5)
        frame = show_the_view(pg)
        frame.evaluate(COUNT_FRAMES)
        closed: list[tuple[str, float]] = []
        for ws in sockets:
            ws.on("close", lambda w=ws: closed.append((w.url, time.monotonic())))
        pg.on("websocket", lambda ws: ws.on("close", lambda: closed.append((ws.url, time.monotonic()))))

        t_end = time.monotonic() + SOAK_S
        seq = pg.evaluate("window.gcs.store.latest.seq")
        rates = []
        while time.monotonic() < t_end:
            rates.append(frames_per_second(frame, 30.0))
            # the numbers keep moving, the page keeps its lease
            now = pg.evaluate("window.gcs.store.latest.seq")
            assert now > seq, "no new sample in 30 s"
            seq = now
            assert closed == [], f"websockets closed: {closed}"
        # drawing all along, within its budget
        assert min(rates) >= 1.0 and max(rates) <= SOFTWARE_FPS * 1.1, rates

        # one dashboard websocket and one view websocket, each opened once, none closed
        dash = [ws for ws in sockets if "/ws" in ws.url and "/view3d/" not in ws.url]
        view = [ws for ws in sockets if "/view3d/" in ws.url]
        assert len(dash) == 1 and len(view) == 1, [ws.url for ws in sockets]
        assert pg.evaluate("window.gcs.auth.clientId") == cid
        expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open")
        holder = station.client.get("/api/v1/control").json()["holder"]
        assert holder["client_id"] == cid and holder["away"] is False
        codes = [e["code"] for e in station.client.get("/api/v1/events").json() if e["id"] > first_id]
        assert not DROPS & set(codes), codes
        assert station.client.get("/api/v1/status").json()["armed"] is True
        station.client.post("/api/v1/control/take")
        station.client.post("/api/v1/disarm")
