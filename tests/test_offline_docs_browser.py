"""The API docs on a station with no internet, in Debian's Chromium: every request the page makes
to another host than the station's is aborted, and /docs must still show every operation."""

from urllib.parse import urlsplit

import pytest
from playwright.sync_api import expect

from tests.pages import new_page
from tests.stations import running

pytestmark = [pytest.mark.browser, pytest.mark.station]

HTTP_METHODS = {"get", "put", "post", "delete", "patch", "head", "options"}


@pytest.fixture(scope="module")
def station():
    yield from running()  # idle: the docs need no flight, so the world runs at real time


def test_docs_render_with_the_internet_cut_off(browser, station):
    spec = station.client.get("/openapi.json").json()
    operations = sum(1 for item in spec["paths"].values() for m in item if m in HTTP_METHODS)
    assert operations > 40  # the whole API, not an empty schema
    asked: list[str] = []
    cut: list[str] = []

    def offline(route):
        url = route.request.url
        asked.append(url)
        if urlsplit(url).hostname == "127.0.0.1":
            route.continue_()
        else:
            cut.append(url)
            route.abort("internetdisconnected")

    with new_page(browser, width=1280, height=900) as pg:
        pg.route("**/*", offline)
        pg.goto(f"{station.url}/docs")  # no token: the docs hold no vehicle data
        status = pg.locator(".opblock-get", has=pg.locator('.opblock-summary-path[data-path="/api/v1/status"]'))
        expect(status).to_be_visible(timeout=15_000)
        expect(status.locator(".opblock-summary-method")).to_have_text("GET")
        expect(pg.locator(".opblock")).to_have_count(operations)
    assert cut == [], f"requests that needed the internet: {cut}"
    served = {urlsplit(u).path for u in asked}
    assert {"/docs", "/openapi.json", "/vendor/swagger-ui-dist/swagger-ui-bundle.js",
            "/vendor/swagger-ui-dist/swagger-ui.css"} <= served, served
