"""`gcs bench identify`: identification on the simulator, end to end, with figures.

1. The plant is the vehicle file perturbed by known amounts (heave damping x1.5, yaw added
   inertia x0.7, +3 N of buoyancy, 150 ms thruster lag); the station, believing the file, flies
   the identification manoeuvre with sensor noise and records it; ``gcs identify`` reads the dive.
   Printed: true, estimated, interval, error.
2. The paper's scenario 1 (both axes' trajectories, NLPD+ with Case 2 gains) flown on that plant
   twice: with the vehicle file as the controller's model, and with the identified overlay.
   Printed: RMSE and INT of both axes, both ways.
3. The time ``gcs identify`` takes for a dive of an hour (the manoeuvre flown for an hour).
4. The control loop of a real ``gcs run`` without and with that identification running beside
   it at nice 19, as the station runs it for the dashboard (:func:`loop_effect`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gcs.control.gains import PAPER_CASE2
from gcs.identify.report import identify
from gcs.identify.simulate import fly_identification, perturbed
from gcs.offline.paper.reproduce import SCENARIOS, run_case
from sim.overlay import nominal_values
from sim.vehicle import load_vehicle

PERTURBATION = {"heave_damping": 1.5, "yaw_added_inertia": 0.7, "extra_buoyancy_n": 3.0, "thruster_lag_s": 0.15}


def truth(vehicle) -> dict:
    return nominal_values(perturbed(vehicle, **PERTURBATION))


def compare(vehicle, plant, overlay: dict, seed: int = 1) -> dict:
    """Scenario 1 with NLPD+ on ``plant``: the vehicle file as model, then the overlay."""
    out = {}
    for label, ov in (("nominal", None), ("identified", overlay)):
        out[label] = run_case(PAPER_CASE2, SCENARIOS["scenario1"], vehicle=vehicle, overlay=ov, plant=plant,
                              seed=seed).metrics()
    return out


def loop_effect(path: Path, seconds: float = 30.0) -> dict:
    """The control loop of a real ``gcs run`` (its control process) over ``seconds`` idle, then
    over ``seconds`` while ``gcs identify`` of ``path`` runs again and again at nice 19, as the
    station runs it: jitter percentiles of each window, and missed deadlines during each."""
    from gcs.offline.bench.launch import StationProcess

    s = StationProcess(timeout=90.0)
    n = int(seconds * 20)
    out = {}
    try:
        s.client.post("/api/v1/arm")
        s.client.put("/api/v1/modes", json={"auto_depth": True, "auto_heading": True})
        time.sleep(3.0)
        for label, busy in (("idle", False), ("identifying", True)):
            missed0 = s.client.get("/api/v1/status").json()["loop"]["missed_deadlines"]
            procs = 0
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                if busy:
                    subprocess.run([sys.executable, "-m", "gcs.cli", "identify", str(path), "--json"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                   preexec_fn=lambda: os.nice(19), check=False)
                    procs += 1
                else:
                    time.sleep(0.5)
            loop = s.client.get("/api/v1/status", params={"window_ticks": n}).json()["loop"]
            out[label] = {**loop, "missed_in_window": loop["missed_deadlines"] - missed0, "identifications": procs}
        s.client.post("/api/v1/disarm")
    finally:
        s.stop()
    return out


def main(args) -> int:
    v = load_vehicle("l2rov")
    plant = perturbed(v, **PERTURBATION)
    true = nominal_values(plant)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = fly_identification(Path(tmp), v, plant, duration_s=120.0 if args.quick else 300.0)
        flown = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = identify(path)
        took = time.perf_counter() - t0
    print(f"identification dive: {r['duration_s']:.0f} s flown in {flown:.1f} s, identified in {took:.2f} s")
    print(f"{'axis':6}{'parameter':20}{'true':>10}{'estimate':>11}{'95 % interval':>26}{'error':>8}  inside")
    for axis, a in r["axes"].items():
        for p, e in a["parameters"].items():
            tv = true[(axis, p)]
            err = f"{(e['value'] - tv) / tv * 100:.1f}%" if tv else "-"
            inside = e["ci95"][0] <= tv <= e["ci95"][1]
            ci = f"[{e['ci95'][0]:.5g}, {e['ci95'][1]:.5g}]"
            print(f"{axis:6}{p:20}{tv:>10.5g}{e['value']:>11.5g}{ci:>26}{err:>8}  {inside}")
        print(f"      held-out NRMSE {a['nrmse_heldout']:.3f}, condition number {a['condition_number']:.1f}")
    res = compare(v, plant, r["overlay"])
    print("\nscenario 1, NLPD+ (Case 2) on the perturbed plant")
    print(f"{'model':12}{'RMSE_z (m)':>12}{'RMSE_yaw (deg)':>16}{'INT_z':>10}{'INT_yaw':>10}{'INT_z (N s)':>13}"
          f"{'INT_yaw (N m s)':>17}")
    for label, m in res.items():
        print(f"{label:12}{m['rmse_z_m']:>12.5f}{m['rmse_yaw_deg']:>16.4f}{m['int_z_samples']:>10.0f}"
              f"{m['int_yaw_samples']:>10.1f}{m['int_z_ns']:>13.1f}{m['int_yaw_nms']:>17.2f}")
    hour = 300.0 if args.quick else 3600.0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = fly_identification(Path(tmp), v, plant, duration_s=hour)
        flown = time.perf_counter() - t0
        t0, c0 = time.perf_counter(), time.process_time()
        identify(path)
        took, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"\ngcs identify on a {hour:.0f} s dive: {cpu:.2f} s of CPU, {took:.2f} s wall at load average "
              f"{os.getloadavg()[0]:.1f} (the dive took {flown:.0f} s to fly in simulation)")
        eff = loop_effect(path, 10.0 if args.quick else 30.0)
    print("\ncontrol loop of gcs run (20 Hz, armed, holding), without and with gcs identify of that dive running "
          "at nice 19 (ms)")
    print(f"{'':14}{'jit p50':>9}{'jit p99':>9}{'tick p99':>10}{'missed':>8}  identifications")
    for label, m in eff.items():
        print(f"{label:14}{m['jitter_p50_ms']:>9.3f}{m['jitter_p99_ms']:>9.3f}{m['tick_p99_ms']:>10.3f}"
              f"{m['missed_in_window']:>8}  {m['identifications']}")
    return 0
