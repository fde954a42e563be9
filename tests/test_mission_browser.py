"""The dashboard's Mission tab in Chromium against a real station: load a file (refused, then
valid), start it, follow it, pause, resume and abort; and a mission started elsewhere shown."""

from __future__ import annotations

from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.mission_station import client
from tests.pages import new_page, open_dashboard
from tests.stations import running

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"

pytestmark = [pytest.mark.browser, pytest.mark.station]

GOOD = """name: browser mission
arm: true
steps:
  - {type: goto, depth_m: 0.4, duration_s: 3}
  - {type: hold, duration_s: 600, label: long hold}
  - {type: goto, depth_m: 0.2}
"""
BAD = """name: bad
steps:
  - {type: goto, depth_m: 0.4}
  - {type: goto, depth_m: 400}
  - {type: hold}
"""


@pytest.fixture(scope="module")
def station():
    yield from running("--initial-depth", "0.3", time_scale=10.0, timeout=120)


@pytest.fixture()
def page(browser, station):
    with new_page(browser) as pg:
        open_dashboard(pg, station)
        yield pg


@pytest.mark.slow
def test_load_check_start_pause_resume_abort(page, station, tmp_path):
    page.click("#tab-mission")
    expect(page.locator("#panel-mission")).to_be_visible()
    expect(page.locator("#panel-gains")).to_be_hidden()
    page.click("#tab-trajectory")  # the other tabs still work, and hide this one
    expect(page.locator("#panel-trajectory")).to_be_visible()
    expect(page.locator("#panel-mission")).to_be_hidden()
    expect(page.locator("#tab-mission")).to_have_attribute("aria-selected", "false")
    page.click("#tab-mission")
    expect(page.locator("#panel-trajectory")).to_be_hidden()
    expect(page.locator("#tab-trajectory")).to_have_attribute("aria-selected", "false")
    # a bad file: every refusal listed, naming its step and field; nothing can start
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD)
    page.set_input_files("#mission-file", str(bad))
    errors = page.locator("#mission-errors li")
    expect(errors).to_have_count(1)  # types first: the hold without its duration
    expect(errors.first).to_have_attribute("data-field", "steps[2].duration_s")
    bad.write_text(BAD.replace("  - {type: hold}\n", ""))
    page.set_input_files("#mission-file", [])
    page.set_input_files("#mission-file", str(bad))
    expect(errors.first).to_have_attribute("data-field", "steps[1].depth_m")
    expect(errors.first).to_contain_text("step 2 (goto)")
    expect(page.locator("#mission-start")).to_be_disabled()
    # a good one: its steps listed, then started by the station
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    page.set_input_files("#mission-file", str(good))
    expect(page.locator("#mission-errors li")).to_have_count(0)
    expect(page.get_by_test_id("mission-step-1")).to_contain_text("long hold")
    expect(page.locator("#mission-start")).to_be_enabled()
    page.click("#mission-start")
    expect(page.locator("#mission-state")).to_have_attribute("data-state", "running", timeout=10000)
    expect(page.get_by_test_id("mission-step-1")).to_have_attribute("data-current", "true", timeout=20000)
    expect(page.get_by_test_id("mission-step-0")).to_have_attribute("data-state", "done")
    expect(page.locator("#mission-current")).to_contain_text("2. long hold")
    expect(page.locator("#tab-mission")).to_have_class("tab tab-alert")
    page.click("#mission-pause")
    expect(page.locator("#mission-state")).to_have_attribute("data-state", "paused", timeout=10000)
    assert client(station).mission()["state"] == "paused"
    expect(page.locator("#mission-resume")).to_be_enabled()
    page.click("#mission-resume")
    expect(page.locator("#mission-state")).to_have_attribute("data-state", "running", timeout=10000)
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "mission_tab.png"))
    page.click("#mission-abort")
    expect(page.locator("#mission-state")).to_have_attribute("data-state", "aborted", timeout=10000)
    expect(page.locator("#mission-reason")).to_have_text("aborted by a pilot; hold")
    expect(page.locator("#mission-abort")).to_be_disabled()
    assert client(station).mission()["outcome"] == "aborted"
    page.click("#disarm-button")  # the status bar's DISARM (the Mission tab's workbench folds the flight card away)
    expect(page.locator("#status-armed")).to_have_attribute("data-armed", "false", timeout=10000)
    # the dive log says which mission the dive flew, and how it ended
    page.goto(station.page_url("/dives.html"))
    badge = page.locator("[data-testid^='dive-mission-']", has_text="MISSION browser mission: aborted")
    expect(badge).to_have_count(1, timeout=15000)
    expect(badge).to_have_attribute("title", "aborted by a pilot; hold")


@pytest.mark.slow
def test_a_mission_started_by_a_script_is_shown(page, station):
    with client(station) as st:
        st.take_control("script")
        state = st.start_mission({"name": "from a script", "arm": True,
                                  "steps": [{"type": "hold", "duration_s": 600}]})
        page.click("#tab-mission")
        expect(page.locator("#mission-name")).to_have_text("from a script", timeout=10000)
        expect(page.locator("#mission-state")).to_have_attribute("data-state", "running")
        st.abort_mission(state["id"])
        expect(page.locator("#mission-state")).to_have_attribute("data-state", "aborted", timeout=10000)
        st.disarm()
