"""The lease cannot be borrowed, as the pilot sees it in Debian's Chromium: the dashboard's REST
calls carry its secret, and a request presenting its public id is refused and shown to it."""

import pytest
from playwright.sync_api import expect

from tests.stations import running

pytestmark = [pytest.mark.browser, pytest.mark.station]


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0, timeout=120)


def test_a_borrowed_identity_is_refused_and_the_dashboard_is_told(browser, station):
    ctx = browser.new_context(viewport={"width": 1400, "height": 900})
    page = ctx.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(station.page_url("/"))
        expect(page.locator("#control-holder")).to_have_attribute("data-you-hold", "true", timeout=30_000)
        public = page.evaluate("window.gcs.auth.clientId")  # this page's websocket, as everyone sees it
        assert station.client.get("/api/v1/control").json()["holder"]["client_id"] == public
        r = station.client.post("/api/v1/arm", headers={"X-GCS-Client": public})
        assert r.status_code == 403
        expect(page.locator("#toast")).to_contain_text("tried to act as this dashboard with its public client id",
                                                       timeout=15_000)
        assert station.client.get("/api/v1/status").json()["armed"] is False
        # the page's REST calls carry its secret, not its public id; that secret is its identity
        cid, sent = page.evaluate("[window.gcs.auth.clientId, window.gcs.auth.headers()['X-GCS-Client']]")
        assert cid == public and sent and sent != public
        r = station.client.post("/api/v1/control/take", headers={"X-GCS-Client": sent})
        assert r.status_code == 200 and r.json()["you_hold"] is True
    finally:
        ctx.close()
    assert errors == [], errors
