"""The dashboard a pilot can trust, in Debian's Chromium against a real `gcs run`: DISARM always
one action away (button, Space, gamepad button), the live armed state kept apart from a replay's,
the arm dialog saying what arming will do, trajectories that ask before a jump, the small formats,
and every control reachable at 1920, 1280, 1024, 768 and 390 px, with screenshots."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from gcs.offline.bench.launch import StationProcess
from tests.recording_files import fly_a_dive
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]

WIDTHS = [(1920, 1080), (1280, 800), (1024, 768), (768, 1024), (390, 844)]
#: A fake standard gamepad the page reads through navigator.getGamepads (no pad exists here).
FAKE_PAD = """
window.__pad = { id: "test pad", connected: true, axes: [0, 0, 0, 0],
                 buttons: Array.from({ length: 17 }, () => ({ pressed: false, value: 0 })) };
navigator.getGamepads = () => [window.__pad];
"""


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    s = StationProcess("--recordings", str(tmp_path_factory.mktemp("rec")), time_scale=4.0)
    yield s
    s.stop()


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    """Screenshots of the main states at each width (under the test run's temporary folder)."""
    return tmp_path_factory.mktemp("screenshots")



def release(station):
    c = station.client
    c.post("/api/v1/control/release")
    wait_until(lambda: c.get("/api/v1/control").json()["holder"] is None, "nobody holding control")


def reset(station):
    """Back to live, disarmed, manual, and nobody in control (closed pages let go first)."""
    c = station.client
    def let_go():
        h = c.get("/api/v1/control").json()["holder"]
        return h is None or h["via"] == "rest"

    wait_until(let_go, "closed pages letting go")
    c.post("/api/v1/control/take", json={"name": "test"})
    c.delete("/api/v1/replay")
    c.post("/api/v1/disarm")
    c.put("/api/v1/modes", json={"auto_depth": False, "auto_heading": False})
    c.delete("/api/v1/trajectory")
    release(station)


def command(pg, js: str):
    """A command sent by the page itself (as the dashboard that holds control)."""
    pg.evaluate(f"async () => {{ await {js}; }}")


def open_page(browser, station, width=1500, height=950, pad=False):
    ctx = browser.new_context(viewport={"width": width, "height": height})
    if pad:
        ctx.add_init_script(FAKE_PAD)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(station.page_url("/"))
    expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
    expect(pg.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=10000)
    pg.evaluate("window.gcs.socket.setRate(10)")
    return ctx, pg, errors


def armed(station) -> bool:
    return station.client.get("/api/v1/status").json()["armed"]


def test_disarm_is_one_action_away_during_a_replay(browser, station, shots):
    reset(station)
    dive = fly_a_dive(station, vehicle_seconds=3.0)
    release(station)
    ctx, pg, errors = open_page(browser, station, pad=True)
    try:
        command(pg, "window.gcs.flight._doArm(true)")
        expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "true")
        assert pg.locator("#replay-banner").is_hidden()
        station.client.post("/api/v1/replay", json={"recording": dive})
        expect(pg.locator("#replay-banner")).to_be_visible(timeout=10000)
        # the replayed dive was armed at its start too, but its pill is its own; the live one
        # stays in the status bar, and the arm button's label follows the live vehicle
        expect(pg.locator("#status-replay-armed")).to_be_visible()
        expect(pg.locator("#status-armed")).to_be_visible()
        expect(pg.locator("#status-armed")).to_have_text("ARMED")
        expect(pg.locator("#arm-button")).to_have_text("Disarm")
        # paused, not stale
        expect(pg.locator("#telemetry-stale")).to_have_text("REPLAY PAUSED", timeout=5000)
        assert pg.locator("#telemetry-stale").get_attribute("data-kind") == "paused"
        pg.screenshot(path=str(shots / "replay-live-armed.png"))

        pg.locator("#disarm-button").click()  # 1. the button: one click, no dialog
        wait_until(lambda: not armed(station), "disarmed by the button")
        expect(pg.locator("#disarm-button")).to_be_hidden()
        expect(pg.locator("#status-armed")).to_have_text("DISARMED")

        def arm_then_replay():  # arming is refused during a replay: arm live, then replay again
            station.client.delete("/api/v1/replay")
            expect(pg.locator("#replay-banner")).to_be_hidden(timeout=10000)
            command(pg, "window.gcs.flight._doArm(true)")
            station.client.post("/api/v1/replay", json={"recording": dive})
            expect(pg.locator("#replay-banner")).to_be_visible(timeout=10000)
            expect(pg.locator("#disarm-button")).to_be_visible(timeout=5000)

        arm_then_replay()  # 2. the keyboard: Space
        pg.locator("#replay-banner").click(position={"x": 3, "y": 3})
        pg.keyboard.press("Space")
        wait_until(lambda: not armed(station), "disarmed by Space")

        arm_then_replay()  # 3. the gamepad: button 1 pressed
        pg.evaluate("window.__pad.buttons[1] = { pressed: true, value: 1 }")
        wait_until(lambda: not armed(station), "disarmed by the gamepad")
        pg.evaluate("window.__pad.buttons[1] = { pressed: false, value: 0 }")
        assert pg.evaluate("window.gcs.safety.disarms") == 3

        # each documented in the help overlay
        pg.locator("#help-button").click()
        disarm_rows = pg.locator("#help-overlay .key-disarm")
        expect(disarm_rows).to_have_count(2)
        expect(disarm_rows.first).to_contain_text("Space")
        expect(disarm_rows.last).to_contain_text("button B")
    finally:
        ctx.close()
        reset(station)
    assert errors == []


def test_the_arm_dialog_says_what_arming_does_and_arming_holds_it(browser, station, shots):
    reset(station)
    c = station.client
    c.post("/api/v1/arm")
    c.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    c.put("/api/v1/setpoint", json={"depth_m": 0.5, "yaw_deg": 45.0})
    t0 = c.get("/api/v1/telemetry").json()["t"]
    station.wait_for(lambda s: s["t"] > t0 + 6.0 and abs(s["yaw_deg"] - 45.0) < 0.5)
    c.put("/api/v1/setpoint", json={"depth_m": 0.9, "yaw_deg": 120.0})  # targets then disarm
    c.post("/api/v1/disarm")
    station.wait_for(lambda s: s["depth_m"] < 0.002)  # floated up to the surface, at rest
    release(station)
    ctx, pg, errors = open_page(browser, station)
    try:
        pg.locator("#arm-button").click()
        text = pg.locator("#arm-dialog-text")
        expect(text).to_have_text(re.compile(r"^Holds 0\.00 m and \d{3}°, where the vehicle is now\.$"), timeout=5000)
        expect(pg.locator("#arm-dialog-note")).to_contain_text("No earlier target or trajectory is resumed")
        heading = float(text.get_attribute("data-heading-deg"))
        assert text.inner_text().endswith(f"and {round(heading) % 360:03d}°, where the vehicle is now.")
        assert abs(heading - 120.0) > 30.0, "the heading measured, not the target set before"
        pg.screenshot(path=str(shots / "arm-dialog.png"))
        pg.locator("#arm-confirm").click()
        wait_until(lambda: armed(station), "armed")
        sp = c.get("/api/v1/setpoint").json()
        assert sp["depth_m"] == pytest.approx(0.0, abs=0.005)  # the surface, not the 0.9 m set before
        assert sp["yaw_deg"] == pytest.approx(heading, abs=0.5)  # what the dialog said, not 120°
        # disarming is one action: the same button, no dialog
        pg.locator("#arm-button").click()
        wait_until(lambda: not armed(station), "disarmed by the arm button")
        assert not pg.locator("#arm-dialog").evaluate("d => d.open")
        # manual: no auto mode engaged
        command(pg, "window.gcs.flight.setMode('auto_depth', false)")
        command(pg, "window.gcs.flight.setMode('auto_heading', false)")
        expect(pg.locator("#auto-depth-toggle")).not_to_be_checked(timeout=5000)
        pg.locator("#arm-button").click()
        expect(text).to_have_text("Manual, thrusters neutral: they respond to pilot input only.", timeout=5000)
        pg.locator("#arm-cancel").click()
        assert not armed(station)
    finally:
        ctx.close()
        reset(station)
    assert errors == []


def test_trajectories_start_where_the_vehicle_is_or_ask_before_a_jump(browser, station):
    reset(station)
    c = station.client
    ctx, pg, errors = open_page(browser, station)
    try:
        pg.locator("#tab-trajectory").click()
        pg.locator("#traj-preset-paper").click()
        expect(pg.get_by_test_id("traj-depth-t-0")).to_have_value("5")  # the preset starts later
        pg.locator("#traj-send").click()
        wait_until(lambda: c.get("/api/v1/trajectory").json()["active"], "preset sent without a question")
        tr = c.get("/api/v1/trajectory").json()
        here = c.get("/api/v1/telemetry").json()
        assert tr["depth_m"][0][0] == 0.0 and tr["depth_m"][1] == [5.0, 0.2]
        assert tr["depth_m"][0][1] == pytest.approx(here["depth_ref_m"], abs=0.05)  # from the present reference
        command(pg, "window.gcs.trajectory.cancel()")

        pg.locator("#traj-clear-rows").click()
        pg.locator("#traj-depth-add").click()
        pg.get_by_test_id("traj-depth-t-0").fill("0")
        pg.get_by_test_id("traj-depth-v-0").fill("0.9")
        pg.locator("#traj-send").click()
        dlg = pg.locator("#traj-jump-dialog")
        expect(dlg).to_be_visible()
        now = c.get("/api/v1/telemetry").json()["depth_m"]
        expect(pg.locator("#traj-jump-text")).to_contain_text(re.compile(r"depth \d\.\d\d m → 0\.90 m"))
        shown = float(re.search(r"depth (\d\.\d\d) m", pg.locator("#traj-jump-text").inner_text()).group(1))
        assert shown == pytest.approx(now, abs=0.03)
        pg.locator("#traj-jump-cancel").click()
        expect(pg.locator("#traj-error")).to_contain_text("not sent")
        assert c.get("/api/v1/trajectory").json()["active"] is False
        pg.locator("#traj-send").click()
        pg.locator("#traj-jump-send").click()
        wait_until(lambda: c.get("/api/v1/trajectory").json()["depth_m"] == [[0.0, 0.9]], "sent after the question")
    finally:
        ctx.close()
        reset(station)
    assert errors == []


def test_one_heading_format_units_and_time_ticks(browser, station):
    reset(station)
    ctx, pg, errors = open_page(browser, station)
    try:
        command(pg, "window.gcs.flight._doArm(true)")
        command(pg, "window.gcs.flight.setMode('auto_heading', true)")
        command(pg, "window.gcs.flight.setSetpoint({ yaw_deg: 359.6 })")  # wraps to -0.4°
        expect(pg.locator("#auto-heading-target")).to_have_text("→ 000°", timeout=5000)
        command(pg, "window.gcs.flight.setSetpoint({ yaw_deg: -90 })")
        expect(pg.locator("#auto-heading-target")).to_have_text("→ 270°", timeout=5000)
        expect(pg.locator("#heading-readout")).to_have_text(re.compile(r"^\d{3}°$"))
        expect(pg.locator("#depth-readout")).to_have_text(re.compile(r"^-?\d\.\d{3} m$"))
        expect(pg.locator("#auto-depth-target")).to_have_text("—")  # manual depth: no target acts
        command(pg, "window.gcs.flight.setMode('auto_depth', true)")
        expect(pg.locator("#auto-depth-target")).to_have_text(re.compile(r"^→ \d\.\d\d m$"), timeout=5000)
        assert re.fullmatch(r"\d{3}°", pg.locator("#compass .cp-readout").text_content())
        # the charts' own tick formatters: time with one decimal where a tick needs it, and
        # headings as headings
        ticks = pg.evaluate("""() => {
          const [depth, yaw] = window.gcs.charts.charts;
          const time = depth.u.axes[0].values;
          return { t: time(depth.u, [61.5, 62, 62.5]), w: time(depth.u, [40, 45, 50]),
                   yaw: yaw.u.axes[1].values(yaw.u, [-90, 0, 90, 180, 359.7]) };
        }""")
        assert ticks == {"t": ["1:01.5", "1:02.0", "1:02.5"], "w": ["40 s", "45 s", "50 s"],
                         "yaw": ["270°", "000°", "090°", "180°", "000°"]}
        chips = pg.locator("#chart-thrust .chip-val").all_text_contents()
        assert len(chips) == 6 and all(re.fullmatch(r"-?\d+ N", t) for t in chips), chips
    finally:
        ctx.close()
        reset(station)
    assert errors == []


#: Every control, by id: (id, tab to open first or None). Checkboxes are hit-tested on their
#: visible switch.
CONTROLS = [
    ("status-armed", None), ("disarm-button", None), ("status-link", None), ("status-ws", None),
    ("status-alarms", None), ("dive-log-link", None), ("help-button", None), ("role-badge", None),
    ("control-holder", None), ("arm-button", None), ("auto-depth-toggle", None), ("auto-heading-toggle", None),
    ("auto-depth-target", None), ("auto-heading-target", None), ("setpoint-depth", None),
    ("setpoint-depth-send", None), ("setpoint-yaw", None), ("setpoint-yaw-send", None), ("input-scale", None),
    ("alarm-panel", None), ("alarm-sound", None), ("depth-gauge", None), ("depth-readout", None),
    ("depth-range", None), ("compass", None), ("heading-readout", None), ("attitude", None),
    ("chart-window", None), ("chart-pause", None), ("chart-depth", None), ("chart-thrust", None),
    ("viewer-reload", None), ("viewer-open", None), ("tab-gains", None), ("tab-trajectory", None),
    ("tab-disturbance", None), ("gains-axis-depth", "gains"), ("gains-axis-yaw", "gains"),
    ("gains-preset-case1", "gains"), ("gains-preset-case2", "gains"), ("gain-depth-b_p", "gains"),
    ("gain-depth-b_p-slider", "gains"), ("gain-depth-apply", "gains"), ("gain-depth-revert", "gains"),
    ("traj-preset-paper", "trajectory"), ("traj-clear-rows", "trajectory"), ("traj-send", "trajectory"),
    ("traj-cancel", "trajectory"), ("traj-depth-add", "trajectory"), ("traj-yaw-add", "trajectory"),
    ("dist-buoyancy", "disturbance"), ("dist-preset-float", "disturbance"), ("dist-current-z", "disturbance"),
    ("dist-apply", "disturbance"), ("dist-clear", "disturbance"),
]

#: In the page: scroll the element into view; is it inside the viewport horizontally, and is it
#: (or its visible switch) what a click at its centre hits?
REACHABLE = """(id) => {
  let node = document.getElementById(id);
  if (!node) return "missing";
  if (node.type === "checkbox" && node.closest(".switch")) node = node.closest(".switch");
  node.scrollIntoView({ block: "center", inline: "nearest" });
  const r = node.getBoundingClientRect();
  if (r.width < 1 || r.height < 1) return `not visible (${r.width}x${r.height})`;
  const W = window.innerWidth, H = window.innerHeight;
  if (r.left < -0.5 || r.right > W + 0.5) return `off-screen x ${r.left}..${r.right} of ${W}`;
  if (r.top < -0.5 || (r.bottom > H + 0.5 && r.height < H)) return `off-screen y ${r.top}..${r.bottom}`;
  const cx = Math.min(r.left + r.width / 2, W - 1);
  const cy = Math.min(Math.max(r.top + Math.min(r.height, H) / 2, 0), H - 1);
  const hit = document.elementFromPoint(cx, cy);
  const mine = hit && (hit === node || node.contains(hit) || hit.contains(node));
  if (!mine) return `covered by ${hit ? hit.outerHTML.slice(0, 80) : "nothing"}`;
  return "ok";
}"""

EXTRA_TABS = """() => {
  // three more tabs, as other features add them (one tab button and one panel each)
  const nav = document.querySelector(".tools .tabs");
  for (const name of ["Tuning", "Model", "Mission"]) {
    const b = document.createElement("button");
    b.className = "tab"; b.setAttribute("role", "tab"); b.id = `tab-x-${name.toLowerCase()}`; b.textContent = name;
    nav.append(b);
  }
}"""


@pytest.mark.parametrize("width,height", WIDTHS, ids=[f"{w}px" for w, _ in WIDTHS])
def test_every_control_is_reachable(browser, station, shots, width, height):
    reset(station)
    ctx, pg, errors = open_page(browser, station, width, height)
    try:
        command(pg, "window.gcs.flight._doArm(true)")  # DISARM shows while armed
        expect(pg.locator("#disarm-button")).to_be_visible(timeout=5000)
        expect(pg.locator("#tab-disturbance")).to_be_visible(timeout=5000)  # simulated station
        expect(pg.locator("#gains-editor-depth")).to_have_attribute("data-loaded", "true", timeout=15000)
        pg.evaluate("window.scrollTo(0, 0)")
        pg.screenshot(path=str(shots / f"dashboard-{width}.png"))
        pg.screenshot(path=str(shots / f"dashboard-{width}-full.png"), full_page=True)
        assert pg.evaluate("document.documentElement.scrollWidth") <= width, "no horizontal scrolling"
        problems = {}
        for cid, tab in CONTROLS:
            if tab:
                pg.locator(f"#tab-{tab}").click()
            r = pg.evaluate(REACHABLE, cid)
            if r != "ok":
                problems[cid] = r
        assert problems == {}, f"at {width} px: {problems}"
        # DISARM stays in sight wherever the page is scrolled (the status bar sticks)
        pg.evaluate("window.scrollTo(0, document.body.scrollHeight)")
        box = pg.locator("#disarm-button").bounding_box()
        assert box and 0 <= box["y"] and box["y"] + box["height"] <= height
        # priority order when the columns stack: flight, alarms, then instruments, charts, 3D, editors
        tops = pg.evaluate("""() => ['.flight', '#alarm-panel', '.instruments', '.charts-card', '.viewer', '.tools']
            .map((s) => document.querySelector(s).getBoundingClientRect().top + window.scrollY)""")
        if width < 768:
            assert tops == sorted(tops), tops
        elif width < 1280:
            assert tops[0] < tops[1] < tops[3] < tops[4] and tops[2] < tops[3], tops
        pg.evaluate(EXTRA_TABS)  # more tabs: all still reachable
        for cid in ["tab-gains", "tab-trajectory", "tab-disturbance", "tab-x-tuning", "tab-x-model", "tab-x-mission"]:
            assert pg.evaluate(REACHABLE, cid) == "ok", cid
        pg.locator("#tab-trajectory").click()
        pg.screenshot(path=str(shots / f"dashboard-{width}-trajectory-tab.png"), full_page=True)
    finally:
        ctx.close()
        reset(station)
    assert errors == []
    assert (shots / f"dashboard-{width}.png").stat().st_size > 10_000


def test_the_dive_log_aligns_its_columns_shows_units_and_can_disarm(browser, station, shots):
    reset(station)
    fly_a_dive(station, vehicle_seconds=2.0)
    fly_a_dive(station, vehicle_seconds=1.0)
    station.client.post("/api/v1/arm")  # a live vehicle armed while the pilot reads the log
    release(station)
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = ctx.new_page()
    try:
        pg.goto(f"{station.url}/dives.html?token={station.token}")
        cards = pg.locator("article.dive")
        wait_until(lambda: cards.count() >= 2, "two dives listed")
        # dives this short may be folded away as trivial ones: every card shown, for the columns
        toggle = pg.locator("#dives-short-toggle")
        if toggle.is_visible():
            toggle.click()
        wait_until(lambda: pg.locator("article.dive:visible").count() == cards.count(), "every dive shown")

        def value(label):
            return cards.nth(1).locator(f'[data-stat="{label}"] .dive-stat-value')

        expect(value("INT z")).to_have_text(re.compile(r"^\d+ N$"), timeout=10000)
        expect(value("INT ψ")).to_have_text(re.compile(r"^\d+\.\d N·m$"))
        expect(value("Max depth")).to_have_text(re.compile(r"^\d\.\d\d m$"))
        lefts = pg.evaluate("""() => [...document.querySelectorAll('article.dive')].map((card) =>
            [...card.querySelectorAll('.dive-stat')]
              .map((s) => [s.dataset.stat, Math.round(s.getBoundingClientRect().left)]))""")
        assert len({len(c) for c in lefts}) == 1 and all(c == lefts[0] for c in lefts), lefts
        pg.screenshot(path=str(shots / "dive-log.png"), full_page=True)
        expect(pg.locator("#status-armed")).to_have_text("ARMED", timeout=5000)
        pg.locator("#disarm-button").click()
        wait_until(lambda: not armed(station), "disarmed from the dive log")
        expect(pg.locator("#disarm-button")).to_be_hidden(timeout=5000)
    finally:
        ctx.close()
        reset(station)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """`gcs run` flying `gcs device`: killing the device is a critical alarm that clears when a
    new one comes back."""
    from tests.device_process import DeviceProcess

    path = str(tmp_path_factory.mktemp("pty") / "vehicle")
    dev = DeviceProcess("--initial-depth", "0.3", symlink=path)
    st = StationProcess("--link", f"serial:{path}", time_scale=1.0)
    r = {"path": path, "device": dev, "station": st}
    yield r
    st.stop()
    r["device"].stop()


@pytest.mark.slow
def test_a_critical_alarm_stays_on_the_panel_until_acknowledged(browser, rig, shots):
    from tests.device_process import DeviceProcess

    station = rig["station"]
    wait_until(lambda: station.client.get("/api/v1/status").json()["link"]["ok"], "link up")
    station.client.post("/api/v1/alarms/ack", json={})
    ctx, pg, errors = open_page(browser, station)
    octx = browser.new_context(viewport={"width": 390, "height": 844})
    obs = octx.new_page()
    try:
        obs.goto(f"{station.url}/?token={station.observer_token}")
        expect(obs.locator("#role-badge")).to_have_attribute("data-role", "observer", timeout=15000)
        pg.locator("#alarm-sound").check()
        rig["device"].kill()
        for page in (pg, obs):
            expect(page.get_by_test_id("alarm-row-link_lost")).to_have_attribute(
                "data-severity", "critical", timeout=15000)
        rig["device"] = DeviceProcess("--initial-depth", "0.3", symlink=rig["path"])
        wait_until(lambda: station.client.get("/api/v1/status").json()["link"]["ok"], "link back")
        # cleared on the station, still on the panel, waiting for a pilot
        row = pg.get_by_test_id("alarm-row-link_lost")
        expect(row).to_have_attribute("data-active", "false", timeout=10000)
        expect(row).to_have_attribute("data-needs-ack", "true")
        expect(row).to_contain_text("cleared")
        expect(pg.locator("#alarm-panel")).to_have_attribute("data-unacked", re.compile(r"[1-9]"))
        # the status bar agrees with the panel: the cleared alarm is listed there too, until acknowledged
        chip = pg.locator("#status-alarms [data-code=link_lost]")
        expect(chip).to_have_attribute("data-severity", "critical", timeout=5000)
        expect(chip).to_contain_text("cleared: acknowledge")
        expect(pg.locator("#status-alarms .alarm-none")).to_have_count(0)
        wait_until(lambda: int(pg.locator("#alarm-sound").get_attribute("data-beeps")) >= 1, "an audible alert")
        expect(obs.get_by_test_id("alarm-row-link_lost")).to_have_attribute("data-active", "false", timeout=10000)
        assert obs.get_by_test_id("alarm-ack-link_lost").count() == 0, "observers cannot acknowledge"
        pg.locator(".alarm-history-box summary").click()
        expect(pg.locator("#alarm-history")).to_contain_text("link_lost raised")
        expect(pg.locator("#alarm-history")).to_contain_text("link_lost cleared")
        pg.screenshot(path=str(shots / "alarm-waiting-1500.png"))
        obs.screenshot(path=str(shots / "alarm-waiting-observer-390.png"), full_page=True)
        pg.get_by_test_id("alarm-ack-link_lost").click()
        for page in (pg, obs):
            expect(page.get_by_test_id("alarm-row-link_lost")).to_have_count(0, timeout=10000)
        expect(pg.locator("#alarm-history")).to_contain_text("link_lost acknowledged", timeout=5000)
        expect(pg.locator("#alarm-panel")).to_have_attribute("data-unacked", "0")
        expect(pg.locator("#status-alarms [data-code=link_lost]")).to_have_count(0, timeout=5000)
        beeps = int(pg.locator("#alarm-sound").get_attribute("data-beeps"))
        pg.evaluate("window.gcs.alarms._beepIfWaiting()")  # the alert's next period: silent now
        assert int(pg.locator("#alarm-sound").get_attribute("data-beeps")) == beeps
    finally:
        ctx.close()
        octx.close()
    assert errors == []
