"""One time base and one heading format on the dashboard, and nothing shown as acting that does
not: in Debian's Chromium against a real `gcs run` (one station for the module, at real time:
nothing here waits on vehicle time, and a faster world only costs the two cores more). After a
disarm the references and errors read "—" and the auto modes say "on arm"; held pilot input on
an axis its auto mode holds says so and leaves its bar at 0; a yaw waypoint of -45 reads 315°;
an alarm row shows vehicle time, the wall clock in its title."""

from __future__ import annotations

import math
import re
import time

import pytest
from playwright.sync_api import expect

from tests.pages import arm_and_hold_depth, new_page, open_dashboard
from tests.stations import reset, running
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=1.0)


@pytest.fixture()
def pg(browser, station):
    """The pilot dashboard holding control on a station put back as a new test expects it, in
    UTC (a wall clock on hover is then the one worked out here), and put back after."""
    put_back(station)
    with new_page(browser, timezone_id="UTC") as page:
        open_page(page, station)
        yield page
    put_back(station)


def chip(pg, chart: str, series: str):
    """A chart's readout of its newest value (the chip titled with the series' label)."""
    return pg.locator(f"#{chart} .chip[title='{series}'] .chip-val")


def vehicle_time(t: float) -> str:
    """Vehicle time as the charts write it, worked out here: whole seconds, "42 s", "m:ss", "h:mm:ss"."""
    r = math.floor(t + 0.5)
    if r < 60:
        return f"{r} s"
    if r < 3600:
        return f"{r // 60}:{r % 60:02d}"
    return f"{r // 3600}:{r % 3600 // 60:02d}:{r % 60:02d}"


def put_back(station) -> None:
    """Disarmed, manual, no trajectory, no alarm waiting. Control is taken first, from whoever
    holds it (a closed page's lease is kept a while for it to come back)."""
    c = station.client
    assert c.post("/api/v1/control/take", json={"name": "test"}).status_code == 200
    reset(c)
    c.post("/api/v1/alarms/ack", json={})


def open_page(pg, station) -> None:
    """The pilot dashboard holding control, fed 10 samples a second (what the page draws does
    not need more, and the module's Chromium then costs less of the two cores)."""
    open_dashboard(pg, station)
    pg.evaluate("window.gcs.socket.setRate(10)")


def arm(pg):
    expect(pg.locator("#arm-button")).to_have_text("Arm")
    pg.locator("#arm-button").click()
    pg.locator("#arm-confirm").click()
    expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "true", timeout=10000)


def test_after_disarming_no_reference_or_error_shows_and_the_modes_wait_for_arming(pg, station):
    c = station.client
    arm_and_hold_depth(pg, 0.3)
    pg.locator("#auto-heading-toggle").check()
    depth_row = pg.locator(".mode-row", has=pg.locator("#auto-depth-toggle"))
    heading_row = pg.locator(".mode-row", has=pg.locator("#auto-heading-toggle"))
    expect(pg.locator("#auto-depth-target")).to_have_text("→ 0.30 m", timeout=10000)
    expect(pg.locator("#auto-heading-target")).to_have_text(re.compile(r"^→ \d{3}°$"))
    for row in (depth_row, heading_row):
        expect(row).to_have_class(re.compile(r"\bon\b"))
    # while the loops act, the charts' readouts of the references and errors are numbers
    expect(chip(pg, "chart-depth", "ref")).to_have_text("0.300 m", timeout=10000)
    expect(chip(pg, "chart-errors", "depth err")).to_have_text(re.compile(r"^-?\d\.\d{3} m$"))
    expect(chip(pg, "chart-errors", "yaw err")).to_have_text(re.compile(r"^-?\d+\.\d°$"))

    pg.locator("#arm-button").click()  # "Disarm": at once
    expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "false", timeout=10000)
    for target in ("#auto-depth-target", "#auto-heading-target"):
        expect(pg.locator(target)).to_have_text("—", timeout=5000)
    for chart, series in (("chart-depth", "ref"), ("chart-yaw", "ref"),
                          ("chart-errors", "depth err"), ("chart-errors", "yaw err")):
        expect(chip(pg, chart, series)).to_have_text("—", timeout=5000)
    expect(pg.locator("#depth-gauge .dg-target")).to_have_attribute("visibility", "hidden")
    # the station keeps both modes while disarmed and engages them on arming: the switches
    # say so, and are not lit as holding
    modes = c.get("/api/v1/modes").json()
    assert modes == {"auto_depth": True, "auto_heading": True}
    for row, words in ((depth_row, "#auto-depth-state"), (heading_row, "#auto-heading-state")):
        expect(row).to_have_attribute("data-state", "on-arm")
        expect(row).not_to_have_class(re.compile(r"\bon\b"))
        expect(pg.locator(words)).to_have_text("on arm")
    # the station's modes, not the page's memory: turned off elsewhere, the page follows
    c.post("/api/v1/control/take", json={"name": "elsewhere"})
    assert c.put("/api/v1/modes", json={"auto_depth": False, "auto_heading": False}).status_code == 200
    for row, words in ((depth_row, "#auto-depth-state"), (heading_row, "#auto-heading-state")):
        expect(row).to_have_attribute("data-state", "off", timeout=5000)
        expect(pg.locator(words)).to_have_text("manual")
    expect(pg.locator("#auto-depth-toggle")).not_to_be_checked()
    expect(pg.locator("#auto-heading-toggle")).not_to_be_checked()


def test_input_that_cannot_act_says_why_and_its_bar_stays_at_zero(pg, station):
    c = station.client
    arm(pg)
    pg.locator("#auto-heading-toggle").check()
    wait_until(lambda: c.get("/api/v1/modes").json()["auto_heading"], "auto heading on")
    heading_row = pg.locator(".mode-row", has=pg.locator("#auto-heading-toggle"))
    expect(heading_row).to_have_class(re.compile(r"\bon\b"))
    # a heading set-point typed as -45 is the heading 315, and the field says so once taken
    pg.locator("#setpoint-yaw").fill("-45")
    pg.locator("#setpoint-yaw-send").click()
    expect(pg.locator("#setpoint-yaw")).to_have_value("315", timeout=5000)
    expect(pg.locator("#auto-heading-target")).to_have_text("→ 315°", timeout=5000)
    ind = pg.locator("#input-indicator")
    yaw_bar, surge_bar = pg.locator("#input-bar-yaw"), pg.locator("#input-bar-surge")
    pg.locator("body").click(position={"x": 5, "y": 5})
    pg.keyboard.down("KeyD")
    expect(ind).to_have_attribute("data-state", "held", timeout=3000)
    expect(ind).to_have_text("YAW HELD BY AUTO HEADING")
    expect(ind).to_have_attribute("data-why", "yaw held by auto heading")
    expect(yaw_bar).to_have_attribute("data-held", "yaw held by auto heading")
    for _ in range(5):  # held for a while (ten ticks of the page's 20 Hz), the bar never moved
        assert yaw_bar.get_attribute("data-value") == "0.00"
        assert yaw_bar.evaluate("b => b.getBoundingClientRect().width") == 0
        pg.wait_for_timeout(100)
    expect(heading_row).to_have_attribute("data-state", "holding")
    expect(pg.locator("#auto-heading-state")).to_have_text("holding")
    # surge acts beside it: live, and only the yaw bar held
    pg.keyboard.down("KeyW")
    expect(ind).to_have_attribute("data-state", "live", timeout=3000)
    expect(ind).to_have_text("INPUT LIVE · YAW HELD")
    expect(surge_bar).to_have_attribute("data-value", "0.50")
    assert yaw_bar.get_attribute("data-value") == "0.00"
    pg.keyboard.up("KeyD")
    pg.keyboard.up("KeyW")
    expect(ind).to_have_attribute("data-state", "none", timeout=3000)
    pg.locator("#arm-button").click()  # "Disarm"
    expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "false", timeout=5000)
    pg.keyboard.down("KeyW")
    expect(ind).to_have_attribute("data-state", "held", timeout=3000)
    expect(ind).to_have_text("DISARMED: INPUT NOT APPLIED")
    expect(surge_bar).to_have_attribute("data-value", "0.00")
    pg.keyboard.up("KeyW")


def test_a_yaw_waypoint_of_minus_45_reads_315_and_is_sent_as_typed(pg, station):
    c = station.client
    pg.locator("#tab-trajectory").click()
    pg.locator("#traj-clear-rows").click()
    pg.locator("#traj-yaw-add").click()
    pg.locator("#traj-yaw-add").click()  # rows at 0 s and 5 s, both 0
    pg.get_by_test_id("traj-yaw-t-0").fill("2")  # later than now: no jump to confirm
    pg.get_by_test_id("traj-yaw-v-1").fill("-45")
    expect(pg.get_by_test_id("traj-yaw-h-0")).to_have_text("000°")
    expect(pg.get_by_test_id("traj-yaw-h-1")).to_have_text("315°")
    expect(pg.locator("#traj-preview")).to_have_attribute("data-labels-yaw", "000° 315°")
    pg.locator("#traj-send").click()
    # -45 is a turn to the left, sent as typed; 315 would have been the long way round
    wait_until(lambda: c.get("/api/v1/trajectory").json()["active"], "the trajectory running")
    rows = c.get("/api/v1/trajectory").json()["yaw_deg"]
    assert rows[-1][1] == -45.0 and all(v != 315.0 for _, v in rows)


def test_an_alarm_row_shows_vehicle_time_with_the_wall_clock_in_its_title(pg, station):
    c = station.client
    arm(pg)
    t0 = c.get("/api/v1/telemetry").json()["t"]
    # one input message that commands surge, then none: stale after 0.5 s, a warning alarm
    pg.evaluate("window.gcs.socket.send({ type: 'input', surge: 0.5, sway: 0, heave: 0, yaw: 0 })")
    # the row as drawn, with the alarm the page drew it from (read at once: a warning leaves
    # the panel when it clears)
    shown = pg.wait_for_function("""() => {
      const row = document.querySelector('[data-testid="alarm-row-pilot_input_stale"]');
      const a = window.gcs.alarms.rows.find((r) => r.code === 'pilot_input_stale');
      if (!row || !a) return null;
      const span = row.querySelector('.alarm-time');
      return { text: span.textContent, title: span.title, t: a.t, since: a.since };
    }""", timeout=10000).json_value()
    t1 = c.get("/api/v1/telemetry").json()["t"]
    # stale 0.5 s after the input, at real time 0.5 s of vehicle time: stamped with the vehicle
    # time of its tick (GET /telemetry may answer a sample or two behind the newest)
    assert t0 + 0.45 <= shown["t"] <= t1 + 1.0, (t0, shown["t"], t1)
    assert shown["text"] == vehicle_time(shown["t"])
    assert shown["title"] == f"wall clock {time.strftime('%H:%M:%S', time.gmtime(shown['since']))}"
    # the history line of its raise: the same time base, the wall clock on hover
    (raised,) = [h for h in c.get("/api/v1/alarms").json()["history"]
                 if h["code"] == "pilot_input_stale" and h["what"] == "raised" and h["t"] == shown["t"]]
    pg.locator(".alarm-history-box summary").click()
    raises = """() => [...document.querySelectorAll('#alarm-history li')]
      .filter((li) => li.textContent.includes('pilot_input_stale raised'))
      .map((li) => [li.querySelector('.hist-time').textContent, li.querySelector('.hist-time').title])"""
    want = [vehicle_time(raised["t"]), f"wall clock {time.strftime('%H:%M:%S', time.gmtime(raised['wall_time']))}"]
    wait_until(lambda: want in pg.evaluate(raises), f"a history line {want}", timeout=5)
    # the status bar's clock is the same vehicle time, at a tenth of a second
    expect(pg.locator("#status-time")).to_have_text(re.compile(r"^(\d+:)?\d{1,2}:\d\d\.\d$|^\d{1,2}\.\d s$"))
    expect(pg.locator("#status-time")).to_have_attribute("title", re.compile(r"wall clock \d\d:\d\d:\d\d$"))
