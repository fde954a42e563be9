"""The charts' history kept by the station (gcs/server/history.py) and its two endpoints
(gcs/server/api/history.py): one row per 50 ms bucket whatever the loop rate, bounded to the
longest chart window, starting again when vehicle time does; GET /api/v1/telemetry/history on
a real `gcs run` at 50 Hz, GET /api/v1/replay/overview against the dive file read back with the
mcap library, and every refusal naming the field, the value and the range."""

from __future__ import annotations

import math
from itertools import pairwise

import httpx
import pytest

from gcs.recording import schemas
from gcs.server.history import LiveHistory
from gcs.shared.telemetry import FIELDS, TelemetrySample
from tests.recording_files import fly_a_dive, read_dive
from tests.stations import running


def tick(t: float, **kw) -> TelemetrySample:
    """A synthetic sample at vehicle time ``t`` (depth = t, to tell rows apart)."""
    fields = dict.fromkeys(FIELDS, 0.0)
    fields.update(t=t, seq=0, depth_m=t, thrust_n=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), saturated=False, armed=True,
                  auto_depth=True, auto_heading=False)
    fields.update(kw)
    return TelemetrySample(**fields)


def feed(h: LiveHistory, rate_hz: float, seconds: float, start: float = 0.0) -> None:
    for k in range(int(round(seconds * rate_hz)) + 1):
        h.on_telemetry(tick(start + k / rate_hz))


# --- the history itself (no station) -----------------------------------------------------------

@pytest.mark.parametrize(("rate_hz", "first_six"), [
    (20, [0.0, 0.05, 0.10, 0.15, 0.20, 0.25]),
    # 50 Hz ticks at 0, 0.02, 0.04 | 0.06, 0.08 | 0.10, 0.12, 0.14 | 0.16, 0.18 | 0.20 ...: the
    # first of each 50 ms bucket
    (50, [0.0, 0.06, 0.10, 0.16, 0.20, 0.26]),
    (100, [0.0, 0.05, 0.10, 0.15, 0.20, 0.25]),
])
def test_one_row_per_fifty_ms_whatever_the_loop_rate(rate_hz, first_six):
    h = LiveHistory()
    feed(h, rate_hz, 10.0)
    rows = h.rows(10.0)
    t = [r[0] for r in rows]
    assert t[:6] == pytest.approx(first_six, abs=1e-9)
    assert len(rows) == 201  # buckets 0 .. 200 of 10 s, each exactly once
    assert [math.floor(x * 20 + 1e-6) for x in t] == list(range(201))
    assert t[-1] == pytest.approx(10.0)


def test_bounded_to_the_longest_window_and_the_last_seconds_asked():
    h = LiveHistory()
    feed(h, 100, 400.0)  # 40,001 ticks
    assert len(h._rows) == 6001  # 300 s at 20 Hz, the longest chart window, whatever was fed
    rows = h.rows(300.0)
    assert len(rows) == 6001
    assert rows[0][0] == pytest.approx(100.0) and rows[-1][0] == pytest.approx(400.0)
    last = h.rows(1.0)
    assert [r[0] for r in last] == pytest.approx([399.0 + k * 0.05 for k in range(21)])


def test_a_row_holds_the_charted_fields_and_json_has_no_nan():
    h = LiveHistory()
    h.on_telemetry(tick(1.0, depth_ref_m=math.nan, yaw_deg=45.5, thrust_n=(0.5, math.inf, 0.0, 0.0, 0.0, -1.0)))
    (r,) = h.rows(5.0)
    # (t, depth_m, depth_ref_m, depth_err_m, yaw_deg, yaw_ref_deg, yaw_err_deg, tau_heave_n,
    #  tau_yaw_nm, thrust_n, armed, auto_depth, auto_heading)
    assert r == (1.0, 1.0, None, 0.0, 45.5, 0.0, 0.0, 0.0, 0.0, [0.5, None, 0.0, 0.0, 0.0, -1.0], True, True, False)


def test_vehicle_time_going_back_starts_the_history_again():
    h = LiveHistory()
    feed(h, 20, 10.0)
    feed(h, 20, 2.0, start=0.0)  # a new control process: its time starts at 0 again
    t = [r[0] for r in h.rows(300.0)]
    assert t == pytest.approx([k * 0.05 for k in range(41)])


# --- the endpoints on a real station -----------------------------------------------------------

@pytest.fixture(scope="module")
def station(folder):
    """One `gcs run` for the module, at 50 Hz (more ticks than chart rows), ten times real time."""
    yield from running("--rate", "50", "--recordings", str(folder), time_scale=10.0)


def refusal(r: httpx.Response) -> dict:
    assert r.status_code == 422, r.text
    (d,) = r.json()["detail"]
    return d


@pytest.mark.station
def test_history_endpoint_gives_the_last_seconds_at_twenty_hz(station):
    c = station.client
    station.wait_for(lambda s: s["t"] > 8.0)
    now = c.get("/api/v1/telemetry").json()["t"]
    a = c.get("/api/v1/telemetry/history", params={"seconds": 5}).json()
    assert a["time_base"] == "vehicle" and a["rate_hz"] == 20.0 and a["seconds"] == 5.0
    assert a["units"] == {"t": "s", "depth_m": "m", "depth_ref_m": "m", "depth_err_m": "m", "yaw_deg": "deg",
                          "yaw_ref_deg": "deg", "yaw_err_deg": "deg", "tau_heave_n": "N", "tau_yaw_nm": "N*m",
                          "thrust_n": "N", "armed": "", "auto_depth": "", "auto_heading": ""}
    cols = a["columns"]
    t = cols["t"]
    assert {len(v) for v in cols.values()} == {len(t)}
    assert len(t) in (100, 101)  # 5 s of 50 ms buckets, both ends kept
    assert t[-1] - t[0] <= 5.0 + 1e-9
    # a 50 Hz loop into 50 ms buckets: 0.04 and 0.06 s apart, never a tick doubled or skipped
    gaps = {round(b - a_, 6) for a_, b in pairwise(t)}
    assert gaps <= {0.04, 0.06}, gaps
    assert now - 1.0 < t[-1] <= now + 1.0  # the live vehicle time, not another clock
    assert all(len(th) == 6 for th in cols["thrust_n"])
    # the same access as the telemetry: an observer reads it, nobody without a token does
    obs = httpx.get(f"{station.url}/api/v1/telemetry/history?seconds=2",
                    headers={"Authorization": f"Bearer {station.observer_token}"})
    assert obs.status_code == 200 and len(obs.json()["columns"]["t"]) in (40, 41)
    assert httpx.get(f"{station.url}/api/v1/telemetry/history").status_code == 401


@pytest.mark.station
@pytest.mark.parametrize("value", ["abc", "0.5", "301", "nan", "inf", ""])
def test_history_seconds_out_of_range_is_refused(station, value):
    d = refusal(station.client.get("/api/v1/telemetry/history", params={"seconds": value}))
    assert d["field"] == "seconds" and d["value"] == value
    assert "[1, 300] s" in d["msg"], d


@pytest.fixture(scope="module")
def dive(station, folder):
    rid = fly_a_dive(station, vehicle_seconds=3.0)
    msgs = read_dive(folder / f"{rid}.mcap")["messages"][schemas.TELEMETRY]
    t0 = msgs[0][0]
    return rid, [((log - t0) / 1e9, m) for log, _, m in msgs]  # (dive time, recorded sample)


@pytest.fixture()
def replaying(station, dive):
    assert station.client.get("/api/v1/replay/overview").status_code == 409  # live: no dive on show
    r = station.client.post("/api/v1/replay", json={"recording": dive[0]})
    assert r.status_code == 200, r.text
    yield r.json()["replay"]
    station.client.delete("/api/v1/replay")


def first_of_each(recorded, a: float, b: float, step: float):
    """By hand: the first recorded sample of each ``step`` bucket in [a, b], and the last one."""
    out, last_b = [], None
    for x in recorded:
        if a - 1e-9 <= x[0] <= b + 1e-9:
            k = math.floor(x[0] / step + 1e-6)
            if k != last_b:
                out.append(x)
                last_b = k
    inside = [x for x in recorded if x[0] <= b + 1e-9]
    if out[-1] is not inside[-1]:
        out.append(inside[-1])
    return out


@pytest.mark.station
def test_the_dive_on_show_whole_and_a_stretch_of_it(station, dive, replaying):
    _, recorded = dive
    dur = replaying["duration_s"]
    assert dur == pytest.approx(recorded[-1][0])
    whole = station.client.get("/api/v1/replay/overview", params={"points": 10}).json()
    assert whole["time_base"] == "dive" and whole["recording"] == dive[0] and whole["from_s"] == 0.0
    assert whole["step_s"] == pytest.approx(dur / 10)
    want = first_of_each(recorded, 0.0, dur, dur / 10)
    cols = whole["columns"]
    assert cols["t"] == pytest.approx([ts for ts, _ in want], abs=1e-6)
    assert cols["t"][0] == 0.0 and cols["t"][-1] == pytest.approx(dur)
    assert 10 <= len(cols["t"]) <= 12
    for name in ("depth_m", "depth_ref_m", "yaw_deg", "tau_heave_n", "thrust_n", "armed"):
        assert cols[name] == [m[name] for _, m in want], name
    # a stretch at the charts' rate: the first of each 50 ms from 1 s to 2 s of the dive
    part = station.client.get("/api/v1/replay/overview", params={"from_s": 1, "to_s": 2, "points": 20}).json()
    want = first_of_each(recorded, 1.0, 2.0, 0.05)
    assert part["columns"]["t"] == pytest.approx([ts for ts, _ in want], abs=1e-6)
    assert part["columns"]["yaw_deg"] == [m["yaw_deg"] for _, m in want]
    # the live history stays live meanwhile: vehicle time, not the dive's
    live = station.client.get("/api/v1/telemetry").json()["t"]
    hist = station.client.get("/api/v1/telemetry/history", params={"seconds": 2}).json()
    assert hist["time_base"] == "vehicle" and hist["columns"]["t"][-1] == pytest.approx(live, abs=1.0)


@pytest.mark.station
@pytest.mark.parametrize(("params", "field", "allowed"), [
    ({"points": "1"}, "points", "[2, 12000] (an integer)"),
    ({"points": "2.5"}, "points", "[2, 12000] (an integer)"),
    ({"points": "many"}, "points", "[2, 12000] (an integer)"),
    ({"from_s": "-1"}, "from_s", "[0, {dur}] s"),
    ({"to_s": "1e6"}, "to_s", "[0, {dur}] s"),
    ({"from_s": "2", "to_s": "1"}, "to_s", "from_s < to_s, both in [0, {dur}] s"),
])
def test_overview_parameters_out_of_range_are_refused(station, replaying, params, field, allowed):
    d = refusal(station.client.get("/api/v1/replay/overview", params=params))
    assert d["field"] == field and d["value"] == params[field]
    assert allowed.format(dur=f"{replaying['duration_s']:g}") in d["msg"], d
