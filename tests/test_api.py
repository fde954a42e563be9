"""REST API v1 against a real `gcs run` on a free loopback port (uvicorn, real sockets)."""

import time

import pytest

from gcs.offline.bench.launch import StationProcess
from tests.stations import reset, running

pytestmark = pytest.mark.station

REQUIRED = {"t", "depth_m", "depth_ref_m", "yaw_deg", "yaw_ref_deg", "roll_deg", "pitch_deg",
            "depth_rate_mps", "yaw_rate_dps", "tau_heave_n", "tau_yaw_nm", "thrust_n", "armed",
            "auto_depth", "auto_heading"}


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0)


@pytest.fixture()
def api(station):
    yield station.client
    reset(station.client)


def test_status_shape(api):
    s = api.get("/api/v1/status").json()
    assert s["link"] == {"kind": "sim", "ok": True}
    assert s["loop"]["rate_hz"] == 20.0
    assert s["time_scale"] == 10.0
    assert {"jitter_p50_ms", "jitter_p99_ms", "overruns"} <= set(s["loop"])
    assert s["armed"] is False and s["modes"] == {"auto_depth": False, "auto_heading": False}
    assert isinstance(s["alarms"], list)


def test_telemetry_has_the_documented_fields_and_time_moves(api):
    a = api.get("/api/v1/telemetry").json()
    assert REQUIRED <= set(a)
    assert len(a["thrust_n"]) == 6
    deadline = time.monotonic() + 10
    while (b := api.get("/api/v1/telemetry").json())["t"] == a["t"]:
        assert time.monotonic() < deadline, "vehicle time stood still"
        time.sleep(0.02)
    # vehicle time advances in whole 50 ms periods
    steps = (b["t"] - a["t"]) / 0.05
    assert round(steps) >= 1 and steps == pytest.approx(round(steps), abs=1e-6)


def test_arm_modes_and_partial_update(api):
    assert api.post("/api/v1/arm").json()["armed"] is True
    assert api.put("/api/v1/modes", json={"auto_depth": True}).json() == {"auto_depth": True,
                                                                         "auto_heading": False}
    assert api.put("/api/v1/modes", json={"auto_heading": True}).json() == {"auto_depth": True,
                                                                           "auto_heading": True}
    assert api.post("/api/v1/disarm").json()["armed"] is False


def test_gains_put_and_preset(api):
    new = {"b_p": 30.0, "d_p": None, "mu_p": 1.0, "b_d": 6.0, "d_d": 0.3, "mu_d": 0.5}
    r = api.put("/api/v1/gains/depth", json=new)
    assert r.status_code == 200
    g = api.get("/api/v1/gains").json()
    assert g["depth"]["b_p"] == 30.0 and g["depth"]["d_p"] is None and g["depth"]["mu_d"] == 0.5
    assert g["yaw"]["b_p"] == 4.0  # untouched
    g = api.post("/api/v1/gains/preset", json={"name": "paper-case1"}).json()
    assert g["depth"] == {"b_p": 70.0, "d_p": None, "mu_p": 1.0, "b_d": 5.0, "d_d": None,
                          "mu_d": 1.0, "k_i": 0.0, "i_limit": 0.0}
    assert set(api.get("/api/v1/gains/presets").json()) == {"paper-case1", "paper-case2"}


def test_auto_depth_holds_a_setpoint(station, api):
    api.post("/api/v1/arm")
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    api.put("/api/v1/setpoint", json={"depth_m": 0.5, "yaw_deg": 30.0})
    t0 = api.get("/api/v1/telemetry").json()["t"]
    s = station.wait_for(lambda s: s["t"] > t0 + 15.0)
    assert s["depth_ref_m"] == 0.5 and s["yaw_ref_deg"] == pytest.approx(30.0)
    assert s["depth_m"] == pytest.approx(0.5, abs=0.01)
    assert s["yaw_deg"] == pytest.approx(30.0, abs=0.2)
    # buoyancy compensation: holding depth takes about +9 N of downward thrust
    assert s["tau_heave_n"] == pytest.approx(9.0, abs=2.0)


def test_buoyancy_disturbance_gives_the_paper_case1_steady_error(station, api):
    api.post("/api/v1/gains/preset", json={"name": "paper-case1"})
    api.post("/api/v1/arm")
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    api.put("/api/v1/setpoint", json={"depth_m": 0.6})
    r = api.post("/api/v1/sim/disturbance", json={"buoyancy_n": 7.7, "damping_scale": {"yaw": 1.9}})
    assert r.json()["buoyancy_n"] == 7.7 and r.json()["damping_scale"]["yaw"] == 1.9
    t0 = api.get("/api/v1/telemetry").json()["t"]
    s = station.wait_for(lambda s: s["t"] > t0 + 20.0)
    assert s["depth_err_m"] == pytest.approx(-7.7 / 70.0, abs=0.006)


def test_trajectory_progress_and_cancel(station, api):
    api.post("/api/v1/arm")
    api.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
    r = api.post("/api/v1/trajectory", json={"depth_m": [[0, 0.2], [10, 0.8]], "yaw_deg": [[5, 90]]})
    assert r.status_code == 200
    tr = r.json()
    assert tr["active"] is True and tr["duration_s"] == 10.0
    assert tr["yaw_deg"][-1] == [5.0, pytest.approx(90.0)]
    # both axes started on the tick that applied the command: the reference follows the
    # minimum-jerk law 0.2 + 0.6 (10 x^3 - 15 x^4 + 6 x^5), x = (t - started) / 10, from there
    started = tr["started_t"]
    assert set(started) == {"depth_m", "yaw_deg"} and started["depth_m"] == started["yaw_deg"]
    s = station.wait_for(lambda s: s["t"] > started["depth_m"] + 5.0)
    x = (s["t"] - started["depth_m"]) / 10.0
    assert s["depth_ref_m"] == pytest.approx(0.2 + 0.6 * (10 * x**3 - 15 * x**4 + 6 * x**5), abs=1e-9)
    assert 0.5 < s["depth_ref_m"] < 0.8 and s["yaw_ref_deg"] == pytest.approx(90.0)
    mid = api.get("/api/v1/trajectory").json()
    assert 5.0 <= mid["elapsed_s"] < 10.0
    held = api.delete("/api/v1/trajectory").json()
    assert held["active"] is False
    a = api.get("/api/v1/telemetry").json()["depth_ref_m"]
    b = station.wait_for(lambda s: s["t"] > 0, timeout=1)["depth_ref_m"]
    assert a == b and 0.45 < a < 0.8  # the reference holds where it was cancelled


@pytest.mark.parametrize(
    "method,path,body,field,allowed",
    [
        # the simulated pool's floor (1.2 m) less 0.1 m bounds a target, not the 100 m rating
        ("put", "/api/v1/setpoint", {"depth_m": -0.5}, "depth_m", "[0.0, 1.1] m"),
        ("put", "/api/v1/setpoint", {"depth_m": 150.0}, "depth_m", "[0.0, 1.1] m"),
        ("put", "/api/v1/gains/depth", {"b_p": 20, "d_p": 0.05, "mu_p": 1.5, "b_d": 13, "d_d": 0.25,
                                        "mu_d": 0.2}, "mu_p", "[0, 1]"),
        ("put", "/api/v1/gains/yaw", {"b_p": -4, "d_p": 0.1, "mu_p": 0.1, "b_d": 5, "d_d": 0.25,
                                      "mu_d": 0.2}, "b_p", "[0.001, 10000]"),
        ("put", "/api/v1/gains/roll", {"b_p": 4, "d_p": 0.1, "mu_p": 0.1, "b_d": 5, "d_d": 0.25,
                                       "mu_d": 0.2}, "axis", "depth, yaw"),
        ("post", "/api/v1/sim/disturbance", {"damping_scale": {"twist": 2}}, "damping_scale.twist", "yaw"),
        ("post", "/api/v1/sim/disturbance", {"current_mps": [9, 0, 0]}, "current_mps[0]", "[-5, 5]"),
        ("post", "/api/v1/trajectory", {"depth_m": [[0, 0.2], [0, 0.4]]}, "depth_m", "greater"),
        ("post", "/api/v1/gains/preset", {"name": "case3"}, "name", "paper-case1"),
    ],
)
def test_bad_input_is_refused_by_name_and_costs_nothing(api, method, path, body, field, allowed):
    before = api.get("/api/v1/status").json()
    gains = api.get("/api/v1/gains").json()
    ref = api.get("/api/v1/telemetry").json()["depth_ref_m"]
    r = getattr(api, method)(path, json=body)
    assert r.status_code == 422
    item = r.json()["detail"][0]
    assert item["field"] == field
    assert allowed in item["msg"]
    assert api.get("/api/v1/gains").json() == gains
    assert api.get("/api/v1/telemetry").json()["depth_ref_m"] == ref
    after = api.get("/api/v1/status").json()
    assert after["loop"]["ticks"] > before["loop"]["ticks"]  # the loop kept running


def test_non_finite_numbers_are_refused(api):
    r = api.put("/api/v1/setpoint", content=b'{"depth_m": NaN}',
                headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "depth_m" and "finite" in r.json()["detail"][0]["msg"]
    r = api.put("/api/v1/gains/depth", content=b'{"b_p": Infinity, "d_p": null, "mu_p": 1, "b_d": 5,'
                b' "d_d": null, "mu_d": 1}', headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "b_p"


def test_type_errors_name_the_field(api):
    r = api.put("/api/v1/setpoint", json={"depth_m": "deep"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["field"] == "depth_m" and r.json()["detail"][0]["value"] == "deep"
    r = api.put("/api/v1/modes", json={"auto_depth": True, "warp": 9})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "warp"


def test_openapi_documents_the_contract(api):
    spec = api.get("/openapi.json").json()
    paths = spec["paths"]
    for p in ("/api/v1/status", "/api/v1/telemetry", "/api/v1/arm", "/api/v1/disarm", "/api/v1/modes",
              "/api/v1/gains", "/api/v1/gains/{axis}", "/api/v1/gains/preset", "/api/v1/setpoint",
              "/api/v1/trajectory", "/api/v1/sim/disturbance"):
        assert p in paths
    assert api.get("/docs").status_code == 200


def test_dashboard_and_vendor_files_are_served(api):
    assert "<html" in api.get("/").text.lower()
    r = api.get("/vendor/uplot/dist/uPlot.esm.js")
    assert r.status_code == 200 and "export" in r.text


def test_sigterm_commands_neutral_then_stops():
    s = StationProcess(time_scale=10.0)
    s.client.post("/api/v1/arm")
    s.client.put("/api/v1/modes", json={"auto_depth": True})
    s.stop()
    out = s.output()
    assert s.proc.returncode == 0
    assert out.index("neutral thrust commanded") < out.index("gcs: stopped")
