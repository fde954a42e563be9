"""`gcs tune`: better than the paper's gains on its own criterion, deterministic, constrained,
a true Pareto front, a gain file the station loads."""

import json
import subprocess
import sys

import numpy as np
import pytest

from gcs.control.gains import PAPER_CASE1, load_gains
from gcs.offline.bench.launch import ROOT, StationProcess
from gcs.tuning import TuneSpec, run_tune
from gcs.tuning.tune import candidate_gains, gain_file

pytestmark = pytest.mark.station

CASE1_DEPTH = {"axes": ["depth"], "law": "case1", "scenario": "paper1", "n_trials": 40, "batch": 10, "seed": 3}


@pytest.fixture(scope="module")
def case1_depth():
    return run_tune(TuneSpec.from_json(CASE1_DEPTH))


def test_tuner_beats_table_3_on_istse(case1_depth):
    """Table 3's Case 1 gains were tuned by ISTSE (then by hand): 40 CMA-ES candidates, started
    from the middle of the box and not from the paper's gains, find a lower ISTSE on the same
    runs (the paper's gains score 0.246 m^2 s^3 here)."""
    r = case1_depth
    paper = r["reference_objective"]["paper-case1"]
    assert r["best"]["values"][0] < paper
    assert r["comparison"]["tuned"]["depth"]["istse"]["mean"] == pytest.approx(r["best"]["values"][0])
    assert r["comparison"]["paper-case1"]["depth"]["istse"]["mean"] == pytest.approx(paper)
    g = r["best"]["gains"]["depth"]
    assert g["d_p"] is None and g["mu_p"] == 1.0 and g["mu_d"] == 1.0  # Case 1 stays linear
    assert 1.0 <= g["b_p"] <= 500.0 and 0.5 <= g["b_d"] <= 300.0  # the search box
    assert r["best"]["gains"]["yaw"] == PAPER_CASE1.yaw.to_json()  # the untuned axis is the base's
    conv = [c[1] for c in r["convergence"]]
    assert all(b <= a for a, b in zip(conv, conv[1:], strict=False))  # best-so-far never worsens
    assert r["evaluations"] == 40 and [c[0] for c in r["convergence"]] == list(range(1, 41))


def test_same_seed_same_trials(case1_depth):
    again = run_tune(TuneSpec.from_json(CASE1_DEPTH))
    assert again["history"] == case1_depth["history"]
    other = run_tune(TuneSpec.from_json({**CASE1_DEPTH, "seed": 4, "n_trials": 10}))
    assert other["history"][0]["params"] != case1_depth["history"][0]["params"]


def test_saturation_budget_is_respected():
    """Aggressive Case 1 gains saturate the yaw thrusters (8.64 N m) on 90 degree turns; with a
    budget of 0.5 s the best candidate keeps within it, and the infeasible ones are marked."""
    r = run_tune(TuneSpec.from_json({"axes": ["yaw"], "law": "case1", "n_trials": 30, "batch": 10, "seed": 2,
                                     "sat_budget_s": 0.5, "ranges": {"yaw.b_p": [5, 100], "yaw.b_d": [0.5, 20]}}))
    assert r["best"]["time_saturated_s"]["yaw"] <= 0.5
    assert r["comparison"]["tuned"]["yaw"]["time_saturated_s"]["mean"] <= 0.5
    flags = [(h["feasible"], h["time_saturated_s"]["yaw"] <= 0.5) for h in r["history"]]
    assert all(f == ok for f, ok in flags)
    assert any(not f for f, _ in flags)  # the box does hold candidates beyond the budget
    infeasible = [h for h in r["history"] if not h["feasible"]]
    assert all(h["objective"] > h["values"][0] for h in infeasible)  # CMA-ES's penalty


def test_two_objectives_give_a_pareto_front():
    r = run_tune(TuneSpec.from_json({"axes": ["depth"], "law": "case2", "objectives": ["istse", "int"],
                                     "n_trials": 24, "batch": 8, "seed": 1}))
    pts = np.array([h["values"] for h in r["history"]])
    front = np.array([[f["istse"], f["int"]] for f in r["front"]])
    assert len(front) >= 1
    for f in front:  # nothing evaluated dominates a front member
        dominated = np.all(pts <= f, axis=1) & np.any(pts < f, axis=1)
        assert not dominated.any()
    for p in pts:  # every candidate off the front is dominated by (or equal to) a front member
        if not any(np.array_equal(p, f) for f in front):
            assert np.any(np.all(front <= p, axis=1))


def test_both_axes_are_normalised_by_the_base_gains():
    r = run_tune(TuneSpec.from_json({"axes": ["depth", "yaw"], "law": "case2", "n_trials": 4, "batch": 4}))
    # the base (Table 4) scores exactly 2: each axis's ISTSE over its own
    assert r["reference_objective"]["paper-case2"] == pytest.approx(2.0)
    h = r["history"][0]
    gains = ("b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d")
    assert set(h["params"]) == {f"{a}.{g}" for a in ("depth", "yaw") for g in gains}


def test_cancel_returns_what_was_done():
    class AfterFirstBatch:
        flag = False

        def is_set(self):
            return self.flag

    c = AfterFirstBatch()

    def progress(done, total, best):
        c.flag = True
        assert best is not None and set(best) == {"objective", "gains", "trial"}

    r = run_tune(TuneSpec.from_json({**CASE1_DEPTH, "n_trials": 30}), progress=progress, cancel=c)
    assert r["status"] == "cancelled" and r["evaluations"] == 10


def test_gain_file_loads_in_the_station(case1_depth, tmp_path):
    path = tmp_path / "tuned.json"
    path.write_text(json.dumps(gain_file(case1_depth)))
    want = candidate_gains(TuneSpec.from_json(CASE1_DEPTH), case1_depth["best"]["params"])
    assert load_gains(str(path)) == want
    st = StationProcess("--gains", str(path))
    try:
        got = st.client.get("/api/v1/gains").json()
        assert got["depth"]["b_p"] == want.depth.b_p and got["depth"]["b_d"] == want.depth.b_d
        assert got["yaw"] == want.yaw.to_json()
    finally:
        st.stop()


def test_gcs_tune_command(tmp_path):
    out = subprocess.run([sys.executable, "-m", "gcs.cli", "tune", "--axes", "depth", "--law", "case1",
                          "--trials", "10", "--batch", "5", "--out", str(tmp_path / "g.json"),
                          "--plots", str(tmp_path / "fig")], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "paper-case1 (Table 3)" in out.stdout and "paper-case2 (Table 4)" in out.stdout
    g = json.loads((tmp_path / "g.json").read_text())
    assert g["source"]["law"] == "case1" and load_gains(g).depth.mu_p == 1.0
    assert (tmp_path / "fig" / "tune_convergence.png").stat().st_size > 1000
    bad = subprocess.run([sys.executable, "-m", "gcs.cli", "tune", "--range", "depth.mu_p=0:2"],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert bad.returncode == 2 and "ranges.depth.mu_p[1] = 2.0" in bad.stderr


def test_gcs_run_refuses_a_bad_gain_file_before_starting(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"depth": {**PAPER_CASE1.depth.to_json(), "mu_p": 3},
                               "yaw": PAPER_CASE1.yaw.to_json()}))
    out = subprocess.run([sys.executable, "-m", "gcs.cli", "run", "--no-view", "--gains", str(bad)],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert out.returncode == 2
    assert "gains.depth.mu_p = 3 is outside the allowed range [0, 1]" in out.stderr
