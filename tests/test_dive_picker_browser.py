"""The dive pickers, short dives, downloads without the token and notes, in Debian's Chromium:
the Model tab and the dive log select the newest dive and follow new ones until the user
chooses; the Model tab shows the station's account of the manoeuvre (it stops saying "flying"
when the vehicle is disarmed); short dives are folded away; CSV and MCAP downloads carry no
token in any URL; a note written on the page is the station's."""

from __future__ import annotations

import re
import time
from pathlib import Path

import httpx
import pytest
from playwright.sync_api import expect

from tests.pages import arm_and_hold_depth, new_page, open_dashboard
from tests.recording_files import fly_a_dive, wait_for_dives
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]


@pytest.fixture(scope="module")
def station(recording_station):
    return recording_station


def blip(station) -> str:
    """Armed at the surface for a moment (0.3 s of vehicle time, manual, thrusters neutral)."""
    c = station.client
    before = {r["id"] for r in c.get("/api/v1/recordings").json()}
    c.post("/api/v1/arm")
    t0 = c.get("/api/v1/telemetry").json()["t"]
    station.wait_for(lambda s: s["t"] >= t0 + 0.3)
    c.post("/api/v1/disarm")
    rows = wait_for_dives(c, lambda rows: any(r["id"] not in before and r["complete"] for r in rows))
    return next(r["id"] for r in rows if r["id"] not in before)


@pytest.fixture(scope="module")
def dives(station):
    """Two short dives at the surface (first: the vehicle starts there), then two dives of
    10.5 s: (older, newer, [short ids])."""
    shorts = [blip(station), blip(station)]
    older = fly_a_dive(station, vehicle_seconds=10.5)
    newer = fly_a_dive(station, vehicle_seconds=10.5)
    rows = {r["id"]: r for r in station.client.get("/api/v1/recordings").json()}
    assert [rows[i]["short"] for i in shorts] == [True, True], [rows[i] for i in shorts]
    assert rows[older]["short"] is False and rows[newer]["short"] is False
    return older, newer, shorts


def option_values(page) -> list[str]:
    return page.eval_on_selector_all("#model-dive option", "os => os.map(o => o.value)")


def new_complete_dive(station, known) -> str:
    """The newest complete dive not in ``known``, once there is one."""
    rows = wait_for_dives(station.client, lambda rows: any(r["complete"] and r["id"] not in known for r in rows))
    return next(r["id"] for r in rows if r["complete"] and r["id"] not in known)


def settled(folder: Path, rid: str) -> Path:
    """The dive's file once its compaction (a rewrite after the dive ends) is over."""
    p = folder / f"{rid}.mcap"
    wait_until(lambda: not (folder / f"{rid}.mcap.compacting").exists() and time.time() - p.stat().st_mtime > 2.0,
               f"{rid} compacted", timeout=30.0)
    return p


def test_the_model_tab_and_the_dive_log_select_the_newest_dive_and_fold_short_ones(browser, station, dives):
    older, newer, shorts = dives
    with new_page(browser) as page:
        open_dashboard(page, station)
        page.click("#tab-model")
        # short dives cannot be identified and are not offered; the newest is shown
        page.wait_for_function("n => document.querySelectorAll('#model-dive option').length === n", arg=2)
        assert option_values(page) == [newer, older]
        assert page.input_value("#model-dive") == newer
        page.click("#model-dives-refresh")  # a refresh keeps showing the newest
        expect(page.locator("#model-dive")).to_have_value(newer)

        page.goto(station.url + "/dives.html")
        expect(page.locator("#dives-count")).to_have_attribute("data-count", "4")
        card = page.get_by_test_id(f"dive-{newer}")
        expect(card).to_have_attribute("data-selected", "true")
        expect(card).to_have_attribute("aria-current", "true")
        expect(page.get_by_test_id(f"dive-{older}")).to_have_attribute("data-selected", "false")
        # the selected dive's note is open for writing (a pilot's token)
        expect(page.get_by_test_id(f"dive-note-{newer}")).to_have_attribute("data-state", "editing")
        toggle = page.locator("#dives-short-toggle")
        expect(toggle).to_have_text("show 2 short dives")
        expect(toggle).to_have_attribute("data-count", "2")
        for rid in shorts:
            expect(page.get_by_test_id(f"dive-{rid}")).to_be_hidden()
        assert page.locator(".dive:not([hidden])").count() == 2
        toggle.click()
        expect(toggle).to_have_text("hide 2 short dives")
        expect(toggle).to_have_attribute("aria-pressed", "true")
        for rid in shorts:
            expect(page.get_by_test_id(f"dive-{rid}")).to_be_visible()
        # newest first, the short ones below the two dives flown after them
        order = page.eval_on_selector_all(".dive", "ds => ds.map(d => d.dataset.testid.slice(5))")
        assert order == [newer, older, shorts[1], shorts[0]]
        expect(card).to_have_attribute("data-selected", "true")
        # a click on another card chooses it
        page.get_by_test_id(f"dive-{older}").locator(".dive-head").click()
        expect(page.get_by_test_id(f"dive-{older}")).to_have_attribute("data-selected", "true")
        expect(card).to_have_attribute("data-selected", "false")
        # the files are all there: folding is the page's, nothing is deleted
        assert len(station.client.get("/api/v1/recordings").json()) == 4


def test_the_manoeuvre_state_ends_with_the_disarm_and_the_picker_follows_its_dive(browser, station, dives):
    older, newer, shorts = dives
    c = station.client
    with new_page(browser) as page:
        open_dashboard(page, station)
        arm_and_hold_depth(page, 0.5)
        page.click("#tab-model")
        page.fill("#model-depth", "0.6")
        page.fill("#model-duration", "600")  # long enough to be flying when the page disarms, however slow the machine
        page.click("#model-start")
        msg = page.locator("#model-start-message")
        expect(msg).to_have_attribute("data-state", "flying", timeout=10000)
        expect(msg).to_contain_text("flying")
        assert c.get("/api/v1/identification").json()["state"] == "flying"
        page.locator("#disarm-button").click()
        expect(page.locator("#status-armed")).to_have_attribute("data-armed", "false")
        # the station's account: ended by the disarm, within a poll
        expect(msg).to_have_attribute("data-state", "disarmed", timeout=10000)
        expect(msg).not_to_contain_text("flying")
        expect(msg).to_contain_text("disarm")
        ended = [e for e in c.get("/api/v1/events").json() if e["code"] == "identification_ended"]
        assert ended and "disarmed" in ended[-1]["message"]
        # the manoeuvre's dive appears and the picker, left alone, follows it
        manoeuvre_dive = new_complete_dive(station, {older, newer, *shorts})
        expect(page.locator("#model-dive")).to_have_value(manoeuvre_dive, timeout=10000)
        assert option_values(page)[:3] == [manoeuvre_dive, newer, older]
        # the user chooses an older dive: a dive flown afterwards does not take its place
        page.select_option("#model-dive", older)
        expect(page.locator("#model-dive")).to_have_attribute("data-chosen", older)
        c.post("/api/v1/control/take", json={"name": "test"})
        later = fly_a_dive(station, vehicle_seconds=10.5)
        page.wait_for_function("id => [...document.querySelectorAll('#model-dive option')].some(o => o.value === id)",
                               arg=later, timeout=8000)
        assert option_values(page)[0] == later
        assert page.input_value("#model-dive") == older
        # choosing the newest again is following it
        page.select_option("#model-dive", later)
        expect(page.locator("#model-dive")).to_have_attribute("data-chosen", "")


def test_downloads_carry_no_token_in_any_url_and_hold_the_dive(browser, station, dives, folder):
    _, newer, _ = dives
    with new_page(browser, accept_downloads=True) as page:
        page.goto(station.page_url("/dives.html"))  # the login URL carries the token, once
        expect(page.get_by_test_id(f"dive-{newer}")).to_be_visible()
        settled(folder, newer)
        urls: list[str] = []
        page.context.on("request", lambda r: urls.append(r.url))
        with page.expect_download() as dl:
            page.get_by_test_id(f"dive-csv-{newer}").click()
        csv = dl.value
        assert csv.suggested_filename == f"{newer}.csv"
        assert re.fullmatch(re.escape(station.url) + r"/api/v1/downloads/[A-Za-z0-9_-]{43}", csv.url)
        assert Path(csv.path()).read_bytes() == station.client.get(f"/api/v1/recordings/{newer}/csv").content
        with page.expect_download() as dl:
            page.get_by_test_id(f"dive-mcap-{newer}").click()
        mcap = dl.value
        assert mcap.suggested_filename == f"{newer}.mcap"
        assert Path(mcap.path()).read_bytes() == settled(folder, newer).read_bytes()
        assert page.url == station.url + "/dives.html", "the address bar lost the token at once"
        # the page's requests (the tickets asked for with the token in a header) and the
        # browser's downloads (which Playwright reports as downloads, not requests)
        tickets = [u for u in urls if "/ticket?format=" in u]
        assert [u.rsplit("=", 1)[1] for u in tickets] == ["csv", "mcap"]
        leaks = [u for u in [*urls, csv.url, mcap.url] if station.token in u or "token" in u]
        assert leaks == [], leaks
        # the ticket served its one download
        assert httpx.get(csv.url).status_code == 404


def test_a_note_written_on_the_page_is_the_stations_in_the_dive_log_and_in_replay(browser, station, dives):
    older, _, _ = dives
    c = station.client
    text = "Cable snagged at 0.4 m; π ≈ 3.14 🐟\nsecond line"
    with new_page(browser) as page:
        page.goto(station.page_url("/dives.html"))
        page.get_by_test_id(f"dive-{older}").locator(".dive-head").click()
        note = f"dive-note-{older}"
        expect(page.get_by_test_id(note)).to_have_attribute("data-state", "editing")
        # too long to store: said before sending, and Save waits
        page.get_by_test_id(f"{note}-input").fill("🐟" * 2001)
        expect(page.get_by_test_id(f"{note}-count")).to_have_text("2001 / 2000: 1 too many")
        expect(page.get_by_test_id(f"{note}-save")).to_be_disabled()
        page.get_by_test_id(f"{note}-input").fill(text)
        expect(page.get_by_test_id(f"{note}-count")).to_have_text(f"{len(text)} / 2000")
        page.get_by_test_id(f"{note}-save").click()
        expect(page.get_by_test_id(f"{note}-status")).to_have_attribute("data-state", "saved")
        got = c.get(f"/api/v1/recordings/{older}/note").json()
        assert got["text"] == text and got["by"]
        page.reload()
        expect(page.get_by_test_id(f"{note}-text")).to_have_text(text)
        # in replay: the replayed dive's note in the banner, written there too
        page.get_by_test_id(f"dive-replay-{older}").click()
        expect(page).to_have_url(station.url + "/")
        expect(page.get_by_test_id("replay-note-text")).to_have_text(text, timeout=10000)
        page.get_by_test_id("replay-note-edit").click()
        page.get_by_test_id("replay-note-input").fill("seen again in replay")
        page.get_by_test_id("replay-note-save").click()
        expect(page.get_by_test_id("replay-note-text")).to_have_text("seen again in replay")
        wait_until(lambda: c.get(f"/api/v1/recordings/{older}/note").json()["text"] == "seen again in replay",
                   "the note written in replay reaching the station")
        page.locator("#replay-exit").click()
        expect(page.get_by_test_id("replay-note")).to_be_hidden()
    c.delete("/api/v1/replay")
