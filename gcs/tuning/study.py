"""`gcs study`: one gain set over N Monte-Carlo vehicles, the distribution of every criterion.

The paper's scenario 2 asks how much worse a gain set gets when the buoyancy or the damping is
wrong, with one perturbation. A study asks it of everything uncertain at once: N vehicles drawn
from an uncertainty file (:mod:`gcs.tuning.uncertainty`) fly a scenario with the same gains and
the station's nominal model, and each criterion's mean, 5th/50th/95th percentiles and worst
case are reported per axis, with the fraction of vehicles meeting a specification.
"""

from __future__ import annotations

import time

import numpy as np

from gcs.tuning.cluster import Executor
from gcs.tuning.evaluate import TRACE_RUNS, UNITS, Task, run_task
from gcs.tuning.spec import AXES, METRICS, StudySpec

ENVELOPE_POINTS = 301


def stats(x: np.ndarray) -> dict[str, float]:
    """mean, p5, p50, p95 and worst (every criterion is smaller-is-better)."""
    x = np.asarray(x, dtype=float)
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {"mean": float(np.mean(x)), "p5": float(p5), "p50": float(p50), "p95": float(p95),
            "worst": float(np.max(x))}


def tasks_for(spec: StudySpec, traces: bool) -> list[Task]:
    n, c = spec.n_vehicles, spec.chunk
    return [Task(spec.scenario, spec.vehicle, spec.uncertainty, spec.seed, (spec.gains,),
                 tuple((0, k) for k in range(k0, min(n, k0 + c))), traces=traces and k0 < TRACE_RUNS)
            for k0 in range(0, n, c)]


def pass_fraction(per_run: dict[str, np.ndarray], bounds: dict[str, float]) -> dict:
    if not bounds:
        return {"fraction": None, "by_criterion": {}}
    ok = {k: per_run[k] <= b for k, b in bounds.items()}
    every = np.logical_and.reduce(list(ok.values()))
    return {"fraction": float(np.mean(every)), "by_criterion": {k: float(np.mean(v)) for k, v in ok.items()}}


def _envelope(traces: list[dict]) -> dict | None:
    if not traces:
        return None
    t = traces[0]["t"]
    idx = np.unique(np.linspace(0, len(t) - 1, min(ENVELOPE_POINTS, len(t))).round().astype(int))
    out = {"t": t[idx].tolist(), "runs": int(sum(len(tr["depth"]) for tr in traces))}
    for axis in AXES:
        x = np.concatenate([tr[axis] for tr in traces])[:, idx].astype(float)
        p5, p50, p95 = np.percentile(x, [5, 50, 95], axis=0)
        out[axis] = {"ref": traces[0][f"{axis}_ref"][idx].tolist(), "p5": p5.tolist(), "p50": p50.tolist(),
                     "p95": p95.tolist(), "min": x.min(axis=0).tolist(), "max": x.max(axis=0).tolist()}
    return out


def run_study(spec: StudySpec, progress=None, cancel=None, *, traces: bool = True) -> dict:
    t0 = time.perf_counter()
    tasks = tasks_for(spec, traces)
    parts: dict[int, dict] = {}
    done = 0
    with Executor(spec.scheduler) as ex:
        for i, res in ex.map(run_task, tasks, cancel=cancel):
            parts[i] = res
            done += len(tasks[i].pairs)
            if progress is not None:
                progress(done, spec.n_vehicles, None)
    cancelled = len(parts) < len(tasks)
    order = sorted(parts)  # task order = vehicle order, wherever each task ran
    per_run = {k: np.concatenate([parts[i]["metrics"][k] for i in order]) if order else np.zeros(0)
               for k in (f"{a}.{m}" for a in AXES for m in METRICS)}
    elapsed = time.perf_counter() - t0
    runs = int(len(per_run["depth.rmse"]))
    return {
        "kind": "study",
        "status": "cancelled" if cancelled else "done",
        "spec": spec.to_json(),
        "runs": runs,
        "metrics": {a: {m: stats(per_run[f"{a}.{m}"]) for m in METRICS} if runs else {} for a in AXES},
        "pass": pass_fraction(per_run, spec.spec) if runs else {"fraction": None, "by_criterion": {}},
        "per_run": {k: v.tolist() for k, v in per_run.items()},
        "envelope": _envelope([parts[i]["traces"] for i in order if parts[i]["traces"] is not None]),
        "elapsed_s": elapsed,
        "runs_per_s": runs / elapsed if elapsed > 0 else 0.0,
        "vehicle_seconds_per_s": runs * spec.scenario.duration_s / elapsed if elapsed > 0 else 0.0,
    }


def format_study(result: dict) -> str:
    s = result["spec"]
    lines = [f"study: {s['gains_name']} on {s['scenario']['name']}, {result['runs']} vehicles "
             f"(uncertainty: {', '.join(s['uncertainty']) or 'none'}), seed {s['seed']}"]
    for axis in AXES:
        lines.append(f"{axis:<26}" + "".join(f"{h:>12}" for h in ("mean", "p5", "p50", "p95", "worst")))
        unit_i = 0 if axis == "depth" else 1
        for mname, st in result["metrics"][axis].items():
            label = f"  {mname.removesuffix('_s')} ({UNITS[mname][unit_i]})"
            lines.append(f"{label:<26}" + "".join(f"{st[k]:>12.5g}" for k in ("mean", "p5", "p50", "p95", "worst")))
    p = result["pass"]
    if p["fraction"] is not None:
        crit = ", ".join(f"{k} <= {s['spec'][k]:g}: {v:.1%}" for k, v in p["by_criterion"].items())
        lines.append(f"meeting the spec: {p['fraction']:.1%} ({crit})")
    lines.append(f"{result['runs']} runs in {result['elapsed_s']:.2f} s "
                 f"({result['vehicle_seconds_per_s']:,.0f} simulated vehicle-seconds per second)")
    return "\n".join(lines)


def spec_from_args(args) -> StudySpec:
    return StudySpec.from_json({"gains": args.gains, "scenario": args.scenario, "uncertainty": args.uncertainty,
                                "n_vehicles": args.n, "seed": args.seed, "spec": args.spec,
                                "chunk": args.chunk, "scheduler": args.scheduler, "vehicle": args.vehicle})
