"""Every example in examples/ run as a user runs it (GCS_URL, GCS_TOKEN) against a real station on
the simulator, and `gcs mission run` / `gcs mission check` with their exit statuses. The
tune-and-identify mission's dive is identified and must give back the simulated vehicle.

The paper's scenario 1 flown as a mission (and from the scripts) must give the RMSE of
`gcs reproduce`'s scenario 1 with the same gains, within noise: the spread of the reproduction's
RMSE over sensor-noise seeds says what noise is.
"""

from __future__ import annotations

import math
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.control.gains import PAPER_CASE2
from gcs.offline.paper.reproduce import DURATION_S, SCENARIOS, run_case
from sim.overlay import nominal_values
from sim.vehicle import load_vehicle
from tests.mission_station import client, finish_dive
from tests.stations import running
from tests.waiting import wait_until

pytestmark = pytest.mark.station

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SEEDS = range(1, 25)
#: "Within noise": inside the 99.99 % prediction interval of one more run, from the seeds' mean
#: and standard deviation (Student's t with n - 1 degrees of freedom, times sqrt(1 + 1/n)): about
#: 4.8 standard deviations, so that six such checks per run fail a correct station about once in
#: 1,700 runs, while a mission path that added 5 % to the yaw RMSE (6 of them) fails them.
COVERAGE = 0.9999
#: how long the band's runs hold the start reference: the shortest settling the missions ask for
SETTLE_S = 3.0


@pytest.fixture(scope="module")
def station(folder):
    yield from running("--recordings", str(folder), "--initial-depth", "0.2", "--seed", "1", time_scale=10.0,
                       timeout=120)


@pytest.fixture(scope="module")
def noise_band():
    """(mean, sd) of scenario 1's RMSE (depth m, yaw deg) over noise seeds, Case 2 gains, from a
    settled start: the missions and scripts wait for the vehicle to settle (for at least 3 s)
    before the moves, and a run from rest pays 0.2 mm more depth RMSE (docs/paper.md §10)."""
    runs = [run_case(PAPER_CASE2, SCENARIOS["scenario1"], seed=k, settle_s=SETTLE_S).metrics() for k in SEEDS]
    return {k: (statistics.mean(r[k] for r in runs), statistics.stdev(r[k] for r in runs))
            for k in ("rmse_z_m", "rmse_yaw_deg")}


def within_noise(value: float, band: tuple[float, float]) -> bool:
    from scipy.stats import t

    mean, sd = band
    n = len(SEEDS)
    return abs(value - mean) <= t.ppf(0.5 + COVERAGE / 2, n - 1) * math.sqrt(1 + 1 / n) * sd


def run(station, *args, timeout=300):
    env = {**os.environ, "GCS_URL": station.url, "GCS_TOKEN": station.token}
    return subprocess.run([sys.executable, *args], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def rmse(xs) -> float:
    return math.sqrt(sum(x * x for x in xs) / len(xs))


def test_the_noise_band_is_narrow(noise_band):
    # "within noise" must mean something: the spread is a few percent of the value
    for mean, sd in noise_band.values():
        assert 0 < sd < 0.1 * mean


@pytest.mark.slow
def test_scenario_1_flown_as_a_mission_gives_the_reproductions_rmse(station, folder, noise_band):
    r = run(station, "-m", "gcs.cli", "mission", "run", "examples/paper_scenarios.yaml")
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.strip().splitlines()[-1] == ("mission 'paper scenarios 1 and 2': completed: all 10 steps "
                                                 "done; finish: disarm")
    with client(station) as st:
        m = st.missions()["current"]
        rid = st.recordings()[0]["id"]
        rows = st.recording_rows(rid)
        assert [x["name"] for x in st.recording(rid)["summary"]["missions"]] == [m["name"]]
    steps = m["steps"]
    assert steps[4]["label"] == "scenario 1, nominal" and steps[8]["label"].startswith("scenario 2")
    out = {}
    for i in (4, 8):
        t0 = steps[i]["started_t"]
        w = [x for x in rows if t0 - 1e-9 <= x["t"] <= t0 + DURATION_S + 1e-9]
        assert len(w) == int(DURATION_S * 20) + 1  # every tick of the 30 s, as in the reproduction
        out[i] = (rmse([x["depth_err_m"] for x in w]), rmse([x["yaw_err_deg"] for x in w]))
    rz, ry = out[4]
    print(f"scenario 1 as a mission: RMSE_z {rz:.5f} m, RMSE_yaw {ry:.4f} deg; reproduction over seeds "
          f"{noise_band['rmse_z_m'][0]:.5f} ± {noise_band['rmse_z_m'][1]:.5f} m, "
          f"{noise_band['rmse_yaw_deg'][0]:.4f} ± {noise_band['rmse_yaw_deg'][1]:.4f} deg")
    assert within_noise(rz, noise_band["rmse_z_m"])
    assert within_noise(ry, noise_band["rmse_yaw_deg"])
    # scenario 2's disturbance took effect: the steady buoyancy error dominates its depth RMSE
    assert out[8][0] > 5 * rz


@pytest.mark.slow
def test_fly_and_rmse_from_the_dives_csv(station, noise_band):
    r = run(station, "examples/fly_and_rmse.py")
    assert r.returncode == 0, r.stdout + r.stderr
    got = dict(re.findall(r"^(rmse_\w+) ([\d.]+)$", r.stdout, re.M))
    assert re.search(r"601 samples over 30 s", r.stdout)
    assert within_noise(float(got["rmse_z_m"]), noise_band["rmse_z_m"])
    assert within_noise(float(got["rmse_yaw_deg"]), noise_band["rmse_yaw_deg"])


@pytest.mark.slow
def test_the_paper_scenarios_script(station, noise_band):
    r = run(station, "examples/paper_scenarios.py")
    assert r.returncode == 0, r.stdout + r.stderr
    found = re.findall(r"^(scenario \d): rmse_z_m ([\d.]+) rmse_yaw_deg ([\d.]+) \((\d+) samples\)$", r.stdout, re.M)
    assert [f[0] for f in found] == ["scenario 1", "scenario 2"]
    s1 = found[0]
    assert int(s1[3]) >= 595  # the stream is open before the move starts; the window is 30 s
    assert within_noise(float(s1[1]), noise_band["rmse_z_m"])
    assert float(found[1][1]) > 5 * float(s1[1])


@pytest.mark.slow
def test_the_depth_staircase_survey(station, folder):
    r = run(station, "-m", "gcs.cli", "mission", "run", "examples/depth_staircase.yaml")
    assert r.returncode == 0, r.stdout + r.stderr
    with client(station) as st:
        m = st.missions()["current"]
        dive = finish_dive(st, folder)
    assert m["outcome"] == "completed"
    tel = [x for _, _, x in dive["messages"]["/telemetry"]]
    holds = [s for s in m["steps"] if s["type"] == "hold"]
    assert [s["label"] for s in holds] == [f"survey at {d:.1f} m" for d in (0.2, 0.4, 0.6, 0.8, 1.0)]
    for level, s in zip((0.2, 0.4, 0.6, 0.8, 1.0), holds, strict=True):
        w = [x["depth_m"] for x in tel if s["started_t"] <= x["t"] <= s["ended_t"]]
        assert s["ended_t"] - s["started_t"] >= 10.0 - 1e-6
        assert abs(statistics.mean(w) - level) < 0.01 and max(abs(d - level) for d in w) < 0.02


@pytest.mark.slow
def test_mission_run_exits_non_zero_when_the_mission_is_aborted(station, tmp_path):
    f = tmp_path / "long.json"
    f.write_text('{"name": "long", "arm": true, "steps": [{"type": "hold", "duration_s": 600}]}')
    env = {**os.environ, "GCS_URL": station.url, "GCS_TOKEN": station.token}
    proc = subprocess.Popen([sys.executable, "-m", "gcs.cli", "mission", "run", str(f)], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        with client(station) as st:
            wait_until(lambda: (st.missions()["current"] or {}).get("name") == "long"
                       and st.missions()["current"]["active"], "the mission flying", timeout=60)
            st.abort_mission()
            out, _ = proc.communicate(timeout=60)
            st.disarm()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1
    assert out.strip().splitlines()[-1] == "mission 'long': aborted: aborted by a pilot; hold"
    # not a terminal: one line per step (no redrawn bar), then the outcome
    assert out.strip().splitlines()[-2] == "step 1/1  hold 600 s" and "[" not in out


def test_mission_run_refuses_a_bad_file_with_exit_2_and_check_works_offline(station, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nsteps:\n  - {type: goto, depth_m: 0.4}\n  - {type: goto, depth_m: 250}\n")
    r = run(station, "-m", "gcs.cli", "mission", "run", str(bad))
    assert r.returncode == 2
    assert "steps[1].depth_m: depth_m = 250.0 is outside the allowed range [0.0, 1.1] m: below the floor" in r.stderr
    # offline, for a real vehicle (no pool floor): the depth limit given is the one named
    r = subprocess.run([sys.executable, "-m", "gcs.cli", "mission", "check", str(bad), "--max-depth", "10",
                        "--hardware"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "[0.0, 10.0] m: deeper than the station's depth limit (--max-depth" in r.stderr
    r = subprocess.run([sys.executable, "-m", "gcs.cli", "mission", "check", "examples/paper_scenarios.yaml",
                        "--hardware"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "steps[1].type" in r.stderr and "only on the simulator" in r.stderr
    r = subprocess.run([sys.executable, "-m", "gcs.cli", "mission", "check", "examples/depth_staircase.yaml"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0] == ("examples/depth_staircase.yaml: mission 'depth staircase survey', "
                                        "18 steps, valid")


@pytest.mark.slow
def test_tune_then_identify_from_one_mission(station, folder):
    """The dive of a mission that tunes depth and flies the identification manoeuvre identifies
    the simulated vehicle: every well-determined parameter's interval holds the vehicle file's
    value (the simulator flies the vehicle file)."""
    r = run(station, "-m", "gcs.cli", "mission", "run", "examples/tune_and_identify.yaml")
    assert r.returncode == 0, r.stdout + r.stderr
    with client(station) as st:
        m = st.missions()["current"]
        tuned = st.gains()["depth"]
        report = st.identify_recording(finish_dive(st, folder)["id"])
    assert m["outcome"] == "completed" and [s["state"] for s in m["steps"]] == ["done"] * 6
    assert tuned.model_dump() != PAPER_CASE2.depth.to_json() and tuned.mu_d == 0.2 and tuned.mu_p < 0.2
    assert [x["args"]["duration_s"] for x in report["manoeuvres"]] == [90.0]
    truth = nominal_values(load_vehicle("l2rov"))
    checked = 0
    for axis in ("heave", "yaw"):
        for name, p in report["axes"][axis]["parameters"].items():
            assert p["nominal"] == truth[(axis, name)]
            if p["verdict"].startswith("well determined"):
                lo, hi = p["ci95"]
                assert lo <= truth[(axis, name)] <= hi, (axis, name, p)
                checked += 1
    verdicts = {f"{a}.{n}": p["verdict"].split(":")[0] for a in ("heave", "yaw")
                for n, p in report["axes"][a]["parameters"].items()}
    assert checked >= 6, verdicts  # inertia, linear damping and thruster lag of both axes at least
