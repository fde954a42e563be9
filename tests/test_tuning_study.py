"""Studies: the criteria by hand, the specs' refusals, Monte-Carlo vehicles, `gcs study`."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from gcs.control import metrics
from gcs.offline.bench.launch import ROOT
from gcs.offline.paper.reproduce import CASES, SCENARIOS, run_case
from gcs.tuning import StudySpec, TuneSpec, run_study
from gcs.tuning import batch as b
from gcs.tuning.evaluate import run_metrics
from gcs.tuning.scenario import load_scenario
from gcs.tuning.study import pass_fraction, stats
from gcs.tuning.uncertainty import load_uncertainty
from sim.errors import RangeError


def test_criteria_by_hand():
    t = np.array([0.0, 1.0, 2.0])
    # ISTSE of a constant 0.1 by the trapezoid rule: 0.01 * ((0 + 1)/2 + (1 + 4)/2) = 0.03
    assert metrics.istse(t, [0.1, 0.1, 0.1]) == pytest.approx(0.03, rel=1e-12)
    assert metrics.rmse([3.0, -4.0]) == pytest.approx(math.sqrt(12.5))
    # INT from 1 s: |-5| + |2| (the sample at 0 s is outside the window)
    assert metrics.int_samples(t, [7.0, -5.0, 2.0], 1.0, 2.0) == 7.0
    # along the last axis, one value per run
    assert np.allclose(metrics.rmse(np.array([[3.0, -4.0], [1.0, 1.0]])), [math.sqrt(12.5), 1.0])


def test_batch_metrics_by_hand():
    """run_metrics on a made-up recording of two runs, 4 ticks at 1 Hz (t = 0..3 s)."""
    s = load_scenario({"duration_s": 3.0, "rate_hz": 10.0, "depth_m": [[0, 0.5]], "yaw_deg": [[0, 0]]})
    Y = np.zeros((2, 4, b.NY))
    Y[:, :, b.Y_T] = [0.0, 1.0, 2.0, 3.0]
    Y[0, :, b.Y_EZ] = [0.0, 0.1, -0.2, 0.2]
    Y[1, :, b.Y_EZ] = 0.05
    Y[0, :, b.Y_EYAW] = math.radians(1.0)
    Y[0, :, b.Y_TAUZ] = [9.0, -9.0, 10.0, 11.0]
    Y[0, :, b.Y_SHORTZ] = [0, 1, 1, 0]
    m = run_metrics(Y, s)
    assert m["depth.rmse"][0] == pytest.approx(math.sqrt((0.01 + 0.04 + 0.04) / 4))
    # t^2 e^2 = 0, 0.01, 0.16, 0.36 -> trapezoids 0.005 + 0.085 + 0.26
    assert m["depth.istse"][0] == pytest.approx(0.35)
    assert m["depth.int"][0] == pytest.approx(10.0 + 11.0)  # samples from 2 s
    assert m["depth.ss_err"][0] == pytest.approx((0.1 + 0.2 + 0.2) / 3)  # mean |e| over the last 2 s: t = 1, 2, 3
    assert m["depth.max_abs_err"][0] == pytest.approx(0.2)
    assert m["depth.time_saturated_s"][0] == pytest.approx(2 * 0.1)  # 2 ticks at this scenario's 10 Hz
    assert m["yaw.rmse"][0] == pytest.approx(1.0)  # in degrees
    assert m["yaw.istse"][0] == pytest.approx(math.radians(1.0) ** 2 * (0.5 + 2.5 + 6.5))  # rad^2 s^3
    assert m["depth.rmse"][1] == pytest.approx(0.05)


def test_stats_and_pass_fraction():
    st = stats(np.arange(1.0, 102.0))  # 1..101
    assert (st["mean"], st["p5"], st["p50"], st["p95"], st["worst"]) == (51.0, 6.0, 51.0, 96.0, 101.0)
    per = {"depth.rmse": np.array([1.0, 2.0, 3.0, 4.0]), "yaw.ss_err": np.array([0.0, 9.0, 0.0, 0.0])}
    p = pass_fraction(per, {"depth.rmse": 2.5, "yaw.ss_err": 1.0})
    assert p["by_criterion"] == {"depth.rmse": 0.5, "yaw.ss_err": 0.75}
    assert p["fraction"] == 0.25  # only the first run meets both


@pytest.mark.parametrize("spec,field,allowed", [
    ({"n_vehicles": 0}, "n_vehicles", "integers in [1, 100000]"),
    ({"gains": "paper-case9"}, "gains", "paper-case1, paper-case2 or a gain file"),
    ({"gains": {"depth": {"b_p": 1, "d_p": 1, "mu_p": 1.5, "b_d": 1, "d_d": 1, "mu_d": 1},
                "yaw": {"b_p": 1, "d_p": 1, "mu_p": 1, "b_d": 1, "d_d": 1, "mu_d": 1}}}, "gains.depth.mu_p", "[0, 1]"),
    ({"scenario": {"duration_s": 0, "depth_m": [[0, 0.2]], "yaw_deg": [[0, 0]]}}, "duration_s", "(0, 600] s"),
    ({"scenario": {"depth_m": [[0, 0.2], [0, 0.4]], "yaw_deg": [[0, 0]]}}, "depth_m", "strictly increasing times"),
    ({"uncertainty": {"buoyancy": {"dist": "uniform", "low": 0, "high": 1}}}, "uncertainty.buoyancy", None),
    ({"uncertainty": {"linear_damping": {"dist": "uniform", "low": -0.2, "high": 2.0}}},
     "uncertainty.linear_damping.high", "[-0.2, 0.9]"),
    ({"spec": "depth.rmse"}, "spec", "AXIS.METRIC=BOUND[,...]"),
    ({"scheduler": "localhost:8786"}, "scheduler", "null or a Dask scheduler address tcp://HOST:PORT"),
    ({"colour": 3}, "colour", None),
    ({"vehicle": "nautilus"}, "vehicle", "bluerov2, l2rov or a vehicle file"),
])
def test_study_spec_refusals_name_field_value_and_range(spec, field, allowed):
    with pytest.raises(RangeError) as e:
        StudySpec.from_json(spec)
    assert e.value.field == field
    if allowed is not None:
        assert e.value.allowed == allowed
    assert field in str(e.value)


@pytest.mark.parametrize("spec,field", [
    ({"law": "case3"}, "law"), ({"axes": ["depth", "roll"]}, "axes"),
    ({"ranges": {"depth.mu_p": [0.2, 1.5]}}, "ranges.depth.mu_p[1]"),
    ({"ranges": {"depth.b_p": [0, 10]}}, "ranges.depth.b_p[0]"),
    ({"law": "case1", "ranges": {"depth.d_p": [0.1, 1]}}, "ranges.depth.d_p"),
    ({"quantile": 1.2, "robust": "quantile"}, "quantile"), ({"n_trials": 1}, "n_trials"),
    ({"sat_budget_s": 31.0}, "sat_budget_s"), ({"objectives": ["int"]}, "objectives"),
])
def test_tune_spec_refusals(spec, field):
    with pytest.raises(RangeError) as e:
        TuneSpec.from_json(spec)
    assert e.value.field == field


def test_monte_carlo_vehicles_stay_in_their_ranges_and_repeat(l2rov):
    u = load_uncertainty("default")
    v = [u.vehicle(l2rov, 7, k) for k in range(50)]
    damp = np.array([x.linear_damping for x in v]) / np.array(l2rov.linear_damping)
    assert damp.min() >= 0.8 and damp.max() <= 1.2 and damp.std() > 0.05
    gain = np.array([[t.max_forward_n for t in x.thrusters] for x in v]) / 21.6
    assert gain.min() >= 0.9 and gain.max() <= 1.1
    dz = np.array([x.cb_m[2] for x in v]) - l2rov.cb_m[2]
    assert np.all(np.abs(dz) <= 0.01)
    fb = np.array([x.net_buoyancy_n for x in v]) - 9.0
    assert np.all(np.abs(fb) <= 3.0) and 0.5 < fb.std() < 1.5  # sd 1 N, truncated at 3 sd
    assert u.vehicle(l2rov, 7, 3) == v[3]  # vehicle k of seed s is always the same
    assert u.vehicle(l2rov, 8, 3) != v[3]
    assert load_uncertainty("none").vehicle(l2rov, 7, 3) is l2rov


def test_a_nominal_study_is_gcs_reproduce(l2rov):
    """N = 1, no uncertainty, seed 1: vehicle 0 flies gcs reproduce's run (noise seed 1)."""
    spec = StudySpec.from_json({"gains": "paper-case1", "scenario": "paper2", "uncertainty": "none",
                                "n_vehicles": 1, "seed": 1})
    r = run_study(spec)
    want = run_case(CASES["case1"], SCENARIOS["scenario2"], seed=1).metrics()
    assert r["metrics"]["depth"]["rmse"]["mean"] == pytest.approx(want["rmse_z_m"], rel=1e-12)
    assert r["metrics"]["depth"]["int"]["mean"] == pytest.approx(want["int_z_samples"], rel=1e-12)
    assert r["metrics"]["yaw"]["rmse"]["mean"] == pytest.approx(want["rmse_yaw_deg"], rel=1e-9)
    assert r["metrics"]["depth"]["istse"]["mean"] == pytest.approx(want["istse_z"], rel=1e-12)
    assert r["metrics"]["depth"]["ss_err"]["mean"] == pytest.approx(want["ss_err_z_m"], rel=1e-12)


def test_chunking_changes_nothing_and_progress_counts_runs():
    seen = []
    base = {"gains": "paper-case2", "scenario": "paper2", "n_vehicles": 10, "seed": 4}
    a = run_study(StudySpec.from_json({**base, "chunk": 3}), progress=lambda d, t, best: seen.append((d, t)))
    c = run_study(StudySpec.from_json({**base, "chunk": 10}))
    assert a["per_run"] == c["per_run"]
    assert seen == [(3, 10), (6, 10), (9, 10), (10, 10)]
    assert len(set(a["per_run"]["depth.rmse"])) == 10  # ten different vehicles


def test_cancel_between_batches():
    class After:
        def __init__(self):
            self.calls = 0

        def is_set(self):
            self.calls += 1
            return self.calls > 2

    r = run_study(StudySpec.from_json({"n_vehicles": 8, "chunk": 2, "uncertainty": "none"}), cancel=After())
    assert r["status"] == "cancelled" and r["runs"] == 4


def test_gcs_study_command(tmp_path):
    scen = tmp_path / "descent.toml"
    scen.write_text('duration_s = 10.0\ndepth_moves = [[0, 4, 0.3, 0.8]]\nyaw_deg = [[0, 0], [3, 45]]\n'
                    '[environment]\nbuoyancy_n = 2.0\n')
    out = subprocess.run([sys.executable, "-m", "gcs.cli", "study", "--scenario", str(scen), "-n", "6",
                          "--spec", "depth.ss_err=0.05,yaw.rmse=5", "--json", "--plots", str(tmp_path / "fig")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["runs"] == 6 and r["spec"]["scenario"]["name"] == "descent"
    assert r["spec"]["scenario"]["environment"]["buoyancy_n"] == 2.0
    assert len(r["envelope"]["t"]) == 201 and r["envelope"]["t"][-1] == pytest.approx(10.0)
    assert r["envelope"]["depth"]["ref"][-1] == pytest.approx(0.8)
    assert set(r["pass"]["by_criterion"]) == {"depth.ss_err", "yaw.rmse"}
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == ["study_envelope.png", "study_histograms.png"]
    bad = subprocess.run([sys.executable, "-m", "gcs.cli", "study", "-n", "0"], capture_output=True, text=True,
                         cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "n_vehicles = 0" in bad.stderr
