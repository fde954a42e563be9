"""A pilot's dashboard whose network path drops for a few seconds, in Chromium, against a real
`gcs run` reached through a relay that the test cuts (tests/tcp_cut.py): the page resumes as the
same dashboard, holding control throughout, the no-pilot failsafe never fires, its REST calls
act as before, and its panels show what happened while it was away."""

from __future__ import annotations

import time

import pytest
from playwright.sync_api import expect

from tests.pages import arm_and_hold_depth, new_page, nobody_holds_control
from tests.stations import running
from tests.tcp_cut import CutRelay
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]

#: The events that would say the lease moved or the failsafe acted.
LEASE_MOVES = {"control_taken", "control_released", "pilot_lost"}


@pytest.fixture(scope="module")
def station():
    # real time: the lease's grace and the no-pilot failsafe's 5 s are seconds of the pilot's
    yield from running(view=False, time_scale=1.0)


@pytest.fixture()
def relay(station):
    r = CutRelay(station.port)
    yield r
    r.close()


def events_after(station, first_id: int) -> list[dict]:
    return [e for e in station.client.get("/api/v1/events").json() if e["id"] > first_id]


def last_event_id(station) -> int:
    ev = station.client.get("/api/v1/events").json()
    return ev[-1]["id"] if ev else 0


def fly_through(pg, station, relay) -> str:
    """The pilot's dashboard opened through the relay, holding control, armed and holding
    0.4 m: its client id."""
    nobody_holds_control(station)
    pg.goto(f"{relay.url}/?token={station.token}")
    expect(pg.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=15000)
    arm_and_hold_depth(pg, 0.4)
    return pg.evaluate("window.gcs.auth.clientId")


def test_a_three_second_drop_keeps_the_dashboard_its_lease_and_no_failsafe(browser, station, relay):
    with new_page(browser) as pg:
        cid = fly_through(pg, station, relay)
        assert station.client.get("/api/v1/control").json()["holder"]["client_id"] == cid
        first = last_event_id(station)

        relay.cut(3.0)
        expect(pg.locator("#status-ws")).not_to_have_attribute("data-state", "open", timeout=10000)
        # the station kept the lease for the dropped page: away, still the holder
        holder = wait_until(lambda: (h := station.client.get("/api/v1/control").json()["holder"]) and h["away"] and h,
                            "the station seeing the drop", timeout=15)
        assert holder["client_id"] == cid
        expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=15000)
        assert relay.resets >= 1

        # the same dashboard, holding control, never released, and no failsafe
        assert pg.evaluate("window.gcs.auth.clientId") == cid
        expect(pg.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=5000)
        h = station.client.get("/api/v1/control").json()["holder"]
        assert h["client_id"] == cid and h["away"] is False
        codes = [e["code"] for e in events_after(station, first)]
        assert "pilot_connection_dropped" in codes and "pilot_connection_resumed" in codes, codes
        assert codes.index("pilot_connection_dropped") < codes.index("pilot_connection_resumed")
        assert not LEASE_MOVES & set(codes), codes
        assert station.client.get("/api/v1/status").json()["armed"] is True
        # its REST calls act as this dashboard (the secret of its hello), holding the lease
        pg.locator("#setpoint-depth").fill("0.6")
        pg.locator("#setpoint-depth-send").click()
        wait_until(lambda: abs(station.client.get("/api/v1/setpoint").json()["depth_m"] - 0.6) < 1e-9,
                   "the set-point sent after the drop", timeout=10)
        station.client.post("/api/v1/control/take")
        station.client.post("/api/v1/disarm")


def test_a_drop_longer_than_the_grace_frees_the_lease_and_a_job_that_ended_meanwhile_is_shown(
        browser, station, relay):
    with new_page(browser) as pg:
        cid = fly_through(pg, station, relay)
        first = last_event_id(station)
        pg.locator("#tab-tuning").click()
        relay.cut(60.0)
        t0 = time.monotonic()
        r = station.client.post("/api/v1/tuning/jobs", json={"kind": "study", "gains": "paper-case2",
                                                             "n_vehicles": 2, "uncertainty": "default"})
        assert r.status_code == 202, r.text
        job = r.json()["id"]
        wait_until(lambda: station.client.get(f"/api/v1/tuning/jobs/{job}").json()["state"] == "done",
                   "the study", timeout=300)
        # away longer than the grace: the lease is free again (nobody else was handed it meanwhile)
        wait_until(lambda: station.client.get("/api/v1/control").json()["holder"] is None,
                   "the lease's grace running out", timeout=30)
        assert time.monotonic() - t0 >= 10.0 - 0.5  # ControlLease.away_grace_s: not sooner
        # a pilot really gone is no pilot from the drop: the failsafe's 5 s ran out inside the
        # lease's 10 s grace, before the lease was let go
        codes = [e["code"] for e in events_after(station, first)]
        order = [codes.index(c) for c in ("pilot_connection_dropped", "pilot_lost", "control_released")]
        assert order == sorted(order), codes
        assert "pilot_connection_resumed" not in codes
        relay.cut_until = 0.0  # the path is back
        expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=20000)
        # a new dashboard identity (the old one was let go), and the job as it ended
        assert pg.evaluate("window.gcs.auth.clientId") != cid
        status = pg.locator("#tuning-status")
        expect(status).to_have_attribute("data-job", str(job), timeout=10000)
        expect(status).to_have_attribute("data-state", "done")
        station.client.post("/api/v1/control/take")
        station.client.post("/api/v1/disarm")
