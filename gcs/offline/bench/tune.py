"""`gcs bench tune`: what the closed-loop batch buys, and how long a tuning run takes.

1. Throughput of the batch (``gcs study``'s path: Monte-Carlo vehicles drawn, rows packed, the
   compiled closed loop over both cores, metrics) in simulated vehicle-seconds per wall-second,
   beside the same kind of runs through ``StationCore.tick`` and the simulator in a Python loop
   (``gcs reproduce``'s path) in the same process, as a ratio.
2. The wall time of ``gcs tune`` for one axis of scenario 1, Case 2, 500 candidates x 16
   Monte-Carlo vehicles (the default uncertainty).
3. With ``--dask``: a study on a two-worker local Dask cluster (real ``dask scheduler`` and
   ``dask worker`` processes) against in-process, the overhead as a ratio.

Printed, never asserted in tests. The machine's load average is printed with the figures,
since both cores are used and anything else running shows.
"""

from __future__ import annotations

import os
import time

from gcs.tuning.spec import StudySpec, TuneSpec


def _study(n: int, scheduler: str | None = None, chunk: int = 256) -> tuple[float, float]:
    """(wall s, CPU s of this process) of an n-run study."""
    from gcs.tuning.study import run_study

    spec = StudySpec.from_json({"gains": "paper-case2", "scenario": "paper1", "n_vehicles": n, "seed": 1,
                                "chunk": chunk, "scheduler": scheduler})
    t0, c0 = time.perf_counter(), time.process_time()
    run_study(spec, traces=False)
    return time.perf_counter() - t0, time.process_time() - c0


def bench_throughput(quick: bool) -> dict:
    from gcs.offline.paper.reproduce import CASES, SCENARIOS, run_case

    _study(4)  # compile or load the kernels
    n = 256 if quick else 2048
    dt, cpu = _study(n)
    batch_vs = n * 30.0 / dt
    run_case(CASES["case2"], SCENARIOS["scenario1"], duration_s=1.0)
    m = 2 if quick else 6
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(m):
        run_case(CASES["case2"], SCENARIOS["scenario1"], seed=k + 1)
    loop_wall, loop_cpu = time.perf_counter() - t0, time.process_time() - c0
    loop_vs = m * 30.0 / loop_wall
    return {"batch_runs": n, "batch_s": dt, "batch_vehicle_s_per_s": batch_vs, "batch_runs_per_s": n / dt,
            "batch_vehicle_s_per_cpu_s": n * 30.0 / cpu, "loop_vehicle_s_per_cpu_s": m * 30.0 / loop_cpu,
            "loop_runs": m, "loop_vehicle_s_per_s": loop_vs, "ratio": batch_vs / loop_vs}


def bench_tune(quick: bool) -> dict:
    from gcs.tuning.tune import run_tune

    trials = 100 if quick else 500
    spec = TuneSpec.from_json({"axes": ["depth"], "law": "case2", "scenario": "paper1", "n_trials": trials,
                               "batch": 20, "n_vehicles": 16, "uncertainty": "default", "seed": 1})
    t0, c0 = time.perf_counter(), time.process_time()
    r = run_tune(spec)
    return {"trials": trials, "vehicles": 16, "s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "best": r["best"]["values"][0], "paper_case2": r["reference_objective"]["paper-case2"]}


def bench_dask(n: int) -> dict:
    """Wall time, and CPU time (this process; the workers' own, read on them), in-process and
    on the cluster: the CPU ratio is the cluster's overhead whatever else the machine runs."""
    from distributed import Client

    from gcs.offline.bench.dask_cluster import DaskCluster

    local, local_cpu = _study(n)
    with DaskCluster(workers=2, threads=1, numba_threads=1) as c:
        _study(8, c.address, chunk=4)  # workers load the kernels
        with Client(c.address, set_as_default=False) as client:
            before = client.run(time.process_time)
            remote, client_cpu = _study(n, c.address)
            after = client.run(time.process_time)
    workers_cpu = sum(after[w] - before[w] for w in after)
    return {"runs": n, "local_s": local, "dask_s": remote, "overhead": remote / local - 1.0,
            "local_cpu_s": local_cpu, "dask_cpu_s": workers_cpu + client_cpu, "workers_cpu_s": workers_cpu,
            "client_cpu_s": client_cpu,
            "cpu_overhead": (workers_cpu + client_cpu) / local_cpu - 1.0}


def main(args) -> int:
    quick = args.quick
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    r = bench_throughput(quick)
    print(f"batch closed loop ({r['batch_runs']} x 30 s runs)   {r['batch_vehicle_s_per_s']:>12,.0f} vehicle-s/s"
          f"   ({r['batch_runs_per_s']:,.0f} runs/s)")
    print(f"station tick + simulator, Python loop  {r['loop_vehicle_s_per_s']:>12,.0f} vehicle-s/s")
    print(f"  ratio batch / loop                   {r['ratio']:>12.1f} x")
    print(f"per CPU-second: batch {r['batch_vehicle_s_per_cpu_s']:,.0f}, loop {r['loop_vehicle_s_per_cpu_s']:,.0f}"
          f" vehicle-s (x {os.cpu_count()} cores for an idle machine's wall figure)")
    t = bench_tune(quick)
    print(f"gcs tune depth, Case 2, {t['trials']} x {t['vehicles']} vehicles {t['s']:>10.1f} s"
          f"   (ISTSE {t['best']:.4g}; Table 4: {t['paper_case2']:.4g})")
    print(f"  CPU time of that run                 {t['cpu_s']:>12.1f} s (/ {os.cpu_count()} cores on an idle machine)")
    if getattr(args, "dask", 0):
        d = bench_dask(args.dask)
        print(f"study of {d['runs']} runs: in-process {d['local_s']:.2f} s, 2-worker Dask {d['dask_s']:.2f} s"
              f"   overhead {d['overhead']:+.1%}")
        print(f"  CPU: in-process {d['local_cpu_s']:.1f} s, Dask workers + client {d['dask_cpu_s']:.1f} s"
              f"   overhead {d['cpu_overhead']:+.1%}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0
