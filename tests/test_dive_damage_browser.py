"""Damage as the pilot sees it, in Debian's Chromium: the dive log says what a salvage kept and
what cannot be used; a replay that fails stops with the reason in the REPLAY banner."""

import json
import shutil
import time
from pathlib import Path

import pytest
from mcap.writer import Writer
from playwright.sync_api import expect

from gcs.recording import schemas
from tests.pages import new_page
from tests.recording_files import sample
from tests.stations import running
from tests.test_dive_damage_station import whole_dive

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"
pytestmark = [pytest.mark.browser, pytest.mark.station]


def bad_sample_dive(path: Path, bad: int = 60, n: int = 120) -> None:
    """A whole, CRC-valid file whose telemetry message ``bad`` is not JSON: a replay reaches it."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("l2rov.Telemetry", "jsonschema", schemas.encode(schemas.SCHEMAS[schemas.TELEMETRY]))
        cid = w.register_channel(schemas.TELEMETRY, "json", sid)
        for i in range(1, n + 1):
            data = b"{not json" if i == bad else schemas.encode(sample(i).to_dict())
            w.add_message(cid, 1_700_000_000_000_000_000 + i * 50_000_000, data, 0, i)
        w.finish()


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    src = tmp_path_factory.mktemp("src")
    path = whole_dive(src)
    data = bytearray(path.read_bytes())
    n = len(data)
    data[n // 3:n // 3 + 1500] = bytes(range(250)) * 6
    folder = tmp_path_factory.mktemp("recordings")
    (folder / "dive-salvaged.mcap").write_bytes(bytes(data))
    (folder / "dive-empty.mcap").write_bytes(b"")
    bad_sample_dive(folder / "dive-badsample.mcap")
    yield from running("--recordings", str(folder), time_scale=10.0, timeout=120)
    shutil.rmtree(src, ignore_errors=True)


@pytest.fixture()
def page(browser, station):
    with new_page(browser, width=1400, height=900) as pg:
        yield pg
        station.client.delete("/api/v1/replay")


def test_the_dive_log_says_what_was_kept_and_what_cannot_be_used(page, station):
    report = station.client.get("/api/v1/recordings/dive-salvaged").json()["recovery"]["report"]
    page.goto(f"{station.url}/dives.html?token={station.token}")
    expect(page.get_by_test_id("dive-recovered-dive-salvaged")).to_be_visible()
    expect(page.get_by_test_id("dive-damage-dive-salvaged")).to_have_text(
        f"Recovered: {report} (original kept as quarantine/dive-salvaged.mcap)")
    expect(page.get_by_test_id("dive-damaged-dive-empty")).to_be_visible()
    expect(page.get_by_test_id("dive-damage-dive-empty")).to_contain_text(
        "the file is empty: nothing in it can be salvaged")
    expect(page.get_by_test_id("dive-replay-dive-empty")).to_be_disabled()
    expect(page.get_by_test_id("dive-replay-dive-salvaged")).to_be_enabled()
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "dive-log-damage.png"), full_page=True)


@pytest.mark.slow
def test_a_replay_that_fails_stops_with_the_reason_in_the_banner(page, station):
    c = station.client
    assert c.post("/api/v1/replay", json={"recording": "dive-badsample"}).status_code == 200
    page.goto(f"{station.url}/?token={station.token}")
    expect(page.locator("#replay-banner")).to_be_visible()
    c.post("/api/v1/replay/control", json={"action": "speed", "speed": 4})
    c.post("/api/v1/replay/control", json={"action": "play"})
    deadline = time.monotonic() + 30
    while not c.get("/api/v1/replay").json()["replay"]["error"]:
        assert time.monotonic() < deadline, "the replay never reached the bad sample"
        time.sleep(0.05)
    state = c.get("/api/v1/replay").json()["replay"]
    assert state["playing"] is False and state["seq"] == 59 and "JSONDecodeError" in state["error"]
    expect(page.locator("#replay-error")).to_have_text(f"Replay stopped: {state['error']}", timeout=30_000)
    expect(page.locator("#replay-banner")).to_have_attribute("data-playing", "false")
    assert any(e["code"] == "replay_failed" for e in c.get("/api/v1/events").json())
    r = c.post("/api/v1/replay/control", json={"action": "play"})
    assert r.status_code == 409 and "this replay stopped" in json.dumps(r.json())
    page.screenshot(path=str(ARTIFACTS / "replay-failed.png"))
