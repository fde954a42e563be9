"""`gcs reproduce` end to end: the command a user runs, its JSON, its figures; and matplotlib
staying an optional extra (`l2rov-gcs[paper]`) that only the figures need."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.offline.bench.launch import ROOT

KEYS = {"rmse_z_m", "rmse_yaw_deg", "int_z_samples", "int_yaw_samples", "int_z_ns",
        "int_yaw_nms", "ss_err_z_m", "ss_err_yaw_deg"}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    plots = tmp_path_factory.mktemp("figs")
    out = subprocess.run(
        [sys.executable, "-m", "gcs.cli", "reproduce", "--json", "--plots", str(plots)],
        capture_output=True, text=True, check=True, timeout=120,
    )
    return json.loads(out.stdout), plots


def test_json_shape(results):
    data, _ = results
    assert set(data) == {"scenario1", "scenario2", "scenario2_literal"}
    for cases in data.values():
        assert set(cases) == {"case1", "case2"}
        for m in cases.values():
            assert KEYS <= set(m)


def test_scenario1_nlpd_plus_tracks_better(results):
    s1 = results[0]["scenario1"]
    assert s1["case2"]["rmse_z_m"] < s1["case1"]["rmse_z_m"]
    assert s1["case2"]["rmse_yaw_deg"] < s1["case1"]["rmse_yaw_deg"]
    # holding +9 N for 561 samples costs about 561 * 9 = 5049 in the paper's INT units
    assert 4500 < s1["case1"]["int_z_samples"] < 6500
    assert s1["case1"]["int_z_ns"] == pytest.approx(s1["case1"]["int_z_samples"] * 0.05, rel=0.02)


def test_scenario2_steady_errors_solve_up_e_equals_delta(results):
    s2 = results[0]["scenario2"]
    # Case 1: 7.7 N at k_p = 70 N/m is 11 cm; Case 2 holds 7.7 N in its linear region,
    # slope 20 * 0.05^-0.9 = 296.5 N/m, so 2.6 cm.
    assert s2["case1"]["ss_err_z_m"] == pytest.approx(0.11, abs=3e-3)
    assert s2["case2"]["ss_err_z_m"] == pytest.approx(7.7 / 296.45, abs=3e-3)
    lit = results[0]["scenario2_literal"]
    assert lit["case1"]["ss_err_z_m"] == pytest.approx(29.7 / 70.0, abs=5e-3)
    # Case 2's saturated P term cannot hold 29.7 N: the vehicle ends at the surface, 0.7 m up
    assert lit["case2"]["ss_err_z_m"] == pytest.approx(0.7, abs=0.01)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_a_settled_start_records_the_same_moves_and_pays_less_in_the_first_seconds(seed):
    """``settle_s`` holds the start reference before the moves and does not record it: the run
    still starts at t = 0 on the start reference (0.2 m) with 601 ticks to 30 s. From rest the
    thrusters and the depth-rate estimate start from zero, which costs depth error in the first
    seconds (about 4.9 mm RMS over 0-2 s from rest, 3.3 mm settled, 0.3 mm of noise between
    seeds); from 2 s on the two runs are alike (docs/paper.md §10)."""
    import numpy as np

    from gcs.control.gains import PAPER_CASE2
    from gcs.offline.paper.reproduce import SCENARIOS, run_case

    rest = run_case(PAPER_CASE2, SCENARIOS["scenario1"], seed=seed)
    settled = run_case(PAPER_CASE2, SCENARIOS["scenario1"], seed=seed, settle_s=3.0)
    assert len(settled.t) == len(rest.t) == 601 and settled.t[0] == 0.0 and settled.t[-1] == pytest.approx(30.0)
    assert settled.z_ref[0] == 0.2 and settled.z_ref == pytest.approx(rest.z_ref, abs=1e-12)

    def rms(r, a, b):
        return float(np.sqrt(np.mean(r.e_z[(r.t >= a) & (r.t < b)] ** 2)))

    assert rms(settled, 0.0, 2.0) < rms(rest, 0.0, 2.0) - 0.8e-3
    assert rms(settled, 2.0, 31.0) == pytest.approx(rms(rest, 2.0, 31.0), rel=0.1)


def test_figures_written(results):
    _, plots = results
    names = sorted(p.name for p in plots.iterdir())
    assert "fig5_saturation.png" in names and "fig10_scenario1_case1.png" in names
    for p in plots.iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# Runs the CLI in a fresh interpreter where importing matplotlib fails as if it were not installed.
WITHOUT_MATPLOTLIB = ("import sys; sys.modules['matplotlib'] = None; from gcs.cli import main; "
                      "sys.exit(main(sys.argv[1:]))")


def test_reproduce_without_plots_needs_no_matplotlib():
    out = subprocess.run([sys.executable, "-c", WITHOUT_MATPLOTLIB, "reproduce", "--json"],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert set(json.loads(out.stdout)) == {"scenario1", "scenario2", "scenario2_literal"}


def test_plots_without_matplotlib_name_the_extra(tmp_path):
    out = subprocess.run([sys.executable, "-c", WITHOUT_MATPLOTLIB, "reproduce", "--plots", str(tmp_path / "figs")],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 2
    assert "pip install 'l2rov-gcs[paper]'" in out.stderr
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "figs").exists()


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
    return names


def test_only_the_paper_package_imports_matplotlib():
    offenders = [str(f.relative_to(ROOT)) for f in sorted((ROOT / "gcs").rglob("*.py"))
                 if "paper" not in f.relative_to(ROOT / "gcs").parts
                 and any(m.split(".")[0] == "matplotlib" for m in _imported_modules(f))]
    assert offenders == []
