"""The dashboard's charts in Debian's Chromium against a real `gcs run`: full at once after a
reload and for a second observer (the station's history), one time base with replay (dive time,
the whole dive with uPlot's cursor at the replay position, which a seek moves without clearing
anything), the errors chart's right axis labelled, and each chart's CSV and PNG export."""

from __future__ import annotations

import base64
import contextlib
import csv
import io
import struct
from itertools import pairwise
from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.pages import new_page
from tests.recording_files import fly_a_dive
from tests.stations import reset, running
from tests.waiting import wait_until

pytestmark = [pytest.mark.browser, pytest.mark.station]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: In the page: a chart by its element id.
CHART = "(id) => window.gcs.charts.charts.find((c) => c.def.id === id)"
#: In the page: the chart's data as uPlot holds it.
DATA = f"(id) => ({CHART})(id).u.data.map((col) => Array.from(col))"


@pytest.fixture(scope="module")
def station(folder):
    """One station for the module, in real time: opening or reloading a page takes up to 15 s
    on this shared 2-core machine when it is busy, which must stay inside the charts' 30 s
    window for what came before the reload to be on show."""
    yield from running("--recordings", str(folder), time_scale=1.0)


#: Before the page's scripts: the vehicle time of the first sample its websocket brings, so a
#: test can tell the samples the page heard itself from those it was given as history.
FIRST_WS_SAMPLE = """(() => {
  window.__firstWsT = null;
  const Native = window.WebSocket;
  window.WebSocket = class extends Native {
    constructor(...args) {
      super(...args);
      this.addEventListener("message", (e) => {
        if (window.__firstWsT !== null) return;
        const m = JSON.parse(e.data);
        if (m.type === "telemetry" && typeof m.data?.t === "number") window.__firstWsT = m.data.t;
      });
    }
  };
})();"""


def observer_url(station) -> str:
    """Observers only watch: the test's REST client keeps the control lease."""
    return f"{station.url}/?token={station.observer_token}"


def vehicle_t(station) -> float:
    return station.client.get("/api/v1/telemetry").json()["t"]


def open_observer(pg, station) -> None:
    pg.add_init_script(FIRST_WS_SAMPLE)
    pg.goto(observer_url(station))
    expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=20000)


def charted(pg, chart_id: str = "chart-depth", timeout_ms: int = 5000) -> list[list]:
    """The chart's data once it holds any."""
    pg.wait_for_function(f"({CHART})('{chart_id}').u.data[0].length > 0", timeout=timeout_ms)
    return pg.evaluate(DATA, chart_id)


def given_history(pg, timeout_ms: int = 6000) -> float:
    """Wait (``timeout_ms`` from the socket's opening: at once, on a busy machine) until the
    page holds at least 5 s at 20 Hz of samples older than the first its websocket brought:
    the station's history. Returns that first websocket sample's vehicle time."""
    pg.wait_for_function("""() => {
      const t0 = window.__firstWsT;
      return t0 !== null && window.gcs.store.window(-Infinity, [])[0].filter((t) => t < t0).length >= 100;
    }""", timeout=timeout_ms)
    return pg.evaluate("window.__firstWsT")


@pytest.fixture(scope="module")
def watching(browser, station):
    """One observer's dashboard for most of the module's tests (each leaves it as it found it:
    a page costs this machine seconds to open)."""
    with new_page(browser) as pg:
        open_observer(pg, station)
        yield pg


@contextlib.contextmanager
def paused(pg):
    """The charts paused with their Pause button (the data they hold stops changing)."""
    button = pg.locator("#chart-pause")
    button.click()
    expect(button).to_have_attribute("aria-pressed", "true")
    try:
        yield
    finally:
        button.click()
        expect(button).to_have_attribute("aria-pressed", "false")


def no_gap_no_duplicate(pg) -> float:
    """The largest step between the store's times, which must all increase."""
    t = pg.evaluate("() => window.gcs.store.window(-Infinity, [])[0]")
    steps = [b - a for a, b in pairwise(t)]
    assert min(steps) > 0, "a sample twice"
    return max(steps)


def test_a_reload_draws_the_telemetry_from_before_it_at_once(watching, station):
    pg = watching
    t_open = vehicle_t(station)
    station.wait_for(lambda s: s["t"] >= t_open + 8.0)  # 8 s of telemetry shown, then a reload
    t_reload = vehicle_t(station)
    pg.reload()
    expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=20000)
    given_history(pg)
    for cid in ("chart-depth", "chart-yaw", "chart-errors", "chart-tau", "chart-thrust"):
        first = pg.evaluate(DATA, cid)[0][0]
        assert first < t_reload, (cid, first, t_reload)  # vehicle time, from before the reload
    # the history joined to the live samples after it: nothing twice, no hole (a sample the
    # station drops for a browser that falls behind is a step of 0.1 s, not a hole)
    assert no_gap_no_duplicate(pg) <= 0.25


#: In the page: the errors chart's right-axis labels with yaw errors up to each of ``maxima``
#: (the charts paused, the data put straight into uPlot inside its time window).
RIGHT_AXIS_FOR = f"""async (maxima) => {{
  const c = ({CHART})("chart-errors");
  const frame = () => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
  const x0 = c.u.scales.x.min;
  const out = {{}};
  for (const m of maxima) {{
    c.u.setData([[x0 + 1, x0 + 2, x0 + 3], [0, 0.01, -0.01], [0, m, -m / 2]]);
    await frame();
    out[m] = c.u.axes[2]._values;
  }}
  return out;
}}"""


def test_the_errors_charts_right_axis_has_ticks_with_units(watching, station):
    c = station.client
    reset(c)
    pg = watching
    # 1280 x 800: the laptop layout, whose short charts labelled the yaw-error axis "0" alone
    pg.set_viewport_size({"width": 1280, "height": 800})
    try:
        charted(pg, "chart-errors")
        c.post("/api/v1/arm")
        c.put("/api/v1/modes", json={"auto_depth": False, "auto_heading": True})
        yaw = c.get("/api/v1/telemetry").json()["yaw_deg"]
        c.put("/api/v1/setpoint", json={"yaw_deg": (yaw + 15.0) % 360})  # a 15° yaw error at the step
        pg.wait_for_function(f"({CHART})('chart-errors').u.data[2].some((v) => v !== null && Math.abs(v) > 10)")
        pg.wait_for_timeout(200)  # a redraw with it
        labels = pg.evaluate(f"({CHART})('chart-errors').u.axes[2]._values")
        assert len(set(labels)) >= 2 and all(v.endswith("°") for v in labels), labels
        with paused(pg):
            for m, got in pg.evaluate(RIGHT_AXIS_FOR, [1, 4, 7, 12, 16, 33, 60, 120, 179]).items():
                assert len(set(got)) >= 2, (m, got)
                values = [float(v.rstrip("°")) for v in got]
                assert all(v.endswith("°") for v in got) and values == [-v for v in reversed(values)], (m, got)
                assert max(values) >= float(m), (m, got)  # the top tick holds the largest error
    finally:
        pg.set_viewport_size({"width": 1500, "height": 950})
        reset(c)


@pytest.fixture(scope="module")
def dive(station):
    reset(station.client)
    return fly_a_dive(station, vehicle_seconds=8.0)



#: In the page: where uPlot's cursor stands on the chart, in its x units, and one pixel's worth.
CURSOR = f"""(id) => {{
  const u = ({CHART})(id).u;
  return {{ at: u.posToVal(u.cursor.left, "x"), px: (u.scales.x.max - u.scales.x.min) / u.over.clientWidth }};
}}"""


def cursor_at(pg, chart_id: str, time_s: float) -> bool:
    c = pg.evaluate(CURSOR, chart_id)
    return abs(c["at"] - time_s) <= c["px"]


def test_replay_says_so_and_a_seek_moves_the_whole_dive_cursor_keeping_the_charts(watching, station, dive):
    c = station.client
    pg = watching
    try:
        expect(pg.locator("#charts-title")).to_have_text("Live telemetry")
        r = c.post("/api/v1/replay", json={"recording": dive})
        assert r.status_code == 200, r.text
        dur = r.json()["replay"]["duration_s"]
        expect(pg.locator("#charts-title")).to_have_text("Replay", timeout=10000)
        expect(pg.locator("#charts")).to_have_attribute("data-mode", "replay")
        expect(pg.locator("#charts-timebase")).to_have_text("dive time")
        pg.wait_for_function("window.gcs.charts.dive !== null", timeout=10000)
        whole = {cid: charted(pg, cid) for cid in ("chart-depth", "chart-yaw")}
        for cid, data in whole.items():  # the whole dive, in dive time, at the charts' 20 Hz
            assert data[0][0] == 0.0 and data[0][-1] == pytest.approx(dur), cid
            assert len(data[0]) >= 20 * dur, cid
            assert pg.evaluate(f"({CHART})('{cid}').u.scales.x.max") == pytest.approx(dur)
        for at in (6.0, 2.0):  # forward, then back (the pilot's scrub bar: tests/test_dive_log_browser.py)
            assert c.post("/api/v1/replay/control", json={"action": "seek", "time_s": at}).status_code == 200
            wait_until(lambda at=at: cursor_at(pg, "chart-depth", at) and cursor_at(pg, "chart-yaw", at),
                       f"the whole-dive cursors at {at} s", timeout=10)
            for cid, data in whole.items():
                assert pg.evaluate(DATA, cid) == data, f"{cid}: its data changed with the seek"
            expect(pg.locator("#replay-time")).to_contain_text(f"0:0{at:.1f}")
            # the other charts: a window ending at the position, in the same dive time, filled
            # from the dive at once rather than cleared
            pg.wait_for_function(f"(at) => {{ const d = ({CHART})('chart-errors').u.data[0]; "
                                 "return d.length > 0 && d[0] < 0.5 && Math.abs(d[d.length - 1] - at) <= 0.051; }",
                                 arg=at, timeout=5000)
    finally:
        c.delete("/api/v1/replay")
    expect(pg.locator("#charts-title")).to_have_text("Live telemetry", timeout=10000)
    # vehicle time again: the live samples' times, far past the dive's length
    live_t = vehicle_t(station)
    pg.wait_for_function(f"(t) => {{ const d = ({CHART})('chart-depth').u.data[0]; return d[d.length - 1] > t - 2; }}",
                         arg=live_t, timeout=5000)
    assert live_t > dur + 10


def downloaded(pg, button: str):
    with pg.expect_download() as dl:
        pg.locator(button).click()
    return dl.value


def test_csv_export_is_the_charts_data_with_a_header_of_series_and_units(watching):
    pg = watching
    charted(pg)
    with paused(pg):
        for cid, header, wrap in [("chart-depth", ["vehicle time (s)", "depth (m)", "depth ref (m)"], False),
                                  ("chart-yaw", ["vehicle time (s)", "heading (°)", "heading ref (°)"], True)]:
            data = pg.evaluate(DATA, cid)
            dl = downloaded(pg, f"#{cid}-csv")
            assert dl.suggested_filename == f"{cid.removeprefix('chart-')}-live.csv"
            rows = list(csv.reader(io.StringIO(Path(dl.path()).read_text(encoding="utf-8"))))
            assert rows[0] == header
            assert len(rows) - 1 == len(data[0]) > 100
            for i, row in enumerate(rows[1:]):
                got = [None if v == "" else float(v) for v in row]
                assert got[0] == data[0][i] and [v is None for v in got] == [col[i] is None for col in data], i
                for v, col in zip(got[1:], data[1:], strict=True):  # headings in [0, 360): the chart unwraps them
                    if v is not None:
                        assert v == (pytest.approx(col[i] % 360, abs=1e-9) if wrap else col[i]), i


#: In the page: the PNG (base64) against the chart's canvas: pixels of the plot that differ,
#: and in the band above, the pixels of each series's legend colour and the title's.
PNG_AGAINST_CANVAS = f"""async ([id, b64, head]) => {{
  const c = ({CHART})(id);
  const src = c.u.ctx.canvas;
  const bytes = Uint8Array.from(atob(b64), (ch) => ch.charCodeAt(0));
  const img = await createImageBitmap(new Blob([bytes], {{ type: "image/png" }}),
                                      {{ colorSpaceConversion: "none", premultiplyAlpha: "none" }});
  const out = new OffscreenCanvas(img.width, img.height);
  const g = out.getContext("2d");
  g.drawImage(img, 0, 0);
  const plot = g.getImageData(0, head, src.width, src.height).data;
  // the canvas as the export lays it: over the band's background colour
  const bg = Array.from(g.getImageData(0, 0, 1, 1).data);
  const ref = new OffscreenCanvas(src.width, src.height);
  const rg = ref.getContext("2d");
  rg.fillStyle = `rgb(${{bg[0]}}, ${{bg[1]}}, ${{bg[2]}})`;
  rg.fillRect(0, 0, src.width, src.height);
  rg.drawImage(src, 0, 0);
  const want = rg.getImageData(0, 0, src.width, src.height).data;
  const same = (a, i, rgba) => rgba.every((v, k) => a[i + k] === v);
  let differ = 0;
  for (let i = 0; i < want.length; i += 4) if (!same(plot, i, Array.from(want.subarray(i, i + 4)))) differ++;
  const band = g.getImageData(0, 0, img.width, head).data;
  const pixels = (rgb) => {{
    let n = 0;
    for (let i = 0; i < band.length; i += 4) if (same(band, i, rgb)) n++;
    return n;
  }};
  const rgb = (hex) => [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16));
  const swatches = c.def.series.map((s) => pixels(rgb(s.stroke)));
  return {{ differ, ink: band.length / 4 - pixels(bg.slice(0, 3)), swatches }};
}}"""


def test_png_export_is_the_charts_canvas_under_its_title_and_legend(watching):
    pg = watching
    charted(pg, "chart-errors")
    with paused(pg):
        pg.wait_for_timeout(100)  # a frame drawn before the pause is on the canvas
        size = pg.evaluate(f"(() => {{ const cv = ({CHART})('chart-errors').u.ctx.canvas; "
                           "return [cv.width, cv.height, window.devicePixelRatio]; })()")
        dl = downloaded(pg, "#chart-errors-png")
        assert dl.suggested_filename == "errors-live.png"
        png = Path(dl.path()).read_bytes()
        assert png[:8] == PNG_MAGIC and png[12:16] == b"IHDR"
        width, height = struct.unpack(">II", png[16:24])
        head = round(22 * size[2])  # the title and legend band, 22 CSS pixels
        assert (width, height) == (size[0], size[1] + head)
        got = pg.evaluate(PNG_AGAINST_CANVAS, ["chart-errors", base64.b64encode(png).decode(), head])
        assert got["differ"] == 0  # the plot and axes are the canvas itself
        # each series's colour swatch (10 x 8 px) and the title and values in the band
        assert all(n >= 80 for n in got["swatches"]) and got["ink"] > 300, got


def test_a_second_observer_has_a_full_window_at_once(browser, station, watching):
    with new_page(browser) as second:
        # last in the module: the station has flown more than the charts' 30 s window by now
        station.wait_for(lambda s: s["t"] >= 32.0, timeout=40.0)
        open_observer(second, station)
        t_ws = given_history(second)
        pg_t = second.evaluate(DATA, "chart-depth")[0]
        # the whole 30 s window, most of it from before the page's own first sample
        assert pg_t[0] < t_ws - 5.0 and pg_t[-1] - pg_t[0] >= 29.0, (pg_t[0], pg_t[-1], t_ws)
        assert no_gap_no_duplicate(second) <= 0.25
