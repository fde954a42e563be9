"""The dive log page and the dashboard's replay controls, in Debian's Chromium (Playwright)."""

import re
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.pages import new_page
from tests.recording_files import fly_a_dive
from tests.waiting import wait_until

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"

pytestmark = [pytest.mark.browser, pytest.mark.station]
REPLAY_MODE = re.compile(r"\breplay-mode\b")


@pytest.fixture(scope="module")
def station(recording_station):
    return recording_station


@pytest.fixture(scope="module")
def dives(station):
    """Two dives: a long one to replay, a shorter one to delete (3 s, down to 0.4 m: not one of
    the short dives the log folds away)."""
    dives = fly_a_dive(station, vehicle_seconds=12.0), fly_a_dive(station, vehicle_seconds=3.0)
    assert [r["short"] for r in station.client.get("/api/v1/recordings").json()] == [False, False]
    return dives


@pytest.fixture()
def page(browser, station):
    with new_page(browser, accept_downloads=True) as pg:
        yield pg
        station.client.delete("/api/v1/replay")


def signed_in(station, path: str) -> str:
    """The page URL with the station's pilot token (the dashboard asks for one before it
    connects). A station that checks no token accepts any, so a placeholder does then."""
    token = getattr(station, "token", None) or "no-token-needed"
    return f"{station.url}{path}?token={token}"


def replay_state(station) -> dict:
    return station.client.get("/api/v1/replay").json()["replay"]


def loop_ticks(station) -> int:
    return station.client.get("/api/v1/status").json()["loop"]["ticks"]



#: In the page: the shown replay sample plays at ``speed`` and is past dive time ``after``.
PLAYING_PAST = """([speed, after]) => {
  const r = window.gcs.store.latest && window.gcs.store.latest.replay;
  return !!r && r.playing === true && r.speed === speed && r.time_s > after;
}"""


@pytest.mark.slow
def test_dive_log_lists_dives_with_profiles_and_downloads(page, station, dives):
    long_id, short_id = dives
    page.goto(signed_in(station, "/"))
    expect(page.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
    page.locator("#dive-log-link").click()
    expect(page).to_have_url(station.url + "/dives.html")
    expect(page.locator("#dives-count")).to_have_attribute("data-count", "2")
    row = page.get_by_test_id(f"dive-{long_id}")
    expect(row).to_contain_text("Max depth")
    expect(row).to_contain_text("RMSE depth")
    profile = page.get_by_test_id(f"dive-profile-{long_id}")
    expect(profile).not_to_have_attribute("data-points", "0")
    assert int(profile.get_attribute("data-points")) > 20
    with page.expect_download() as dl:
        page.get_by_test_id(f"dive-csv-{long_id}").click()
    assert dl.value.suggested_filename == f"{long_id}.csv"
    assert Path(dl.value.path()).read_text().startswith("t [s],wall_time [s],seq,depth_m [m]")
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "dive_log.png"))
    # delete the shorter one, through the confirmation dialog
    page.get_by_test_id(f"dive-delete-{short_id}").click()
    page.locator("#delete-confirm").click()
    expect(page.get_by_test_id(f"dive-{short_id}")).to_have_count(0)
    expect(page.locator("#dives-count")).to_have_attribute("data-count", "1")
    assert [r["id"] for r in station.client.get("/api/v1/recordings").json()] == [long_id]


@pytest.mark.slow
def test_replay_controls_play_pause_seek_speed(page, station, dives):
    long_id, _ = dives
    page.goto(signed_in(station, "/dives.html"))
    page.get_by_test_id(f"dive-replay-{long_id}").click()
    expect(page).to_have_url(station.url + "/")
    banner = page.locator("#replay-banner")
    expect(banner).to_be_visible()
    expect(page.locator("body")).to_have_class(REPLAY_MODE)
    expect(page.locator("#replay-title")).to_have_text(long_id)
    # commands visibly disabled: the panels are inert and the station refuses anyway; the
    # alarm panel stays live
    for panel in (".col-right .flight", ".col-right .tools"):
        assert page.locator(panel).get_attribute("inert") is not None
    assert page.locator("#alarm-panel").get_attribute("inert") is None
    expect(page.locator(".replay-cmd-overlay")).to_be_visible()
    assert station.client.post("/api/v1/arm").status_code == 409

    page.locator("#replay-play").click()  # play
    expect(page.locator("#replay-play")).to_have_attribute("aria-pressed", "true")
    page.wait_for_function("window.gcs.store.latest && window.gcs.store.latest.replay.time_s > 0.5")
    page.locator("#replay-play").click()  # pause
    expect(page.locator("#replay-play")).to_have_attribute("aria-pressed", "false")
    paused_at = replay_state(station)["time_s"]
    # the live loop ticks on meanwhile: 100 more ticks (5 s of vehicle time) later, the paused
    # replay has not moved
    ticks0 = loop_ticks(station)
    wait_until(lambda: loop_ticks(station) >= ticks0 + 100, "100 live ticks")
    assert replay_state(station)["time_s"] == paused_at

    scrub = page.locator("#replay-scrub")  # seek with the scrub bar
    scrub.evaluate("(el) => { el.value = '8'; el.dispatchEvent(new Event('input'));"
                   " el.dispatchEvent(new Event('change')); }")
    page.wait_for_function("Math.abs(window.gcs.store.latest.replay.time_s - 8) < 0.051")
    assert abs(replay_state(station)["time_s"] - 8.0) < 0.051
    shown_t = page.evaluate("window.gcs.store.latest.t")
    assert shown_t == replay_state(station)["t"]  # the instruments show the sought sample
    expect(page.locator("#replay-time")).to_contain_text("0:08.0")

    page.locator("#replay-speed").select_option("4")  # speed
    page.wait_for_function("window.gcs.replay.state && window.gcs.replay.state.speed === 4")
    assert replay_state(station)["speed"] == 4.0
    t0 = replay_state(station)["time_s"]
    page.locator("#replay-play").click()
    # the samples shown come at the new speed and move on through the dive (how fast, in
    # dive seconds per wall second, is a benchmark figure, not asserted here)
    page.wait_for_function(PLAYING_PAST, arg=[4, t0 + 1.0], timeout=20000)
    assert replay_state(station)["time_s"] > t0 + 1.0
    page.locator("#replay-play").click()
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "replay.png"))

    page.locator("#replay-exit").click()  # back to live
    expect(banner).to_be_hidden()
    expect(page.locator("body")).not_to_have_class(REPLAY_MODE)
    assert station.client.get("/api/v1/replay").json()["mode"] == "live"
    assert page.locator(".col-right .flight").get_attribute("inert") is None
    page.wait_for_function("window.gcs.store.latest && !window.gcs.store.latest.replay")
