"""`gcs bench sim`: how fast the simulator runs, the figure the compiled kernels exist for.

Single-vehicle RK4 steps per second on the L2ROV, the wall time of the four scenario 1/2
reproduction runs, and batch vehicle-steps per second for 10,000 vehicles, with a plain-numpy
RK4 of the same model as the in-process baseline. Printed, never asserted in tests.
"""

from __future__ import annotations

import time

import numpy as np

from sim import dynamics as dyn
from sim.vehicle import load_vehicle


def _numpy_rk4_baseline(vehicle, steps: int) -> float:
    """Steps/s of the matrix-form model (sim.model) integrated by RK4 in plain numpy."""
    from sim.model import VehicleModel, jacobian

    m = VehicleModel(vehicle)
    eta = np.array([0, 0, 0.5, 0, 0, 0.0])
    nu = np.zeros(6)
    tau = np.array([0, 0, 9.0, 0, 0, 0.1])
    dt = 0.005

    def f(eta, nu):
        return jacobian(eta) @ nu, m.acceleration(eta, nu, tau)

    t0 = time.perf_counter()
    for _ in range(steps):
        a1, b1 = f(eta, nu)
        a2, b2 = f(eta + 0.5 * dt * a1, nu + 0.5 * dt * b1)
        a3, b3 = f(eta + 0.5 * dt * a2, nu + 0.5 * dt * b2)
        a4, b4 = f(eta + dt * a3, nu + dt * b3)
        eta = eta + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        nu = nu + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
    return steps / (time.perf_counter() - t0)


def bench_sim(quick: bool = False) -> dict:
    v = load_vehicle("l2rov")
    P = dyn.pack_params(v, floor_depth_m=1.2)
    E = dyn.default_environment()
    x = np.zeros(dyn.NX)
    x[2] = 0.5
    u = np.array([5.0, 5.0, 5.0, 1.0, -1.0, 0.0])
    dyn.rk4_steps(x, u, P, E, 0.005, 1)
    calls = 5_000 if quick else 50_000
    t0 = time.perf_counter()
    for _ in range(calls):  # one 50 ms control period = 10 RK4 steps per call
        dyn.rk4_steps(x, u, P, E, 0.005, 10)
    single = calls * 10 / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(calls * 10):  # one RK4 step per call from Python
        dyn.rk4_steps(x, u, P, E, 0.005, 1)
    single_per_call = calls * 10 / (time.perf_counter() - t0)
    baseline = _numpy_rk4_baseline(v, 500 if quick else 3000)

    from gcs.offline.paper.reproduce import CASES, SCENARIOS, run_case

    run_case(CASES["case1"], SCENARIOS["scenario1"], duration_s=1.0)  # warm
    t0 = time.perf_counter()
    for s in ("scenario1", "scenario2"):
        for g in CASES.values():
            run_case(g, SCENARIOS[s])
    repro = time.perf_counter() - t0

    n = 10_000
    X = np.tile(x, (n, 1))
    U = np.tile(u, (n, 1))
    PP = np.tile(P, (n, 1))
    EE = np.tile(E, (n, 1))
    dyn.rk4_steps_batch(X, U, PP, EE, 0.005, 1)
    reps = 20 if quick else 100
    t0 = time.perf_counter()
    dyn.rk4_steps_batch(X, U, PP, EE, 0.005, reps)
    batch = n * reps / (time.perf_counter() - t0)
    return {
        "single_steps_per_s": single,
        "single_steps_per_s_one_call_each": single_per_call,
        "numpy_baseline_steps_per_s": baseline,
        "speedup_vs_numpy": single / baseline,
        "reproduction_4_runs_s": repro,
        "batch_vehicle_steps_per_s": batch,
    }


def main(args) -> int:
    r = bench_sim(args.quick)
    print(f"single vehicle RK4 (10 steps per call)   {r['single_steps_per_s']:>14,.0f} steps/s")
    print(f"single vehicle RK4 (1 step per call)     {r['single_steps_per_s_one_call_each']:>14,.0f} steps/s")
    print(f"plain numpy RK4 baseline                 {r['numpy_baseline_steps_per_s']:>14,.0f} steps/s")
    print(f"  ratio compiled / numpy                 {r['speedup_vs_numpy']:>14.1f} x")
    print(f"scenario 1+2 reproduction, 4 runs        {r['reproduction_4_runs_s']:>14.3f} s")
    print(f"batch, 10,000 vehicles                   {r['batch_vehicle_steps_per_s']:>14,.0f} vehicle-steps/s")
    return 0
