"""Identification through the real station: `gcs run` on free ports (its control process, its
recorder), the REST endpoints, `gcs run --model`, and the Model tab in Chromium."""

from __future__ import annotations

import re
import time

import pytest
from playwright.sync_api import expect

from gcs.offline.bench.launch import StationProcess
from gcs.recording import schemas
from sim.overlay import dump_overlay
from tests.recording_files import read_dive, wait_for_dives
from tests.stations import running
from tests.waiting import wait_until

pytestmark = pytest.mark.station


@pytest.fixture(scope="module")
def station(folder):
    yield from running("--recordings", str(folder), "--initial-depth", "0.6", time_scale=10.0)


def complete_ids(c) -> set[str]:
    return {r["id"] for r in c.get("/api/v1/recordings").json() if r["complete"]}


def new_dive(c, before: set[str]) -> str:
    """The one dive completed since ``before``, once its file is complete."""
    rows = wait_for_dives(c, lambda rows: {r["id"] for r in rows if r["complete"]} - before, timeout=30.0)
    (rid,) = {r["id"] for r in rows if r["complete"]} - before
    return rid


@pytest.fixture(scope="module")
def manoeuvre_dive(station):
    """The identification manoeuvre flown through the API for 60 s of vehicle time."""
    c = station.client
    before = complete_ids(c)
    r = c.post("/api/v1/identification", json={"duration_s": 60.0})
    assert r.status_code == 409 and "arm first" in r.json()["detail"]
    assert c.post("/api/v1/arm").status_code == 200
    # at the surface there is no room for the depth excursion: refused by name
    r = c.post("/api/v1/identification", json={"depth_m": 0.05, "duration_s": 60.0})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "depth_m"
    r = c.post("/api/v1/identification", json={"depth_m": 0.6, "depth_amplitude_m": 0.2, "yaw_amplitude_deg": 30,
                                                "duration_s": 60.0, "seed": 2})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["plan"]["axes"] == ["heave", "yaw"] and body["trajectory"]["active"]
    m = c.get("/api/v1/identification").json()
    assert m["state"] == "flying" and m["flying"] is True and m["duration_s"] == 60.0
    assert m["axes"] == ["heave", "yaw"] and m["started_t"] == body["plan"]["t0"] and m["elapsed_s"] < 60.0
    assert c.get("/api/v1/modes").json() == {"auto_depth": True, "auto_heading": True}
    # the model cannot change under a running trajectory
    r = c.put("/api/v1/model", json={"overlay": {"heave": {"inertia": {"value": 70.0}}}})
    assert r.status_code == 409 and "trajectory" in r.json()["detail"]
    wait_until(lambda: not c.get("/api/v1/trajectory").json()["active"], "manoeuvre over", timeout=60.0)
    m = c.get("/api/v1/identification").json()
    assert (m["state"], m["elapsed_s"], m["ended_t"]) == ("completed", 60.0, body["plan"]["t0"] + 60.0)
    c.post("/api/v1/disarm")  # after its end: it stays completed
    assert c.get("/api/v1/identification").json()["state"] == "completed"
    (ended,) = [e for e in c.get("/api/v1/events").json() if e["code"] == "identification_ended"]
    assert ended["message"] == "identification manoeuvre completed (heave + yaw, 60 s): its dive can be identified"
    return new_dive(c, before)


def test_the_model_endpoint_shows_the_vehicle_file_and_refuses_bad_overlays(station):
    c = station.client
    m = c.get("/api/v1/model").json()
    assert m["origin"] == "vehicle file" and m["vehicle"] == "l2rov"
    assert m["parameters"]["heave"]["inertia"]["value"] == pytest.approx(66.7)
    assert m["parameters"]["yaw"]["linear_damping"]["file"] == 2.9
    r = c.put("/api/v1/model", json={"overlay": {"heave": {"inertia": {"value": -1.0}}}})
    assert r.status_code == 422
    (d,) = r.json()["detail"]
    assert d["field"] == "heave.inertia.value" and d["value"] == -1.0 and "[0, 10000] kg" in d["msg"]
    r = c.put("/api/v1/model", json={"overlay": {"overlay": {"base": "bluerov2"}}})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "overlay.base"
    assert c.get("/api/v1/model").json()["origin"] == "vehicle file"  # nothing changed


@pytest.mark.slow
def test_a_dive_is_identified_by_the_station_and_its_model_flown(station, manoeuvre_dive, folder):
    c = station.client
    r = c.post(f"/api/v1/recordings/{manoeuvre_dive}/identify", timeout=300.0)
    assert r.status_code == 200, r.text
    rep = r.json()
    assert rep["recording"] == manoeuvre_dive and len(rep["manoeuvres"]) == 1
    heave = rep["axes"]["heave"]["parameters"]
    yaw = rep["axes"]["yaw"]["parameters"]
    # the plant is the vehicle file here: 66.7 kg, 80 N s/m, 9 N, 1.04 kg m^2, 2.9 N m s/rad, 80 ms
    assert heave["inertia"]["value"] == pytest.approx(66.7, rel=0.1)
    assert heave["linear_damping"]["value"] == pytest.approx(80.0, rel=0.1)
    assert abs(heave["net_buoyancy"]["value"] - 9.0) < 0.3
    assert yaw["inertia"]["value"] == pytest.approx(1.04, rel=0.1)
    assert yaw["time_constant"]["value"] == pytest.approx(0.08, rel=0.15)
    r = c.put("/api/v1/model", json={"overlay": rep["overlay"]})
    assert r.status_code == 200, r.text
    m = c.get("/api/v1/model").json()
    assert m["origin"] == "overlay" and m["overlay"]["source"] == f"{manoeuvre_dive}.mcap"
    assert m["parameters"]["heave"]["inertia"]["value"] == pytest.approx(heave["inertia"]["value"])
    assert m["parameters"]["heave"]["inertia"]["ci95"] == heave["inertia"]["ci95"]
    # the next dive records the model it starts with; a dive this short cannot be identified
    before = complete_ids(c)
    c.post("/api/v1/arm")
    station.wait_for(lambda s: s["armed"] and s["t"] > 0)
    time.sleep(0.3)
    c.post("/api/v1/disarm")
    short = new_dive(c, before)
    (first,) = read_dive(folder / f"{short}.mcap")["messages"][schemas.MODEL]
    assert first[2]["source"] == "dive start" and first[2]["origin"] == "overlay"
    r = c.post(f"/api/v1/recordings/{short}/identify", timeout=120.0)
    assert r.status_code == 422
    (d,) = r.json()["detail"]
    assert d["field"] == "recording" and d["value"] == short
    assert "too short" in d["msg"] or "no heave data with auto-depth on" in d["msg"]
    assert "identification manoeuvre" in d["msg"]
    assert c.delete("/api/v1/model").json()["origin"] == "vehicle file"
    assert c.post("/api/v1/recordings/dive-nope/identify").status_code == 404
    assert c.post(f"/api/v1/recordings/{short}/identify?axes=surge").status_code == 422


def test_gcs_run_model_loads_an_overlay_as_the_nominal_model(tmp_path):
    ov = {"overlay": {"base": "l2rov", "source": "test"},
          "heave": {"net_buoyancy": {"value": 10.5, "ci95": [10.4, 10.6], "unit": "N", "source": "identified"}}}
    path = tmp_path / "model.toml"
    path.write_text(dump_overlay(ov))
    s = StationProcess("--model", str(path), "--recordings", str(tmp_path / "rec"), timeout=90.0)
    try:
        m = s.client.get("/api/v1/model").json()
        assert m["origin"] == "overlay"
        assert m["parameters"]["heave"]["net_buoyancy"] == {"unit": "N", "symbol": "B - W", "file": 9.0, "value": 10.5,
                                                            "ci95": [10.4, 10.6], "source": "identified"}
    finally:
        s.stop()
    bad = tmp_path / "bad.toml"
    bad.write_text(dump_overlay({"overlay": {"base": "bluerov2"}}))
    with pytest.raises(RuntimeError) as e:
        StationProcess("--model", str(bad), timeout=90.0)
    assert "overlay.base" in str(e.value)


@pytest.mark.slow
@pytest.mark.browser
def test_the_model_tab_identifies_a_dive_and_uses_it_for_control(browser, station, manoeuvre_dive):
    ctx = browser.new_context(viewport={"width": 1500, "height": 950})
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # the page must hold the control lease to use the model: the earlier tests' REST client
    # lets go of it first (else it holds it until 10 s after its last command)
    station.client.post("/api/v1/control/release")
    try:
        page.goto(station.page_url("/"))
        expect(page.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=15000)
        expect(page.locator("#panel-model")).to_be_hidden()
        page.click("#tab-model")
        expect(page.locator("#panel-model")).to_be_visible()
        expect(page.locator("#panel-gains")).to_be_hidden()
        expect(page.locator("#tab-model")).to_have_attribute("aria-selected", "true")
        row = page.get_by_test_id("model-row-heave-inertia")
        expect(row.locator(".m-file")).to_have_text("66.7")
        expect(page.locator("#model-origin")).to_have_attribute("data-origin", "vehicle file")
        expect(page.locator("#model-use")).to_be_disabled()
        page.wait_for_function("id => [...document.querySelectorAll('#model-dive option')].some(o => o.value === id)",
                               arg=manoeuvre_dive)
        page.select_option("#model-dive", manoeuvre_dive)
        page.click("#model-identify")
        expect(page.locator("#model-identify-status")).to_have_attribute("data-state", "done", timeout=120_000)
        ident = float(row.locator(".m-identified").inner_text())
        assert ident == pytest.approx(66.7, rel=0.1)
        expect(row.locator(".m-ci")).to_have_text(re.compile(r"^\[6\d(\.\d+)?, 6\d(\.\d+)?\]$"))
        assert row.locator(".m-verdict").inner_text() == "well determined"
        assert row.locator(".m-verdict").get_attribute("title").startswith("well determined (+-")
        expect(page.locator("#model-axis-verdicts li")).to_have_count(2)
        page.click("#model-use")
        expect(page.locator("#model-origin")).to_have_attribute("data-origin", "overlay")
        expect(row.locator(".m-used")).to_have_text(row.locator(".m-identified").inner_text())
        assert station.client.get("/api/v1/model").json()["origin"] == "overlay"
        page.click("#model-revert")
        expect(page.locator("#model-origin")).to_have_attribute("data-origin", "vehicle file")
        # the manoeuvre form reports the station's refusal (disarmed)
        page.click("#model-start")
        expect(page.locator("#model-start-error")).to_contain_text("arm first")
        page.click("#tab-gains")
        expect(page.locator("#panel-model")).to_be_hidden()
        expect(page.locator("#panel-gains")).to_be_visible()
        expect(page.locator("#tab-model")).to_have_attribute("aria-selected", "false")
    finally:
        ctx.close()
    assert errors == [], errors
