"""`gcs reproduce`: the paper's experiments (Section 4) re-run on the simulated L2ROV.

Scenario 1 is the nominal vehicle. Scenario 2 adds buoyancy and raises the yaw damping N_r by
90 % (the paper's floats and plastic sheet). The paper's "+330 % buoyancy" (+29.7 N) cannot be
squared with the 11 cm steady depth error it reports for Case 1 (docs/paper.md §6): a linear
k_p = 70 N/m holds 7.7 N with 11 cm of error. So scenario 2 uses the buoyancy implied by that
result, and ``scenario2_literal`` uses +29.7 N, to show what the literal reading does.

Each run flies the station's own control tick (:class:`gcs.flight.core.StationCore`) against the
simulator at the paper's 20 Hz, on a stepped clock, with the reference trajectories of
docs/paper.md §10 (published here in :data:`DEPTH_MOVES` and :data:`YAW_MOVES`).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass

import numpy as np

from gcs.control import metrics
from gcs.control.gains import PAPER_CASE1, PAPER_CASE2, GainSet
from gcs.control.reference import moves
from gcs.flight.core import StationCore
from gcs.offline.paper import PLOTS_EXTRA
from sim.environment import Environment
from sim.simulator import Simulator
from sim.vehicle import Vehicle, load_vehicle

RATE_HZ = 20.0
DURATION_S = 30.0
T1, T2 = 2.0, 30.0
SS_WINDOW_S = 2.0

#: Depth reference: minimum-jerk moves (t_start, t_end, from_m, to_m).
DEPTH_MOVES = [(0.0, 5.0, 0.2, 0.6), (12.0, 17.0, 0.6, 0.4), (22.0, 26.0, 0.4, 0.7)]
#: Yaw reference: minimum-jerk moves (t_start, t_end, from_deg, to_deg).
YAW_MOVES = [(0.0, 4.0, 0.0, 90.0), (10.0, 14.0, 90.0, -45.0), (20.0, 24.0, -45.0, 30.0)]

NOMINAL_BUOYANCY_N = 9.0
IMPLIED_EXTRA_BUOYANCY_N = 0.11 * PAPER_CASE1.depth.b_p  # 7.7 N: Case 1's 11 cm at 70 N/m
LITERAL_EXTRA_BUOYANCY_N = 3.3 * NOMINAL_BUOYANCY_N  # +330 %: 29.7 N
YAW_DAMPING_SCALE = 1.9

SCENARIOS: dict[str, Environment] = {
    "scenario1": Environment(),
    "scenario2": Environment(
        buoyancy_n=IMPLIED_EXTRA_BUOYANCY_N, damping_scale={"yaw": YAW_DAMPING_SCALE}
    ),
    "scenario2_literal": Environment(
        buoyancy_n=LITERAL_EXTRA_BUOYANCY_N, damping_scale={"yaw": YAW_DAMPING_SCALE}
    ),
}
CASES: dict[str, GainSet] = {"case1": PAPER_CASE1, "case2": PAPER_CASE2}

#: The paper's Tables 5 and 6, for printing beside the simulation.
PAPER_TABLES = {
    "scenario1": {
        "case1": {"rmse_z_m": 0.0087, "int_z_samples": 4657, "rmse_yaw_deg": 0.04, "int_yaw_samples": 507.2},
        "case2": {"rmse_z_m": 0.0044, "int_z_samples": 4913, "rmse_yaw_deg": 0.03, "int_yaw_samples": 647.6},
    },
    "scenario2": {
        "case1": {"rmse_z_m": 0.1106, "int_z_samples": 19356, "rmse_yaw_deg": 0.0146, "int_yaw_samples": 611.19},
        "case2": {"rmse_z_m": 0.0605, "int_z_samples": 19831, "rmse_yaw_deg": 0.0060, "int_yaw_samples": 721.36},
    },
}


@dataclass
class Run:
    """Time series of one reproduction run (one row per 20 Hz tick)."""

    t: np.ndarray
    z: np.ndarray
    z_ref: np.ndarray
    yaw_deg: np.ndarray
    yaw_ref_deg: np.ndarray
    e_z: np.ndarray
    e_yaw_deg: np.ndarray
    tau_z: np.ndarray
    tau_yaw: np.ndarray
    thrust: np.ndarray

    def metrics(self) -> dict[str, float]:
        """The criteria of Tables 5-6, with INT both as the paper's sample sum and in N s."""
        ss = metrics.window(self.t, self.t[-1] - SS_WINDOW_S, self.t[-1])
        return {
            "rmse_z_m": metrics.rmse(self.e_z),
            "rmse_yaw_deg": metrics.rmse(self.e_yaw_deg),
            "int_z_samples": metrics.int_samples(self.t, self.tau_z, T1, T2),
            "int_yaw_samples": metrics.int_samples(self.t, self.tau_yaw, T1, T2),
            "int_z_ns": metrics.int_time(self.t, self.tau_z, T1, T2),
            "int_yaw_nms": metrics.int_time(self.t, self.tau_yaw, T1, T2),
            "ss_err_z_m": float(np.mean(np.abs(self.e_z[ss]))),
            "ss_err_yaw_deg": float(np.mean(np.abs(self.e_yaw_deg[ss]))),
            "istse_z": metrics.istse(self.t, self.e_z),
        }


def run_case(
    gains: GainSet,
    environment: Environment,
    *,
    vehicle: Vehicle | None = None,
    seed: int = 1,
    noise: bool = True,
    coriolis: bool = True,
    rate_hz: float = RATE_HZ,
    duration_s: float = DURATION_S,
    plant: Vehicle | None = None,
    overlay: dict | None = None,
    settle_s: float = 0.0,
) -> Run:
    """One run; ``vehicle`` is the controller's model (with ``overlay``, a vehicle overlay of
    identified parameters, laid over it as ``gcs run --model`` does), ``plant`` the simulated
    vehicle when it differs from ``vehicle``.

    ``settle_s`` holds the start reference this long before the moves begin (not recorded). The
    paper's runs, and the default, start from rest with the thrusters still off: the first second
    costs some tracking error a settled vehicle does not pay. A mission or script on the station
    waits until the vehicle has settled before it starts the moves, so it is compared with a
    settled run (scenario 1, Case 2: RMSE_z 2.64 mm settled for 1 s or more, 2.83 mm from rest,
    docs/paper.md §10)."""
    vehicle = vehicle or load_vehicle("l2rov")
    sim = Simulator(plant or vehicle, seed=seed, noise=noise, coriolis=coriolis,
                    initial_depth_m=DEPTH_MOVES[0][2], initial_yaw=math.radians(YAW_MOVES[0][2]))
    sim.set_environment(environment)
    core = StationCore(vehicle, gains, coriolis=coriolis)
    if overlay is not None:
        from gcs.identify.command import use_overlay

        use_overlay(core, vehicle, overlay)
    core.arm()
    first = sim.sense()
    core.tick(first, now=0.0)  # initialise the estimator at the start state
    core.set_modes(auto_depth=True, auto_heading=True)
    period = 1.0 / rate_hz

    def step():
        s = sim.sense()
        cmd, tel = core.tick(s, now=s.t)
        sim.step(cmd, period)
        return tel

    if settle_s > 0.0:
        core.set_setpoint(depth_m=DEPTH_MOVES[0][2], yaw_deg=YAW_MOVES[0][2])
        for _ in range(int(round(settle_s * rate_hz))):
            step()
        s = sim.sense()
        core.tick(s, now=s.t)  # as the start: the moves begin on the tick of this sample
    t0 = core.t
    core.set_trajectory(
        depth_m=[list(p) for p in moves(DEPTH_MOVES, duration_s)],
        yaw_deg=[list(p) for p in moves(YAW_MOVES, duration_s)],
    )
    n = int(round(duration_s * rate_hz)) + 1
    rows = np.zeros((n, 9))
    thrust = np.zeros((n, 6))
    for k in range(n):
        tel = step()
        rows[k] = (tel.t - t0, tel.depth_m, tel.depth_ref_m, tel.yaw_deg, tel.yaw_ref_deg,
                   tel.depth_err_m, tel.yaw_err_deg, tel.tau_heave_n, tel.tau_yaw_nm)
        thrust[k] = tel.thrust_n
    return Run(*rows.T, thrust=thrust)


def reproduce(**kw) -> tuple[dict, dict[str, dict[str, Run]]]:
    """All scenarios x cases. Returns (metrics as in ``--json``, the runs for plotting)."""
    runs = {s: {c: run_case(g, env, **kw) for c, g in CASES.items()} for s, env in SCENARIOS.items()}
    out = {s: {c: r.metrics() for c, r in cs.items()} for s, cs in runs.items()}
    return out, runs


def format_tables(results: dict) -> str:
    lines = []
    cols = [("rmse_z_m", "RMSE_z (m)", ".4f"), ("int_z_samples", "INT_z", ".0f"),
            ("rmse_yaw_deg", "RMSE_yaw (deg)", ".4f"), ("int_yaw_samples", "INT_yaw", ".1f"),
            ("ss_err_z_m", "ss e_z (m)", ".4f"), ("ss_err_yaw_deg", "ss e_yaw (deg)", ".4f"),
            ("int_z_ns", "INT_z (N s)", ".1f"), ("int_yaw_nms", "INT_yaw (N m s)", ".2f")]
    title = {"scenario1": "Table 5 - scenario 1, nominal",
             "scenario2": f"Table 6 - scenario 2, +{IMPLIED_EXTRA_BUOYANCY_N:.1f} N buoyancy, N_r +90 %",
             "scenario2_literal": f"scenario 2 literal, +{LITERAL_EXTRA_BUOYANCY_N:.1f} N (+330 %), N_r +90 %"}
    for s, cases in results.items():
        lines.append(title[s])
        lines.append(f"{'':14}" + "".join(f"{h:>16}" for _, h, _ in cols))
        for c, m in cases.items():
            lines.append(f"{c + ' sim':14}" + "".join(f"{m[k]:>16{f}}" for k, _, f in cols))
            paper = PAPER_TABLES.get(s, {}).get(c)
            if paper:
                cells = "".join(
                    f"{paper[k]:>16{f}}" if k in paper else f"{'':>16}" for k, _, f in cols
                )
                lines.append(f"{c + ' paper':14}" + cells)
        r = {k: cases["case2"][k] / cases["case1"][k] for k in ("int_z_samples", "int_yaw_samples")}
        lines.append(f"  INT ratio case2/case1: depth {r['int_z_samples']:.3f}, yaw {r['int_yaw_samples']:.3f}")
        lines.append("")
    return "\n".join(lines)


def _figure_writer():
    """``write_figures`` of :mod:`gcs.offline.paper.plots`, or None when matplotlib is not installed."""
    try:
        from gcs.offline.paper.plots import write_figures
    except ModuleNotFoundError as e:
        if e.name is None or e.name.split(".")[0] != "matplotlib":
            raise
        return None
    return write_figures


def main(args) -> int:
    write_figures = None
    if args.plots:  # before the runs, so a missing extra costs no wait
        write_figures = _figure_writer()
        if write_figures is None:
            print(f"gcs reproduce --plots needs matplotlib, which is not installed: {PLOTS_EXTRA}",
                  file=sys.stderr)
            return 2
    results, runs = reproduce(seed=args.seed)
    if write_figures is not None:
        write_figures(runs, args.plots)
    if args.json:
        print(json.dumps(results))
    else:
        print(format_tables(results))
        if args.plots:
            print(f"figures written to {args.plots}")
    return 0
