"""`gcs tune`: the paper's first tuning step, ISTSE minimisation, by Optuna on batch runs.

Candidates are gain sets for one axis or both, Case 1 (the linear PD+: k_p = b_p, k_d = b_d
with d = inf, mu = 1, Table 3) or Case 2 (NLPD+: b, d, mu of the P and D terms, Table 4), in a
search box within the ranges the API accepts (:data:`gcs.tuning.spec.DEFAULT_RANGES`; b and d
on a log scale). Each batch of candidates is flown over the same N Monte-Carlo vehicles (N = 1
and no uncertainty: the nominal vehicle) and scored by the ISTSE of each tuned axis,
aggregated over the vehicles by the mean or a high quantile (``robust``). With two axes the
objective is the sum of each axis's ISTSE divided by that of the base gains on the same
vehicles (depth and heading errors have different units). With two objectives, the second is
the paper's INT, aggregated and normalised the same way, and the result is a Pareto front.

The optimiser is Optuna's: CMA-ES (population = the batch) or TPE for one objective, NSGA-II
for two. The saturation budget (mean time saturated per tuned axis) is a constraint: Optuna's
``constraints_func`` for TPE and NSGA-II; for CMA-ES, which has none, an infeasible candidate's
objective is multiplied by 1 + 10 x the excess in seconds. The best candidate is the feasible
one with the lowest objective. Same seed, same spec: same trials, same numbers.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from gcs.control.gains import PRESETS, AxisGains, GainError, GainSet
from gcs.tuning.cluster import Executor
from gcs.tuning.evaluate import Task, run_task
from gcs.tuning.spec import LAW_PARAMS, LOG_PARAMS, METRICS, TuneSpec
from gcs.tuning.study import stats
from gcs.tuning.text_table import table

PENALTY_PER_S = 10.0
INF = math.inf


def candidate_gains(spec: TuneSpec, params: dict[str, float]) -> GainSet:
    """The base gain set with the tuned axes' gains replaced by ``params`` ("depth.b_p": ...)."""
    axes = {"depth": spec.base.depth, "yaw": spec.base.yaw}
    for a in spec.axes:
        p = {g: params[f"{a}.{g}"] for g in LAW_PARAMS[spec.law]}
        if spec.law == "case1":
            axes[a] = AxisGains(b_p=p["b_p"], d_p=INF, mu_p=1.0, b_d=p["b_d"], d_d=INF, mu_d=1.0,
                                k_i=axes[a].k_i, i_limit=axes[a].i_limit)
        else:
            axes[a] = dataclasses.replace(axes[a], **p)
    return GainSet(**axes)


def _tasks(spec: TuneSpec, gains: list[GainSet]) -> list[Task]:
    pairs = [(i, k) for i in range(len(gains)) for k in range(spec.n_vehicles)]
    return [Task(spec.scenario, spec.vehicle, spec.uncertainty, spec.seed, tuple(gains),
                 tuple(pairs[j:j + spec.chunk])) for j in range(0, len(pairs), spec.chunk)]


def evaluate(ex: Executor, spec: TuneSpec, gains: list[GainSet], cancel=None) -> dict[str, np.ndarray] | None:
    """Per-run metrics, shaped (candidates, vehicles); None if cancelled."""
    tasks = _tasks(spec, gains)
    parts = dict(ex.map(run_task, tasks, cancel=cancel))
    if len(parts) < len(tasks):
        return None
    keys = parts[0]["metrics"].keys()
    return {k: np.concatenate([parts[i]["metrics"][k] for i in range(len(tasks))]).reshape(len(gains), spec.n_vehicles)
            for k in keys}


def aggregate(spec: TuneSpec, x: np.ndarray) -> np.ndarray:
    """Over the vehicles (last axis): the mean, or the ``quantile``."""
    return np.mean(x, axis=-1) if spec.robust == "mean" else np.quantile(x, spec.quantile, axis=-1)


class Scorer:
    """Objective values and constraint of candidates, normalised by the base gains when both
    axes are tuned."""

    def __init__(self, spec: TuneSpec, base_metrics: dict[str, np.ndarray]):
        self.spec = spec
        two = len(spec.axes) > 1
        self.scale = {f"{a}.{m}": (float(aggregate(spec, base_metrics[f"{a}.{m}"])[0]) if two else 1.0)
                      for a in spec.axes for m in ("istse", "int")}

    def values(self, met: dict[str, np.ndarray]) -> np.ndarray:
        """(candidates, objectives)."""
        cols = []
        for m in ("istse", "int")[: len(self.spec.objectives)]:
            cols.append(sum(aggregate(self.spec, met[f"{a}.{m}"]) / self.scale[f"{a}.{m}"] for a in self.spec.axes))
        return np.stack(cols, axis=1)

    def excess(self, met: dict[str, np.ndarray]) -> np.ndarray:
        """Seconds of saturation over the budget (<= 0: feasible), worst tuned axis."""
        if self.spec.sat_budget_s is None:
            return np.full(next(iter(met.values())).shape[0], -1.0)
        return np.max([np.mean(met[f"{a}.time_saturated_s"], axis=1) - self.spec.sat_budget_s
                       for a in self.spec.axes], axis=0)


def _sampler(spec: TuneSpec):
    import optuna

    def constraints(trial):
        return [trial.user_attrs["excess_s"]]

    cons = constraints if spec.sat_budget_s is not None else None
    if len(spec.objectives) == 2:
        return optuna.samplers.NSGAIISampler(population_size=spec.batch, seed=spec.seed, constraints_func=cons)
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=spec.seed, multivariate=True, constraints_func=cons,
                                          warn_independent_sampling=False,
                                          n_startup_trials=min(spec.batch, 10))
    return optuna.samplers.CmaEsSampler(seed=spec.seed, popsize=spec.batch, n_startup_trials=0,
                                        warn_independent_sampling=False)


def _table(met: dict[str, np.ndarray], row: int, axes) -> dict:
    return {a: {m: stats(met[f"{a}.{m}"][row]) for m in METRICS} for a in axes}


def run_tune(spec: TuneSpec, progress=None, cancel=None) -> dict:
    import optuna

    t0 = time.perf_counter()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    box = spec.search_box()
    refs = {"base": spec.base, "paper-case1": PRESETS["paper-case1"], "paper-case2": PRESETS["paper-case2"]}
    history: list[dict] = []
    convergence: list[list[float]] = []
    best: dict | None = None
    status = "done"
    with Executor(spec.scheduler) as ex:
        ref_met = evaluate(ex, spec, list(refs.values()), cancel)
        if ref_met is None:
            return _result(spec, "cancelled", [], [], None, None, {}, {}, t0)
        scorer = Scorer(spec, ref_met)
        ref_values = scorer.values(ref_met)
        study = optuna.create_study(directions=["minimize"] * len(spec.objectives), sampler=_sampler(spec))
        while len(history) < spec.n_trials:
            if cancel is not None and cancel.is_set():
                status = "cancelled"
                break
            trials, cands = [], []
            for _ in range(min(spec.batch, spec.n_trials - len(history))):
                tr = study.ask()
                params = {k: tr.suggest_float(k, lo, hi, log=k.split(".")[1] in LOG_PARAMS)
                          for k, (lo, hi) in box.items()}
                try:
                    cands.append(candidate_gains(spec, params))
                except GainError:  # cannot happen inside the box; kept as the API's own check
                    cands.append(spec.base)
                trials.append((tr, params))
            met = evaluate(ex, spec, cands, cancel)
            if met is None:
                for tr, _ in trials:
                    study.tell(tr, state=optuna.trial.TrialState.FAIL)
                status = "cancelled"
                break
            vals = scorer.values(met)
            excess = scorer.excess(met)
            for i, (tr, params) in enumerate(trials):
                feasible = bool(excess[i] <= 0.0)
                v = [float(x) for x in vals[i]]
                obj = v[0] if feasible or spec.sampler == "tpe" or len(v) == 2 else v[0] * (
                    1.0 + PENALTY_PER_S * float(excess[i]))
                tr.set_user_attr("excess_s", float(excess[i]))
                study.tell(tr, [obj] + v[1:])
                h = {"trial": tr.number, "params": params, "values": v, "objective": obj, "feasible": feasible,
                     "time_saturated_s": {a: float(np.mean(met[f"{a}.time_saturated_s"][i])) for a in spec.axes}}
                history.append(h)
                if feasible and (best is None or v[0] < best["values"][0]):
                    best = {**h, "gains": cands[i].to_json(), "metrics": _table(met, i, ("depth", "yaw"))}
                convergence.append([len(history), best["values"][0] if best else float("nan")])
            if progress is not None:
                progress(len(history), spec.n_trials, None if best is None else
                         {"objective": best["values"][0], "gains": best["gains"], "trial": best["trial"]})
        front = None
        if len(spec.objectives) == 2:
            front = [{"trial": t.number, "istse": t.values[0], "int": t.values[1], "params": t.params}
                     for t in study.best_trials if t.user_attrs.get("excess_s", -1.0) <= 0.0]
        comparison = {name: _table(ref_met, j, ("depth", "yaw")) for j, name in enumerate(refs) if name != "base"}
        if best is not None:
            comparison = {"tuned": best["metrics"], **comparison}
    ref_vals = {name: [float(x) for x in ref_values[j]] for j, name in enumerate(refs) if name != "base"}
    return _result(spec, status, history, convergence, best, front, comparison, ref_vals, t0)


def _result(spec, status, history, convergence, best, front, comparison, ref_vals, t0) -> dict:
    return {"kind": "tune", "status": status, "spec": spec.to_json(), "evaluations": len(history),
            "best": best, "history": history, "convergence": convergence, "front": front,
            "comparison": comparison, "reference_values": ref_vals,
            "reference_objective": {k: v[0] for k, v in ref_vals.items()},
            "elapsed_s": time.perf_counter() - t0}


def gain_file(result: dict) -> dict:
    """What ``--out`` writes: a gain set ``gcs run --gains``, ``gcs study --gains`` and the
    station load, with where it came from."""
    s = result["spec"]
    return {**result["best"]["gains"],
            "source": {"tool": "gcs tune", "axes": s["axes"], "law": s["law"], "scenario": s["scenario"]["name"],
                       "n_vehicles": s["n_vehicles"], "robust": s["robust"], "seed": s["seed"],
                       "objective": result["best"]["values"][0], "trial": result["best"]["trial"]}}


def _fmt(v) -> str:
    return "inf" if v is None or (isinstance(v, float) and math.isinf(v)) else f"{v:.4g}"


def format_tune(result: dict) -> str:
    s = result["spec"]
    robust = s["robust"] if s["robust"] == "mean" else f"quantile {s['quantile']}"
    lines = [f"tune: {', '.join(s['axes'])}, {s['law']}, scenario {s['scenario']['name']}, "
             f"{s['n_vehicles']} vehicle(s), {robust}, "
             f"{result['evaluations']} candidates in {result['elapsed_s']:.1f} s"]
    if result["best"] is None:
        lines.append("no feasible candidate")
        return "\n".join(lines)
    sets = {"tuned": result["best"]["gains"], "paper-case1 (Table 3)": PRESETS["paper-case1"].to_json(),
            "paper-case2 (Table 4)": PRESETS["paper-case2"].to_json()}
    fields = ("b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d")
    for a in s["axes"]:
        lines += table([f"{a} gains", *fields],
                       [[f"  {name}", *(_fmt(g[a][f]) for f in fields)] for name, g in sets.items()])
    cols = ("rmse", "istse", "int", "ss_err", "time_saturated_s")
    for a in s["axes"]:
        lines += table([f"{a} (mean over vehicles)", *cols],
                       [[f"  {name}", *(f"{tab[a][c]['mean']:.5g}" for c in cols)]
                        for name, tab in result["comparison"].items()])
    lines.append(f"objective: tuned {result['best']['values'][0]:.5g}; " + ", ".join(
        f"{k} {v:.5g}" for k, v in result["reference_objective"].items()))
    if result["front"]:
        lines.append(f"Pareto front: {len(result['front'])} candidates")
    return "\n".join(lines)


def spec_from_args(args) -> TuneSpec:
    d = {"axes": args.axes, "law": args.law, "scenario": args.scenario, "uncertainty": args.uncertainty,
         "n_vehicles": args.n, "robust": args.robust, "quantile": args.quantile, "objectives": args.objectives,
         "sampler": args.sampler, "n_trials": args.trials, "batch": args.batch, "seed": args.seed,
         "chunk": args.chunk, "scheduler": args.scheduler, "vehicle": args.vehicle}
    if args.sat_budget is not None:
        d["sat_budget_s"] = args.sat_budget
    if args.base:
        d["base"] = args.base
    if args.range:
        ranges = {}
        for r in args.range:
            k, _, v = r.partition("=")
            lo, _, hi = v.partition(":")
            try:
                ranges[k] = [float(lo), float(hi)]
            except ValueError:
                ranges[k] = v
        d["ranges"] = ranges
    return TuneSpec.from_json(d)


def write_gains_to(path: str | None):
    """What `gcs tune --out FILE` does with the result: the best gains as a gain file."""
    def write(result: dict) -> list[str]:
        if result["best"] is None or not path:
            return []
        Path(path).write_text(json.dumps(gain_file(result), indent=2) + "\n")
        return [f"gains written to {path} (gcs run --gains {path})"]
    return write
