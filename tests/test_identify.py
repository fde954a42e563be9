"""System identification: the manoeuvre, the estimator on a perturbed simulated plant, the
overlay, the nominal-model command, the bad-input messages, and the command line."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from gcs.control.estimator import DepthRateFilter
from gcs.control.gains import AxisGains
from gcs.flight import commands as cmd
from gcs.identify import manoeuvre as mv
from gcs.identify.bench import PERTURBATION, compare
from gcs.identify.command import axis_models
from gcs.identify.data import IdentificationError, raw_depth
from gcs.identify.estimate import Window
from gcs.identify.report import identify
from gcs.identify.simulate import fly_identification, perturbed
from gcs.link.sim_link import SimLink
from gcs.recording import schemas
from gcs.server.station import Station
from gcs.shared.clock import SteppedClock
from sim.errors import RangeError
from sim.overlay import apply_overlay, dump_overlay, load_overlay, nominal_values
from tests.recording_files import read_dive, validator

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def plant(l2rov):
    return perturbed(l2rov, **PERTURBATION)


@pytest.fixture(scope="module")
def dive(tmp_path_factory, l2rov, plant):
    """The identification manoeuvre flown for 150 s on the perturbed plant, sensor noise on."""
    return fly_identification(tmp_path_factory.mktemp("identify"), l2rov, plant, duration_s=150.0)


@pytest.fixture(scope="module")
def report(dive):
    return identify(dive)


# --- the estimator on the simulator ------------------------------------------------------------


def test_the_perturbed_parameters_come_back_within_their_tolerances(report, plant, l2rov):
    true = nominal_values(plant)
    # the plant really is perturbed from the file the station believes: 80 -> 120 N s/m,
    # 0.65 + 0.39 -> 0.65 + 0.273 kg m^2, 9 -> 12 N, 0.08 -> 0.15 s
    assert true[("heave", "linear_damping")] == pytest.approx(120.0)
    assert true[("yaw", "inertia")] == pytest.approx(0.923)
    assert true[("heave", "net_buoyancy")] == pytest.approx(12.0)
    assert l2rov.thrusters[0].time_constant_s == 0.08 and true[("heave", "time_constant")] == 0.15
    got = {(axis, p): e for axis, a in report["axes"].items() for p, e in a["parameters"].items()}
    for key in [("heave", "linear_damping"), ("yaw", "inertia"), ("heave", "time_constant"),
                ("yaw", "time_constant"), ("heave", "inertia"), ("yaw", "linear_damping")]:
        assert got[key]["value"] == pytest.approx(true[key], rel=0.10), key
    assert abs(got[("heave", "net_buoyancy")]["value"] - 12.0) <= 0.3
    for key, e in got.items():
        lo, hi = e["ci95"]
        assert lo <= true[key] <= hi, (key, true[key], e)
    # the vehicle file's values are reported beside the estimates
    assert got[("heave", "linear_damping")]["nominal"] == 80.0
    assert got[("heave", "inertia")]["nominal"] == pytest.approx(28.0 + 38.7)


def test_quadratic_damping_of_a_linear_plant_is_reported_as_not_seen(report):
    for axis in ("heave", "yaw"):
        q = report["axes"][axis]["parameters"]["quadratic_damping"]
        assert q["value"] == 0.0
        assert q["ci95"][0] <= 0.0 <= q["ci95"][1]
        assert q["verdict"].startswith("not distinguishable from zero")


def test_held_out_fit_and_excitation_are_reported_in_words(report):
    for axis in ("heave", "yaw"):
        a = report["axes"][axis]
        assert 0.0 < a["nrmse_heldout"] < 0.3
        assert 1.0 <= a["condition_number"] < 30.0
        assert a["verdict"].startswith("the manoeuvre told the parameters apart")
        assert a["saturated_fraction"] < 0.05
        # the prediction is a simulation of data the fit did not see: same length, close
        p = a["prediction"]
        meas, pred = np.array(p["measured"]), np.array(p["predicted"])
        assert len(meas) == len(pred) > 1000
        assert math.sqrt(np.mean((meas - pred) ** 2)) / np.std(meas) == pytest.approx(a["nrmse_heldout"], rel=0.2)


def test_the_identified_model_flies_scenario_1_better_on_both_axes(report, l2rov, plant, capsys):
    res = compare(l2rov, plant, report["overlay"])
    with capsys.disabled():
        for label, m in res.items():
            print(f"\n{label:10} RMSE_z {m['rmse_z_m']:.5f} m  RMSE_yaw {m['rmse_yaw_deg']:.4f} deg  "
                  f"INT_z {m['int_z_samples']:.0f}  INT_yaw {m['int_yaw_samples']:.1f}")
    assert res["identified"]["rmse_z_m"] < res["nominal"]["rmse_z_m"]
    assert res["identified"]["rmse_yaw_deg"] < res["nominal"]["rmse_yaw_deg"]


def test_the_dive_carries_the_manoeuvre_marker_and_the_model(dive):
    d = read_dive(dive)
    marks = [m for _, _, m in d["messages"][schemas.COMMANDS] if m["command"] == "start_identification"]
    assert len(marks) == 1 and marks[0]["args"]["duration_s"] == 150.0 and marks[0]["args"]["axes"] == ["heave", "yaw"]
    events = [m for _, _, m in d["messages"][schemas.EVENTS] if m["kind"] == "identification_started"]
    assert len(events) == 1 and "150 s" in events[0]["message"]
    (model,) = d["messages"][schemas.MODEL]
    assert model[2]["source"] == "dive start" and model[2]["origin"] == "vehicle file"
    assert model[2]["parameters"]["heave"]["inertia"]["value"] == pytest.approx(66.7)


# --- signal processing, by hand ---------------------------------------------------------------


def test_the_depth_filter_is_inverted_exactly():
    f = DepthRateFilter(0.5)
    readings = [0.30, 0.31, 0.33, 0.32, 0.36, 0.40, 0.41]
    t = np.arange(len(readings)) * 0.05
    out = [f.update(tt, z) for tt, z in zip(t, readings, strict=True)]
    z, w = np.array(out).T
    # by hand, the second tick: z- = 0.30, r = 0.01, z = 0.305, w = (1/6)/0.05 * 0.01 = 1/30
    assert (z[1], w[1]) == pytest.approx((0.305, 1.0 / 30.0))
    got, alpha = raw_depth(t, z, w)
    assert alpha == pytest.approx(0.5)
    assert got[1:] == pytest.approx(readings[1:], abs=1e-12)


def test_the_modulating_window_moves_derivatives_onto_itself():
    dt = 0.05
    w = Window(dt, 0.5)
    t = np.arange(0.0, 10.0, dt)
    om = 3.0
    z = np.sin(om * t)
    smooth = lambda x: w.point_rows(x, 0)  # noqa: E731
    # int phi z' = -int phi' z, int phi z'' = int phi'' z, int phi z''' = -int phi''' z
    assert -w.point_rows(z, 1) == pytest.approx(smooth(om * np.cos(om * t)), abs=1e-4)
    assert w.point_rows(z, 2) == pytest.approx(smooth(-(om**2) * np.sin(om * t)), abs=1e-4)
    assert -w.point_rows(z, 3) == pytest.approx(smooth(-(om**3) * np.cos(om * t)), abs=2e-2)
    # the zero-order-hold weights integrate phi over each period: a constant command of 5 gives 5
    assert w.zoh.sum() == pytest.approx(1.0) and w.zoh_rows(np.full(100, 5.0)) == pytest.approx(5.0)


def test_the_lag_is_the_faster_time_constant_of_two_that_fit_equally():
    """A first-order thruster (lag T) driving a first-order axis (M v' + D v = thrust) responds
    exactly as one with the two time constants swapped: lag M/D, inertia T D. With rows built
    from that model, noise-free, both fit with zero residual; the swapped one is put on a grid
    point of the lag search, where a grid alone would prefer it. The fit takes the physical one
    (lag below M/D), and every fit with a block left out stays in its basin."""
    from types import SimpleNamespace

    from gcs.identify.estimate import LAG_BOUNDS_S, Regression

    grid = np.geomspace(*LAG_BOUNDS_S, 41)
    D, T = 80.0, 0.0745
    M = grid[38] * D  # the vehicle's time constant M/D on the grid: 0.733 s
    t = np.arange(0.0, 120.0, 0.05)
    v = sum(a * np.sin(w * t + p) for a, w, p in ((0.05, 0.31, 0.0), (0.03, 1.1, 1.0), (0.02, 2.9, 2.0)))
    acc = np.gradient(v, t)
    jerk = np.gradient(acc, t)
    X, Xd = np.column_stack([acc, v]), np.column_stack([jerk, acc])
    y = X @ [M, D] + T * Xd @ [M, D]
    s = SimpleNamespace(t=t, X=X, Xd=Xd, y=y, names=("inertia", "linear_damping"))
    reg = Regression(s, [0, 1], folds=10)
    swapped = reg.solve(M / D)
    assert swapped.theta == pytest.approx([T * D, D], rel=1e-9) and swapped.sse < 1e-12 * (y @ y)
    full = reg.fit()
    assert full.T == pytest.approx(T, rel=1e-4) and full.theta == pytest.approx([M, D], rel=1e-4)
    for k in range(10):
        f = reg.fit(leave_out=k, near=full)
        assert f.T == pytest.approx(T, rel=1e-4) and f.theta == pytest.approx([M, D], rel=1e-4), k
    # a fit told to stay near another searches from half to twice its lag, never past the
    # log-midpoint towards its swapped partner (lag M/D of that fit; for these fits near
    # sqrt(T M/D) = 0.32 s): from 0.2 and 0.3 s the exact 0.0745 s is out of reach and the
    # search ends on the lower edge (0.1, 0.15 s); a fit at 0.4 s is past the midpoint (its
    # M/D is 0.245 s), so it stays on its own side and finds the swapped solution at 0.733 s
    for start, expected in ((0.2, 0.1), (0.3, 0.15), (0.4, M / D)):
        assert reg.fit(leave_out=0, near=reg.solve(start)).T == pytest.approx(expected, rel=1e-3), start


# --- the manoeuvre --------------------------------------------------------------------------------


def test_the_manoeuvre_stays_inside_the_depth_range_and_the_thrust_budget(l2rov):
    core = Station(l2rov, clock=SteppedClock()).core
    heave, yaw = axis_models(core)
    assert heave.inertia == pytest.approx(66.7) and heave.force_max == pytest.approx(64.8)
    assert yaw.force_max == pytest.approx(8.64)
    p = mv.plan(axes=("heave", "yaw"), depth_m=0.6, yaw_deg=10.0, depth_amplitude_m=0.25, yaw_amplitude_deg=40.0,
                duration_s=120.0, seed=3, depth_limit_m=1.1, heave=heave, yaw=yaw)
    refs = mv.references(p, 100.0, heave, yaw)
    ts = np.arange(99.0, 222.0, 0.01)
    z = [refs["depth_ref"].sample(t) for t in ts]
    y = [refs["yaw_ref"].sample(t) for t in ts]
    depth = np.array([s.pos for s in z])
    assert depth.min() >= mv.SURFACE_MARGIN_M and depth.max() <= 1.1
    assert depth.max() - depth.min() > 0.3  # it does move, most of the amplitude
    # it starts and ends at rest on the working point
    for refsamples, centre in ((z, 0.6), (y, math.radians(10.0))):
        for s in (refsamples[0], refsamples[-1]):
            assert (s.pos, s.vel, s.acc) == pytest.approx((centre, 0.0, 0.0), abs=1e-9)
    # the feed-forward never asks for more than the thrusters give (nominal model)
    ff = np.array([heave.inertia * s.acc + heave.damping * s.vel for s in z]) + heave.bias
    assert np.abs(ff).max() < heave.force_max
    ffy = np.array([yaw.inertia * s.acc + yaw.damping * s.vel for s in y])
    assert np.abs(ffy).max() < yaw.force_max
    # the rate and acceleration are those of the position (central differences)
    k = len(ts) // 2
    assert (depth[k + 1] - depth[k - 1]) / 0.02 == pytest.approx(z[k].vel, abs=1e-3)


def test_a_manoeuvre_that_would_leave_the_depth_range_is_refused_by_name(l2rov):
    core = Station(l2rov, clock=SteppedClock()).core
    heave, yaw = axis_models(core)
    with pytest.raises(RangeError) as e:
        mv.plan(axes=("heave",), depth_m=0.95, yaw_deg=0.0, depth_amplitude_m=0.25, yaw_amplitude_deg=30.0,
                duration_s=60.0, seed=0, depth_limit_m=1.1, heave=heave, yaw=yaw)
    assert e.value.field == "depth_m" and "depth limit" in str(e.value)
    with pytest.raises(RangeError) as e:
        mv.plan(axes=("surge",), depth_m=0.5, yaw_deg=0.0, depth_amplitude_m=0.1, yaw_amplitude_deg=30.0,
                duration_s=60.0, seed=0, depth_limit_m=1.1, heave=heave, yaw=yaw)
    assert e.value.field == "axes"
    with pytest.raises(RangeError) as e:
        mv.plan(axes=("yaw",), depth_m=0.5, yaw_deg=0.0, depth_amplitude_m=0.1, yaw_amplitude_deg=30.0,
                duration_s=5.0, seed=0, depth_limit_m=1.1, heave=heave, yaw=yaw)
    assert e.value.field == "duration_s" and e.value.allowed == "[20, 7200] s"


# --- the overlay and the nominal model ------------------------------------------------------------


def _overlay(**heave):
    return {"overlay": {"base": "l2rov", "source": "test"},
            "heave": {k: {"value": v, "ci95": [v * 0.9, v * 1.1], "unit": "", "source": "identified"}
                      for k, v in heave.items()},
            "yaw": {"inertia": {"value": 0.9}, "time_constant": {"value": 0.12}}}


def test_an_overlay_becomes_the_vehicle_file_fields(l2rov, tmp_path):
    ov = _overlay(inertia=70.0, linear_damping=100.0, net_buoyancy=11.0, time_constant=0.2)
    v = apply_overlay(l2rov, ov)
    assert v.added_mass[2] == pytest.approx(-(70.0 - 28.0))
    assert v.added_mass[5] == pytest.approx(-(0.9 - 0.65))
    assert v.linear_damping[2] == 100.0 and v.net_buoyancy_n == 11.0
    # T1-T3 push in heave, T4-T5 in yaw, T6 in neither
    assert [t.time_constant_s for t in v.thrusters] == [0.2, 0.2, 0.2, 0.12, 0.12, 0.08]
    p = tmp_path / "m.toml"
    p.write_text(dump_overlay(ov, header="test"))
    assert load_overlay(p) == ov


def test_a_bad_overlay_is_refused_naming_the_field(l2rov):
    for ov, field in ((_overlay(inertia=-3.0), "heave.inertia.value"),
                      (_overlay(inertia=10.0), "heave.inertia.value"),  # less than the 28 kg rigid body
                      ({**_overlay(), "overlay": {"base": "bluerov2"}}, "overlay.base"),
                      ({"heave": {"mass": {"value": 3}}}, "heave.mass"),
                      ({"sway": {}}, "sway")):
        with pytest.raises(RangeError) as e:
            apply_overlay(l2rov, ov)
        assert e.value.field == field


def _tick(st, clock, n=1):
    for _ in range(n):
        clock.advance(st.loop.period_s)
        st.loop.tick()


def test_set_model_changes_the_controller_not_the_plant_and_waits_for_trajectories(l2rov, tmp_path):
    clock = SteppedClock()
    st = Station(l2rov, clock=clock, recordings=tmp_path, initial_depth_m=0.5)
    plant_P = st.link.sim.P.copy()
    out = []
    _tick(st, clock, 2)  # the link comes up (the failsafes re-hold on the first samples)
    st.flight.submit(cmd.PilotPresence(connected=True), "station")
    st.flight.submit(cmd.Arm(), "api", out.append)
    st.flight.submit(cmd.SetModes(auto_depth=True), "api", out.append)
    st.flight.submit(cmd.SetTrajectory(depth_m=[[0, 0.5], [5, 0.6]]), "api", out.append)
    _tick(st, clock, 2)
    ov = _overlay(inertia=70.0, net_buoyancy=11.0)
    st.flight.submit(cmd.SetModel(overlay=ov), "api", out.append)
    _tick(st, clock)
    assert out[-1][:2] == ("error", "conflict") and "trajectory" in out[-1][5]
    assert st.core.model.M[2, 2] == pytest.approx(66.7)  # refused: nothing changed
    _tick(st, clock, 120)  # the trajectory is over
    st.flight.submit(cmd.SetModel(overlay=ov), "api", out.append)
    _tick(st, clock)
    assert out[-1][0] == "ok" and out[-1][2]["model"]["origin"] == "overlay"
    assert st.core.model.M[2, 2] == pytest.approx(70.0) and st.core.model.B - st.core.model.W == pytest.approx(11.0)
    assert st.core.ff_lead_s == {2: 0.0, 5: 0.12}
    assert np.array_equal(st.link.sim.P, plant_P)  # the plant is untouched
    # the controller now compensates 11 N where the plant has 9 N: held at rest, the steady
    # error solves u_p(e) = 2 N, inside Case 2's linear region (slope 20 * 0.05^-0.9 = 296.5 N/m)
    _tick(st, clock, 300)
    errs = []
    for _ in range(100):
        _tick(st, clock)
        errs.append(st.last_telemetry.depth_err_m)
    assert np.mean(errs) == pytest.approx(2.0 / (20 * 0.05 ** -0.9), abs=1e-3)
    st.flight.submit(cmd.SetModel(overlay=None), "api", out.append)
    _tick(st, clock)
    assert out[-1][2]["model"]["origin"] == "vehicle file" and st.core.model.M[2, 2] == pytest.approx(66.7)
    st.flight.submit(cmd.Disarm(), "api")
    _tick(st, clock, 2)
    asyncio.run(st.stop())
    (path,) = tmp_path.glob("*.mcap")
    d = read_dive(path)
    models = [m for _, _, m in d["messages"][schemas.MODEL]]
    check = validator(d["schemas"][schemas.MODEL][2])
    for m in models:
        check.validate(m)
    assert [(m["source"], m["origin"]) for m in models] == [("dive start", "vehicle file"), ("command", "overlay"),
                                                            ("command", "vehicle file")]
    assert models[1]["parameters"]["heave"]["inertia"]["ci95"] == [63.0, 77.0]


def test_the_manoeuvre_needs_an_armed_vehicle_at_a_working_depth(l2rov):
    clock = SteppedClock()
    st = Station(l2rov, clock=clock)
    out = []
    st.flight.submit(cmd.StartIdentification(), "api", out.append)
    _tick(st, clock, 2)
    assert out[-1][:2] == ("error", "conflict") and "arm first" in out[-1][5]
    st.flight.submit(cmd.Arm(), "api", out.append)
    st.flight.submit(cmd.StartIdentification(), "api", out.append)  # at the surface: no room
    _tick(st, clock)
    assert out[-1][:3] == ("error", "range", "depth_m")
    assert not st.core.trajectory_active() and not st.core.auto_depth
    # a yaw-only manoeuvre needs no depth: at the surface, where the depth noise reads a
    # little above it (a negative depth), it flies at the surface
    _tick(st, clock)
    st.core.last = dataclasses.replace(st.core.last, depth_m=-0.002)
    st.flight.submit(cmd.StartIdentification(axes=("yaw",), duration_s=20.0), "api", out.append)
    _tick(st, clock)
    assert out[-1][0] == "ok" and out[-1][1]["depth_m"] == 0.0 and out[-1][1]["axes"] == ["yaw"]
    assert st.core.trajectory_active() and st.core.auto_heading
    asyncio.run(st.stop())


# --- bad input -----------------------------------------------------------------------------------


def _fly(folder, l2rov, seconds, *, modes=True, env=None, setpoint=0.6):
    clock = SteppedClock()
    st = Station(l2rov, clock=clock, link=SimLink(l2rov, 0.05, seed=1, initial_depth_m=setpoint), recordings=folder)
    _tick(st, clock, 2)
    st.flight.submit(cmd.PilotPresence(connected=True), "station")
    st.flight.submit(cmd.Arm(), "api")
    for c in env or []:
        st.flight.submit(c, "api")
    if modes:
        st.flight.submit(cmd.SetModes(auto_depth=True, auto_heading=True), "api")
    _tick(st, clock, int(seconds * 20))
    st.flight.submit(cmd.Disarm(), "api")
    _tick(st, clock, 2)
    asyncio.run(st.stop())
    (path,) = Path(folder).glob("*.mcap")
    return path


def test_a_dive_too_short_says_so_and_what_to_fly(tmp_path, l2rov):
    path = _fly(tmp_path, l2rov, 12.0)
    with pytest.raises(IdentificationError) as e:
        identify(path, ("heave",))
    msg = str(e.value)
    assert "too short for heave" in msg and "at least 30 s" in msg and "identification manoeuvre" in msg


def test_a_dive_without_auto_modes_says_which_mode_is_missing(tmp_path, l2rov):
    path = _fly(tmp_path, l2rov, 40.0, modes=False)
    with pytest.raises(IdentificationError) as e:
        identify(path)
    msg = str(e.value)
    assert "no heave data with auto-depth on" in msg and "no yaw data with auto-heading on" in msg
    assert "identification manoeuvre" in msg


def test_thrusters_saturated_most_of_the_time_is_refused(tmp_path, l2rov):
    # 80 N of extra buoyancy, more than the 64.8 N the heave thrusters can hold down, and a
    # linear depth law stiff enough to ask for more than they give
    stiff = cmd.SetGains(depth=AxisGains(b_p=2000.0, d_p=math.inf, mu_p=1.0, b_d=50.0, d_d=math.inf, mu_d=1.0))
    path = _fly(tmp_path, l2rov, 45.0, env=[cmd.SetDisturbance(buoyancy_n=80.0), stiff])
    with pytest.raises(IdentificationError) as e:
        identify(path, ("heave",))
    assert "saturated" in str(e.value) and "smaller amplitude" in str(e.value)


def _mcap(path: Path, topic: str, messages: list[dict]) -> Path:
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        ch = w.register_channel(topic, "json", sid)
        for i, m in enumerate(messages):
            w.add_message(ch, i * 50_000_000, json.dumps(m).encode(), i * 50_000_000)
        w.finish()
    return path


def test_a_missing_channel_or_field_is_named(tmp_path):
    with pytest.raises(IdentificationError) as e:
        identify(_mcap(tmp_path / "a.mcap", "/events", [{"t": 0.0}]))
    assert "has no /telemetry channel" in str(e.value)
    row = {"t": 0.0, "depth_m": 0.5, "depth_rate_mps": 0.0, "roll_deg": 0.0, "pitch_deg": 0.0,
           "tau_heave_n": 9.0, "tau_yaw_nm": 0.0, "saturated": False, "armed": True, "auto_depth": True,
           "auto_heading": True}
    with pytest.raises(IdentificationError) as e:
        identify(_mcap(tmp_path / "b.mcap", "/telemetry", [row, {**row, "t": 0.05}]))
    assert "/telemetry lacks yaw_rate_dps" in str(e.value)


# --- the command line --------------------------------------------------------------------------


def test_gcs_identify_prints_writes_the_overlay_and_plots(dive, tmp_path):
    out = tmp_path / "model.toml"
    r = subprocess.run([sys.executable, "-m", "gcs.cli", "identify", str(dive), "--json", "--out", str(out),
                        "--plots", str(tmp_path / "plots")], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    ov = load_overlay(out)
    assert ov["overlay"]["base"] == "l2rov" and ov["overlay"]["source"] == dive.name
    fb = rep["axes"]["heave"]["parameters"]["net_buoyancy"]["value"]
    assert ov["heave"]["net_buoyancy"]["value"] == pytest.approx(fb)
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["identify_heave.png", "identify_yaw.png"]
    assert (tmp_path / "plots" / "identify_heave.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a dive of the dive log by its id
    by_id = subprocess.run([sys.executable, "-m", "gcs.cli", "identify", dive.stem, "--recordings", str(dive.parent),
                            "--axes", "heave"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert by_id.returncode == 0, by_id.stderr
    assert by_id.stdout.startswith(f"{dive.name}: l2rov")
    assert "\nheave:" in by_id.stdout and "\nyaw:" not in by_id.stdout
    bad = subprocess.run([sys.executable, "-m", "gcs.cli", "identify", str(dive), "--axes", "surge"],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "axes = 'surge'" in bad.stderr
