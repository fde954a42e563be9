"""The dashboard end to end: a real `gcs run`, Debian's Chromium driven by Playwright."""

import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.pages import arm_and_hold_depth, new_page, nobody_holds_control, open_dashboard
from tests.stations import running
from tests.waiting import wait_until

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"

pytestmark = [pytest.mark.browser, pytest.mark.station]


@pytest.fixture(scope="module")
def station():
    """The module's station, without the 3D view: on this machine's software WebGL an embedded
    view takes the CPU the page needs (its websocket then drops and the readout goes stale),
    and what these tests check is the controls, the readouts and the lease. The 3D view has a
    station of its own (:func:`station_3d`)."""
    yield from running(view=False, time_scale=10.0)


@pytest.fixture()
def station_3d():
    """A station with the 3D view, for the test of the view itself (stopped after it)."""
    yield from running(view=True, time_scale=10.0)


@pytest.fixture()
def page(browser, station):
    with new_page(browser) as pg:
        open_dashboard(pg, station)
        yield pg


def readout_m(page) -> float:
    return float(re.match(r"\s*(-?[\d.]+)", page.locator("#depth-readout").inner_text()).group(1))



#: In the page: has a telemetry sample newer than ``seq0`` arrived?
NEWER_SAMPLE = "(seq0) => window.gcs.store.latest && window.gcs.store.latest.seq > seq0"
#: In the page: does the depth readout show ``[target, tol]`` metres, within the tolerance?
READOUT_AT = """([target, tol]) => {
  const m = /^\\s*(-?[\\d.]+)/.exec(document.getElementById("depth-readout").textContent);
  return m !== null && Math.abs(Number(m[1]) - target) <= tol;
}"""


def test_page_loads_and_the_numbers_move(page):
    t0 = page.locator("#status-time").inner_text()
    expect(page.locator("#status-link")).to_have_attribute("data-ok", "true")
    expect(page.locator("#status-time")).not_to_have_text(t0, timeout=5000)
    seq0 = page.evaluate("window.gcs.store.latest.seq")
    page.wait_for_function(NEWER_SAMPLE, arg=seq0, timeout=30000)  # a newer sample is shown
    # a clean first screen: no critical alarm on the panel or the status bar (a first tick that
    # compiled a kernel was a critical loop stall here: tests/test_control_process.py); a
    # warning, a late tick on a loaded machine, may come and go
    assert page.locator("#alarm-panel [data-severity=critical]").count() == 0
    assert page.locator("#status-alarms [data-severity=critical]").count() == 0
    # this station runs with --no-view: its card says so (it waited for a status that had come)
    no_view = re.compile(r"without a 3D view \(started with --no-view\)")
    expect(page.locator("#viewer-placeholder")).to_have_text(no_view)
    expect(page.locator("#viewer-start")).to_be_hidden()


@pytest.fixture()
def station_2d():
    """A fresh station of its own for the settling test (stopped after it), so that it starts
    from rest whatever the tests before it left."""
    yield from running(view=False, time_scale=10.0)


@pytest.mark.slow
def test_auto_depth_settles_at_the_setpoint(browser, station_2d):
    station = station_2d
    with new_page(browser) as page:
        open_dashboard(page, station)
        arm_and_hold_depth(page, 0.5, timeout_ms=5000)
        # the vehicle settles on vehicle time, then the page shows it
        station.wait_for(lambda s: s["auto_depth"] and abs(s["depth_m"] - 0.5) <= 0.002, timeout=60)
        page.wait_for_function(READOUT_AT, arg=[0.5, 0.005], timeout=20000)
        # settled: a further 5 s of vehicle time later it is still there
        t_settled = station.client.get("/api/v1/telemetry").json()["t"]
        station.wait_for(lambda s: s["t"] > t_settled + 5.0)
        page.wait_for_function(NEWER_SAMPLE, arg=page.evaluate("window.gcs.store.latest.seq"), timeout=10000)
        assert readout_m(page) == pytest.approx(0.5, abs=0.005)
        api = station.client.get("/api/v1/telemetry").json()
        assert api["auto_depth"] is True and api["depth_ref_m"] == 0.5
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "dashboard.png"))


@pytest.mark.slow
def test_editing_a_gain_changes_the_station(page, station):
    # the editor shows the station's gains once they are loaded: edit after that, not before
    expect(page.locator("#gains-editor-depth")).to_have_attribute("data-loaded", "true", timeout=15000)
    field = page.locator("#gain-depth-b_p")
    field.fill("25")
    page.locator("#gain-depth-apply").click()
    wait_until(lambda: station.client.get("/api/v1/gains").json()["depth"]["b_p"] == 25.0,
               "the new gain reaching the station")
    # an invalid value is refused in the page, and the station keeps its gain
    page.locator("#gain-depth-mu_p").fill("1.5")
    page.locator("#gain-depth-apply").click()
    expect(page.locator("#gain-depth-mu_p-error")).to_contain_text("[0, 1]")
    assert station.client.get("/api/v1/gains").json()["depth"]["mu_p"] == 0.1
    page.locator("#gains-preset-case2").click()
    expect(page.locator("#gains-preset-case2")).to_have_attribute("aria-pressed", "true")


def test_a_gain_typed_before_the_station_answers_is_kept(browser, station):
    """The editor can be typed into before GET /gains has answered (a slow link): the answer
    fills the other fields and leaves the typed one as typed, not yet applied."""
    nobody_holds_control(station)
    ctx = browser.new_context(viewport={"width": 1500, "height": 950})
    pg = ctx.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    held, released = [], []
    # hold back every GET /gains (the first load and the editor's 5 s poll) until released
    pg.route("**/api/v1/gains", lambda route: route.continue_() if released else held.append(route))
    try:
        pg.goto(station.page_url("/"))
        field = pg.locator("#gain-depth-b_p")
        expect(field).to_be_editable(timeout=15000)
        while not held:  # the page's first GET /gains, held back
            pg.wait_for_timeout(50)
        expect(pg.locator("#gains-editor-depth")).not_to_have_attribute("data-loaded", "true")
        field.fill("33")
        released.append(True)
        for route in held:
            route.continue_()
        expect(pg.locator("#gains-editor-depth")).to_have_attribute("data-loaded", "true", timeout=30000)
        station_gains = station.client.get("/api/v1/gains").json()["depth"]
        expect(field).to_have_value("33")
        # the fields not typed in show the station's values
        assert float(pg.locator("#gain-depth-mu_p").input_value()) == station_gains["mu_p"]
        assert float(pg.locator("#gain-depth-b_d").input_value()) == station_gains["b_d"]
        assert station_gains["b_p"] != 33.0  # typed, not applied
    finally:
        ctx.close()
    assert errors == [], f"page errors: {errors}"


@pytest.mark.slow
def test_keyboard_input_is_live_then_stale(page):
    # armed: disarmed, held input acts on nothing and says so ("held", tests/test_formats_browser.py)
    page.locator("#arm-button").click()
    page.locator("#arm-confirm").click()
    expect(page.locator("#status-armed")).to_have_attribute("data-armed", "true", timeout=10000)
    try:
        page.locator("body").click(position={"x": 5, "y": 5})
        page.keyboard.down("KeyW")
        expect(page.locator("#input-indicator")).to_have_attribute("data-state", "live", timeout=3000)
        page.keyboard.up("KeyW")
        expect(page.locator("#input-indicator")).not_to_have_attribute("data-state", "live", timeout=5000)
    finally:
        page.locator("#arm-button").click()  # "Disarm", at once
        expect(page.locator("#status-armed")).to_have_attribute("data-armed", "false", timeout=10000)


@pytest.mark.slow
def test_the_3d_view_renders_a_canvas(browser, station_3d):
    """This browser draws WebGL in software (SwiftShader, the GPU disabled): the view waits for
    the pilot's "Show 3D view", runs, is unloaded while its card is out of sight and comes back
    with it; the choice outlives a reload."""
    with new_page(browser) as page:
        open_dashboard(page, station_3d)
        body = page.locator(".viewer-body")
        view_src = f"/view3d/?token={station_3d.token}"
        assert re.search(r"swiftshader|none", body.get_attribute("data-renderer") or "", re.I)
        paused = re.compile(r"^3D view paused: this browser draws 3D in software")
        expect(page.locator("#viewer-placeholder")).to_have_text(paused)
        expect(body).to_have_attribute("data-paused", "true")
        assert page.locator("#viewer-frame").get_attribute("src") is None
        page.locator("#viewer-start").click()
        see_the_3d_view(page, station_3d)
        expect(body).to_have_attribute("data-paused", "false")
        # out of sight (its card hidden): unloaded after 2 s, with the reason shown
        page.evaluate("document.querySelector('.card.viewer').style.display = 'none'")
        page.wait_for_function("document.getElementById('viewer-frame').getAttribute('src') === null", timeout=10000)
        page.evaluate("document.querySelector('.card.viewer').style.display = ''")
        expect(page.locator("#viewer-frame")).to_have_attribute("src", view_src, timeout=20000)
        page.reload()
        expect(page.locator("#viewer-frame")).to_have_attribute("src", view_src, timeout=20000)
        expect(page.locator("#viewer-start")).to_be_hidden()
        # on the whole screen, the frame refitted to it, and back
        page.locator("#viewer-fullscreen").click()
        page.wait_for_function("document.fullscreenElement === document.querySelector('.viewer-body')", timeout=5000)
        wait_until(lambda: page.locator("#viewer-frame").bounding_box()["width"] >= 1400,
                   "the frame filling the screen")
        page.evaluate("document.exitFullscreen()")
        page.wait_for_function("document.fullscreenElement === null", timeout=5000)


def see_the_3d_view(page, station):
    frame = page.locator("#viewer-frame")
    expect(frame).to_be_visible(timeout=20000)
    # the station's own port and token, not viser's port: viser listens on loopback only
    assert frame.get_attribute("src") == f"/view3d/?token={station.token}"
    canvas = page.frame_locator("#viewer-frame").locator("canvas").first
    expect(canvas).to_be_visible(timeout=20000)
    box = canvas.bounding_box()
    assert box["width"] > 100 and box["height"] > 100
    # connected through the relay: the viewer's own "Follow vehicle" (in viser's panel, folded
    # away in the dashboard) comes only over viser's websocket, once this browser's camera reached it
    view = page.frame_locator("#viewer-frame")
    # clicked where it is, without waiting for it to be "stable": Playwright would first wait for
    # two animation frames with the title in place, and software WebGL under load can hold the
    # frames back past any timeout; what is tested is what viser's panel then shows
    view.get_by_text("Vehicle 3D").click(force=True)
    expect(view.get_by_text("Follow vehicle")).to_be_visible(timeout=60000)
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "dashboard-3d.png"))


def open_page(browser, url):
    """A second (or third) dashboard. It asks for 4 samples per second of vehicle time: these
    tests are about roles and the control lease, and two dashboards drawing 200 samples a
    second each, with their 3D views, would make them tests of this 2-core machine's speed."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 950})
    pg = ctx.new_page()
    pg.goto(url)
    expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
    pg.evaluate("window.gcs.socket.setRate(4)")
    return ctx, pg


@pytest.mark.slow
def test_an_observer_sees_but_cannot_command(browser, station):
    ctx, pg = open_page(browser, f"{station.url}/?token={station.observer_token}")
    try:
        expect(pg.locator("#role-badge")).to_have_attribute("data-role", "observer")
        expect(pg.locator("#arm-button")).to_be_disabled()
        expect(pg.locator("#auto-depth-toggle")).to_be_disabled()
        assert "token=" not in pg.url  # the token left the address bar
        seq0 = pg.evaluate("window.gcs.store.latest.seq")
        pg.wait_for_function(NEWER_SAMPLE, arg=seq0, timeout=30000)  # but the numbers move
    finally:
        ctx.close()


@pytest.mark.slow
def test_a_second_pilot_takes_control_and_the_first_is_told(browser, station):
    nobody_holds_control(station)
    ctx_a, a = open_page(browser, station.page_url("/"))
    ctx_b, b = open_page(browser, station.page_url("/"))
    try:
        expect(a.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=5000)
        # b has its websocket's hello (its client id), and it is told someone else holds control
        b.wait_for_function("() => window.gcs.auth.clientId !== null", timeout=15000)
        expect(b.locator("#control-holder")).to_have_attribute("data-you-hold", "false", timeout=5000)
        expect(b.locator("#arm-button")).to_be_disabled()
        b.locator("#take-control").click()
        b.locator("#take-confirm").click()
        expect(b.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=5000)
        expect(a.locator("#control-holder")).to_have_attribute("data-you-hold", "false", timeout=5000)
        expect(a.locator("#arm-button")).to_be_disabled()
        expect(b.locator("#arm-button")).to_be_enabled()
        ARTIFACTS.mkdir(exist_ok=True)
        a.screenshot(path=str(ARTIFACTS / "dashboard-control-taken.png"))
    finally:
        ctx_a.close()
        ctx_b.close()


def test_a_depth_target_below_the_pool_floor_is_refused_naming_the_floor(page, station):
    """The simulated pool's floor is at 1.2 m: 2.00 m is refused on the page, saying why, and the
    station's set-point does not move; the station itself refuses it the same way."""
    before = station.client.get("/api/v1/setpoint").json()["depth_m"]
    expect(page.locator("#setpoint-depth")).to_have_attribute("max", "1.1", timeout=5000)
    page.locator("#setpoint-depth").fill("2.00")
    page.locator("#setpoint-depth-send").click()
    expect(page.locator("#setpoint-error")).to_have_text(
        "depth 2 m is outside [0, 1.1] m: below the floor at 1.2 m (targets stay 0.1 m above it)")
    expect(page.locator("#setpoint-depth")).to_have_class(re.compile(r"\binvalid\b"))
    assert station.client.get("/api/v1/setpoint").json()["depth_m"] == before
    station.client.post("/api/v1/control/take")
    r = station.client.put("/api/v1/setpoint", json={"depth_m": 2.0})
    assert r.status_code == 422 and "below the floor at 1.2 m" in r.json()["detail"][0]["msg"]

