"""Browser pages of the tests: a fresh context per page with its script errors collected (an
error fails the test that caused it), and the pilot dashboard opened as the only pilot."""

from __future__ import annotations

import contextlib

from playwright.sync_api import expect

from tests.waiting import wait_until


@contextlib.contextmanager
def new_page(browser, *, width: int = 1500, height: int = 950, **context_kw):
    ctx = browser.new_context(viewport={"width": width, "height": height}, **context_kw)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    try:
        yield pg
    finally:
        ctx.close()
    assert errors == [], f"page errors: {errors}"


def nobody_holds_control(station) -> None:
    """The test's REST client lets go, and the pages of earlier tests are gone (a closed page's
    websocket may take a moment to close on the station, and holds the lease until it does)."""
    station.client.post("/api/v1/control/release")
    wait_until(lambda: station.client.get("/api/v1/control").json()["holder"] is None,
               "the earlier pages letting go of control")


def open_dashboard(pg, station, *, timeout_ms: int = 15000) -> None:
    """The pilot dashboard, connected and holding control (so its command controls are live)."""
    nobody_holds_control(station)
    pg.goto(station.page_url("/"))
    expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=timeout_ms)
    expect(pg.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=timeout_ms)


def arm_and_hold_depth(pg, depth_m: float, *, timeout_ms: int = 10000) -> None:
    """What a pilot does first: arm through the dialog, engage auto depth and send a depth
    set-point, each with the dashboard's own controls."""
    pg.locator("#arm-button").click()
    pg.locator("#arm-confirm").click()
    expect(pg.locator("#status-armed")).to_have_attribute("data-armed", "true", timeout=timeout_ms)
    pg.locator("#auto-depth-toggle").check()
    pg.locator("#setpoint-depth").fill(str(depth_m))
    pg.locator("#setpoint-depth-send").click()
