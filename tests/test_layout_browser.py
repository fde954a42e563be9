"""The dashboard's layout in Debian's Chromium against one real `gcs run` flying a `gcs device`
over a pty: the research tabs (Tuning, Model, Mission) open as a full-width workbench beside a
strip that keeps DISARM and the key readouts, no control of theirs or of the dive log clipped at
1440×900 and 390×844, the tab bar on one row at 1440 px, a compact status bar on a phone, the
tab bar staying put while an alarm is raised, cleared and acknowledged, and the history showing
a pilot's repeated lease moves as one entry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from gcs.offline.bench.launch import StationProcess
from tests.device_process import DeviceProcess
from tests.pages import new_page, nobody_holds_control, open_dashboard
from tests.recording_files import fly_a_dive
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]

SIZES = [(1440, 900), (390, 844)]
RESEARCH_TABS = ["tuning", "model", "mission"]
#: A mission of eighteen steps, loaded (checked, not flown) into the Mission tab.
MISSION = Path(__file__).resolve().parents[1] / "examples" / "depth_staircase.yaml"
#: The phone's status bar: at most two rows of 30 px controls (DISARM is the tallest) with
#: their gap and padding. The bar before the workbench took four rows there, 153 px.
PHONE_STATUSBAR_MAX_PX = 80


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """A station on a virtual board: killing the board is a critical alarm (link_lost) that
    clears when a new one answers on the same path."""
    path = str(tmp_path_factory.mktemp("pty") / "vehicle")
    r = {"path": path, "device": DeviceProcess("--initial-depth", "0.3", symlink=path)}
    try:  # the board is stopped even when the station does not start
        r["station"] = StationProcess("--link", f"serial:{path}", "--recordings",
                                      str(tmp_path_factory.mktemp("rec")), time_scale=1.0)
        try:
            yield r
        finally:
            r["station"].stop()
    finally:
        r["device"].stop()  # the one in use: a test may have put a new one in


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("layout-screenshots")


#: In the page: every visible button, select, input, label and button-link under ``root``
#: (a selector) that is cut: not inside its card (or the status bar, or the page's main area for
#: what is in no card) once scrolled into view, or its text wider than its box. A select's box
#: never scrolls, so its selected option is measured on a copy of it at its natural width.
CLIPPED = """(root) => {
  const out = [];
  const nodes = document.querySelectorAll(`${root} :is(button, select, input, label, a.btn, textarea)`);
  for (const node of nodes) {
    if (node.type === "hidden" || node.type === "file") continue;
    if (!node.getClientRects().length) continue;
    const name = node.id || node.dataset.testid
      || `${node.tagName.toLowerCase()} "${node.textContent.trim().slice(0, 24)}"`;
    const card = node.closest(".card, .statusbar") ?? node.closest("main"); // the dive log's tools are the page's
    if (!card) { out.push(`${name}: in no card`); continue; }
    node.scrollIntoView({ block: "nearest", inline: "nearest" });
    const r = node.getBoundingClientRect(), c = card.getBoundingClientRect();
    if (r.width < 1 || r.height < 1) continue;
    if (r.left < c.left - 0.5 || r.right > c.right + 0.5 || r.top < c.top - 0.5 || r.bottom > c.bottom + 0.5)
      out.push(`${name}: box ${Math.round(r.left)}..${Math.round(r.right)} `
               + `x ${Math.round(r.top)}..${Math.round(r.bottom)} `
               + `outside its card ${Math.round(c.left)}..${Math.round(c.right)} `
               + `x ${Math.round(c.top)}..${Math.round(c.bottom)}`);
    if (r.right > window.innerWidth + 0.5) out.push(`${name}: off the screen at ${Math.round(r.right)}`);
    if (node.scrollWidth > node.clientWidth + 1 && node.type !== "checkbox" && node.type !== "radio")
      out.push(`${name}: text ${node.scrollWidth} px in ${node.clientWidth} px`);
    if (node.tagName === "INPUT" && !node.value && node.placeholder) {  // what an empty field says
      const cs = getComputedStyle(node);
      const ctx = document.createElement("canvas").getContext("2d");
      ctx.font = `${cs.fontStyle} ${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
      const need = ctx.measureText(node.placeholder).width;
      const room = node.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight);
      if (need > room + 1) {
        out.push(`${name}: placeholder "${node.placeholder}" needs ${Math.round(need)} px, has ${Math.round(room)}`);
      }
    }
    if (node.tagName === "SELECT" && node.selectedIndex >= 0) {
      const copy = node.cloneNode(false);
      copy.append(node.options[node.selectedIndex].cloneNode(true));
      copy.removeAttribute("id");
      for (const [p, v] of [["width", "auto"], ["min-width", "0"], ["max-width", "none"], ["flex", "none"],
                            ["position", "absolute"]])
        copy.style.setProperty(p, v, "important");
      node.parentElement.append(copy);
      const need = copy.getBoundingClientRect().width;
      copy.remove();
      if (need > r.width + 0.5) {
        out.push(`${name}: "${node.options[node.selectedIndex].text}" needs ${Math.round(need)} px, `
                 + `has ${Math.round(r.width)}`);
      }
    }
  }
  return out;
}"""

#: In the page: the visible tabs' top edges and the tab bar's height.
TAB_ROWS = """() => {
  const tabs = [...document.querySelectorAll('.tools .tabs .tab')].filter((t) => t.getClientRects().length);
  return { tops: [...new Set(tabs.map((t) => Math.round(t.getBoundingClientRect().top)))],
           count: tabs.length, height: document.querySelector('.tools .tabs').getBoundingClientRect().height };
}"""

#: A copy of the Disturbance tab (shown only on a simulated station, so not on this one): the
#: tab bar a simulated station has, with all six tabs.
SIX_TABS = """() => {
  const d = document.getElementById('tab-disturbance');
  if (!d.hidden || document.getElementById('tab-x-disturbance')) return;
  const b = d.cloneNode(true); b.id = 'tab-x-disturbance'; b.hidden = false; d.after(b);
}"""

#: In the page: where each tab is in the document (so a scrolled page compares the same).
TAB_PLACES = """() => [...document.querySelectorAll('.tools .tabs .tab')].filter((t) => t.getClientRects().length)
  .map((t) => {
    const r = t.getBoundingClientRect();
    return [t.id, Math.round(r.left + scrollX), Math.round(r.top + scrollY), Math.round(r.width)];
  })"""


def box(pg, selector):
    return pg.locator(selector).bounding_box()


def a_small_tune_job(station) -> dict:
    """Four trials of the depth gains on the paper's first scenario (about 2 s): tuned gains
    with all their digits for the Tuning tab's tables."""
    c = station.client
    job = c.post("/api/v1/tuning/jobs", json={"kind": "tune", "axes": ["depth"], "law": "case2", "scenario": "paper1",
                                               "uncertainty": "none", "n_trials": 4, "n_vehicles": 1, "seed": 1}).json()
    return wait_until(lambda: (j := c.get(f"/api/v1/tuning/jobs/{job['id']}").json())["state"] == "done" and j,
                      "the tune job", timeout=120)


def significant_digits(text: str) -> int:
    """How many significant digits a number is written with ("13.35" 4, "0.0227" 3, "200" 1)."""
    mantissa = text.split("e")[0]
    digits = re.sub(r"[^0-9]", "", mantissa).lstrip("0")
    return len(digits) if "." in mantissa else len(digits.rstrip("0"))


def one_row_or_compact(pg, width) -> list[str]:
    """At 1440 px the tab bar on one row; on a phone the status bar in at most two."""
    if width >= 1280:
        rows = pg.evaluate(TAB_ROWS)
        return [] if len(rows["tops"]) == 1 else [f"the tab bar in {len(rows['tops'])} rows ({rows['height']:.0f} px)"]
    h = box(pg, "#statusbar")["height"]
    return [] if h <= PHONE_STATUSBAR_MAX_PX else [f"the status bar {h:.0f} px high"]


def workbench_problems(pg, width) -> list[str]:
    """The tools across the window; the strip with DISARM and the live readouts (on a phone the
    sticky status bar just above has ARMED and DISARM, so the strip has no copy of them)."""
    out = []
    if pg.locator("body").get_attribute("data-layout") != "workbench":
        out.append(f"layout {pg.locator('body').get_attribute('data-layout')}")
    tools = box(pg, ".tools")["width"]
    if tools < width * (0.75 if width >= 1280 else 0.9):
        out.append(f"the tools {tools:.0f} px wide")
    shown = ["#disarm-button", "#strip-depth", "#strip-heading", "#strip-link"]
    shown += ["#strip-armed", "#strip-disarm"] if width >= 1280 else []
    out += [f"{ro} not shown" for ro in shown if not pg.locator(ro).is_visible()]
    out += [f"{c} still shown" for c in [".charts-card", ".instruments", ".flight"] if pg.locator(c).is_visible()]
    return out


def strip_says(pg, width) -> None:
    if width >= 1280:
        expect(pg.locator("#strip-armed")).to_have_text("ARMED")
    expect(pg.locator("#strip-link")).to_have_text(re.compile(r"serial · ok"))
    expect(pg.locator("#strip-depth")).to_have_text(re.compile(r"^\d+\.\d\d m$"))
    expect(pg.locator("#strip-heading")).to_have_text(re.compile(r"^\d{3}°$"))


def cut_in_panel(pg, tab) -> list[str]:
    """Controls cut in the tab's panel, and the panel scrolling sideways (a wide table scrolls
    inside its own box; the panel never does)."""
    out = pg.evaluate(CLIPPED, f"#panel-{tab}")
    sideways = pg.evaluate(f"(p => p.scrollWidth - p.clientWidth)(document.getElementById('panel-{tab}'))")
    if sideways > 0:
        out.append(f"the panel scrolls sideways by {sideways} px")
    if pg.evaluate("document.documentElement.scrollWidth") > pg.viewport_size["width"]:
        out.append("the page scrolls sideways")
    return out


def tuned_gains_shown(pg) -> list[str]:
    """The candidate's gains in the table shown before "apply": at most 4 significant digits, the
    whole value in the title."""
    cand = pg.evaluate("window.gcs.tuning.candidates[0].gains.depth")
    rows = pg.locator("#tuning-diff-table tbody tr").evaluate_all(
        "rows => rows.map(r => [...r.cells].map(c => [c.textContent, c.title]))")
    assert len(rows) == 6, rows
    out = []
    for (name, _), (was, _), (shown, title) in rows:
        value = cand[name.split()[1]]
        assert abs(float(shown) - value) <= 5e-4 * abs(value), (name, shown, value)
        if significant_digits(was) > 4 or significant_digits(shown) > 4:
            out.append(f"{name} shown as {was} and {shown}")
        if title in ("", "∞") or float(title) != value:
            out.append(f"{name}: title {title!r}, the value is {value!r}")
    return out


def test_the_research_tabs_are_a_workbench_with_nothing_cut(browser, rig, shots):
    station = rig["station"]
    wait_until(lambda: station.client.get("/api/v1/status").json()["link"]["ok"], "link up")
    # a dive deep enough not to be folded away as short: a card in the dive log, a dive in the Model tab
    fly_a_dive(station, vehicle_seconds=3.0)
    a_small_tune_job(station)
    problems: dict[str, list[str]] = {}

    def note(where, found):
        if found:
            problems.setdefault(where, []).extend(found)

    for width, height in SIZES:
        with new_page(browser, width=width, height=height) as pg:
            open_dashboard(pg, station)
            pg.evaluate(SIX_TABS)
            pg.evaluate("async () => { await window.gcs.flight._doArm(true); }")
            expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "true", timeout=10000)
            note(f"flying {width}", one_row_or_compact(pg, width))
            for tab in RESEARCH_TABS:
                pg.locator(f"#tab-{tab}").click()
                expect(pg.locator(f"#panel-{tab}")).to_be_visible()
                if tab == "tuning":
                    expect(pg.get_by_test_id("tuning-candidate-0")).to_be_visible(timeout=30000)
                    pg.locator("#tuning-apply").click()
                    expect(pg.locator("#tuning-diff")).to_be_visible()
                    note(f"tuned gains {width}", tuned_gains_shown(pg))
                elif tab == "mission":
                    pg.set_input_files("#mission-file", str(MISSION))
                    expect(pg.get_by_test_id("mission-step-0")).to_be_visible(timeout=10000)
                pg.evaluate("window.scrollTo(0, 0)")
                pg.screenshot(path=str(shots / f"{tab}-{width}.png"))
                where = f"{tab} {width}"
                note(where, workbench_problems(pg, width))
                note(where, one_row_or_compact(pg, width))
                note(where, cut_in_panel(pg, tab))
                if not problems.get(where):
                    strip_says(pg, width)
            # a flying tab puts the three columns back
            pg.locator("#tab-gains").click()
            layout = pg.locator("body").get_attribute("data-layout")
            back = [f"layout {layout}"] if layout != "flight" else []
            back += [f"{c} not shown" for c in [".charts-card", ".instruments", ".flight"]
                     if not pg.locator(c).is_visible()]
            back += ["the strip still shown"] if pg.locator("#flight-strip").is_visible() else []
            if width >= 1280 and box(pg, ".tools")["width"] >= width / 2:
                back.append(f"the tools {box(pg, '.tools')['width']:.0f} px wide")
            note(f"flying again {width}", back)
            pg.evaluate("window.gcs.safety.disarm('test')")
            expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "false", timeout=10000)
        with new_page(browser, width=width, height=height) as pg:
            pg.goto(station.page_url("/dives.html"))
            expect(pg.locator("article.dive:not([hidden])").first).to_be_visible(timeout=15000)
            pg.screenshot(path=str(shots / f"dive-log-{width}.png"), full_page=True)
            if width < 1280:
                h = box(pg, ".statusbar")["height"]
                note(f"dive log {width}", [] if h <= PHONE_STATUSBAR_MAX_PX else [f"the status bar {h:.0f} px high"])
            note(f"dive log {width}", pg.evaluate(CLIPPED, "body"))
    assert problems == {}, "\n".join(f"{where}: {found}" for where, found in problems.items())


def test_the_tab_bar_stays_put_while_an_alarm_comes_and_goes(browser, rig):
    station = rig["station"]
    wait_until(lambda: station.client.get("/api/v1/status").json()["link"]["ok"], "link up")
    station.client.post("/api/v1/alarms/ack", json={})
    nobody_holds_control(station)

    def panel():
        return station.client.get("/api/v1/alarms").json()["panel"]

    wait_until(lambda: panel() == [], "no alarm on the panel")
    with new_page(browser, width=1440, height=900) as wide, new_page(browser, width=390, height=844) as phone:
        pages = {"1440": wide, "390": phone}
        for pg in pages.values():
            pg.goto(f"{station.url}/?token={station.observer_token}")
            expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
            expect(pg.locator("#alarm-none")).to_be_visible(timeout=10000)
            pg.evaluate("window.scrollTo(0, "
                        "document.querySelector('.tools').getBoundingClientRect().top + scrollY - 300)")
        before = {k: pg.evaluate(TAB_PLACES) for k, pg in pages.items()}
        places = {}
        rig["device"].kill()
        for k, pg in pages.items():
            expect(pg.get_by_test_id("alarm-row-link_lost")).to_have_attribute("data-active", "true", timeout=15000)
            expect(pg.get_by_test_id("alarm-link_lost")).to_be_visible()  # its chip in the status bar
            places[f"raised {k}"] = pg.evaluate(TAB_PLACES)
        rig["device"] = DeviceProcess("--initial-depth", "0.3", symlink=rig["path"])
        wait_until(lambda: station.client.get("/api/v1/status").json()["link"]["ok"], "link back")
        for k, pg in pages.items():
            expect(pg.get_by_test_id("alarm-row-link_lost")).to_have_attribute("data-active", "false", timeout=10000)
            places[f"cleared {k}"] = pg.evaluate(TAB_PLACES)
        station.client.post("/api/v1/alarms/ack", json={"code": "link_lost"})
        for k, pg in pages.items():
            expect(pg.get_by_test_id("alarm-row-link_lost")).to_have_count(0, timeout=10000)
            places[f"acknowledged {k}"] = pg.evaluate(TAB_PLACES)
        moved = {state: p for state, p in places.items() if p != before[state.split()[1]]}
        assert moved == {}, f"tabs before {before}, then {moved}"


def test_repeated_lease_moves_are_one_history_entry(browser, rig):
    station = rig["station"]
    c = station.client
    nobody_holds_control(station)
    with new_page(browser, width=1440, height=900) as pg:
        pg.goto(f"{station.url}/?token={station.observer_token}")
        expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
        pg.locator(".alarm-history-box summary").click()
        moves = 6
        for _ in range(moves // 2):
            assert c.post("/api/v1/control/take", json={"name": "rig"}).status_code == 200
            assert c.post("/api/v1/control/release").status_code == 200
        c.post("/api/v1/control/take", json={"name": "someone else"})
        c.post("/api/v1/control/release")
        entries = pg.locator("#alarm-history li")
        expect(entries.filter(has_text="someone else")).to_have_count(1, timeout=10000)
        rig_entries = entries.filter(has_text=re.compile(r"\brig\b"))
        expect(rig_entries).to_have_count(1)
        expect(rig_entries).to_have_attribute("data-count", str(moves))
        expect(rig_entries).to_contain_text(f"×{moves}")
        # newest first: the other pilot's moves came after
        texts = entries.all_text_contents()
        other = texts.index(next(t for t in texts if "someone else" in t))
        assert other < texts.index(next(t for t in texts if re.search(r"\brig\b", t)))
    c.post("/api/v1/control/release")
