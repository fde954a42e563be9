"""What a study or a tuning run is asked to do: validated specs, one field each, JSON both ways.

Every refusal is a :class:`sim.errors.RangeError` naming the field, the value and the allowed
range (the API's one 422 shape), raised before any simulation runs. ``from_json`` takes what a
request body or the command line gives (names of presets, scenarios and files, or their
content); the spec holds the resolved objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gcs.control.gains import AXES, B_RANGE, D_RANGE, MU_RANGE, PRESETS, GainSet, load_gains
from gcs.tuning.scenario import Scenario, load_scenario
from gcs.tuning.uncertainty import Uncertainty, load_uncertainty
from sim.errors import RangeError
from sim.vehicle import available_vehicles, load_vehicle

LAWS = ("case1", "case2")  # Case 1: linear PD+ (k_p, k_d); Case 2: NLPD+ (b, d, mu of P and D)
#: the gains each law tunes; Case 1's k_p, k_d are b_p, b_d with d = inf, mu = 1 (Table 3)
LAW_PARAMS = {"case1": ("b_p", "b_d"), "case2": ("b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d")}
#: default search box per axis and gain (SI; yaw in rad): wide around Tables 3-4, within the
#: ranges the API accepts (gcs.control.gains: B_RANGE, D_RANGE, MU_RANGE)
DEFAULT_RANGES = {
    "depth": {"b_p": (1.0, 500.0), "d_p": (0.005, 1.0), "mu_p": (0.0, 1.0),
              "b_d": (0.5, 300.0), "d_d": (0.01, 2.0), "mu_d": (0.0, 1.0)},
    "yaw": {"b_p": (0.1, 100.0), "d_p": (0.01, 1.0), "mu_p": (0.0, 1.0),
            "b_d": (0.05, 50.0), "d_d": (0.02, 3.0), "mu_d": (0.0, 1.0)},
}
#: the gains searched on a log scale (scale parameters); mu is searched linearly
LOG_PARAMS = ("b_p", "b_d", "d_p", "d_d")
METRICS = ("rmse", "istse", "int", "ss_err", "max_abs_err", "time_saturated_s")
STATS = ("mean", "p5", "p50", "p95", "worst")
MAX_VEHICLES = 100_000
MAX_SEED = 2**32 - 1


class SpecError(RangeError):
    """A study or tune spec refused: field, value and allowed range."""


#: The most simulated time one job the station runs for its dashboard may ask for, in
#: vehicle-seconds (runs x vehicles x scenario duration): about three minutes of both cores at
#: the batch's measured 10,870 vehicle-s/s (docs/benchmarks.md, `gcs bench tune`), longer in the worker's
#: low priority beside a flying vehicle. Larger studies are for `gcs study` / `gcs tune`.
STATION_JOB_BUDGET_VEHICLE_S = 2_000_000


def job_cost_vehicle_s(spec: StudySpec | TuneSpec) -> float:
    """Simulated vehicle-seconds a job will fly: every trial of a tune flies its N vehicles."""
    runs = spec.n_trials if isinstance(spec, TuneSpec) else 1
    return runs * spec.n_vehicles * spec.scenario.duration_s


def within_station_budget(spec: StudySpec | TuneSpec, budget: float = STATION_JOB_BUDGET_VEHICLE_S):
    """``spec``, or SpecError naming the field to shrink, the cost and the budget."""
    cost = job_cost_vehicle_s(spec)
    if cost > budget:
        tune = isinstance(spec, TuneSpec)
        what = (f"n_trials x n_vehicles x duration = {spec.n_trials} x {spec.n_vehicles} x "
                f"{spec.scenario.duration_s:g} s" if tune else
                f"n_vehicles x duration = {spec.n_vehicles} x {spec.scenario.duration_s:g} s")
        most = max(1, int(budget // (spec.scenario.duration_s * (spec.n_trials if tune else 1))))
        raise SpecError("n_vehicles", spec.n_vehicles, f"at most {most} here (a budget of {budget:,.0f} "
                        "vehicle-seconds per job)",
                        f"{what} = {cost:,.0f} vehicle-seconds is over the station's budget of {budget:,.0f} "
                        f"per job (with these other fields, n_vehicles <= {most}); run larger jobs "
                        "with `gcs study` / `gcs tune`")
    return spec


def _int(name: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise SpecError(name, v, f"integers in [{lo}, {hi}]")
    return v


def _float(name: str, v, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise SpecError(name, v, f"[{lo:g}, {hi:g}]")
    return float(v)


def _choice(name: str, v, allowed) -> str:
    if v not in allowed:
        raise SpecError(name, v, ", ".join(allowed))
    return v


def _common(d: dict, known: set[str], kind: str) -> dict:
    if not isinstance(d, dict):
        raise SpecError(kind, d, "an object", f"a {kind} spec must be an object")
    for k in d:
        if k not in known:
            raise SpecError(k, d[k], ", ".join(sorted(known)), f"{k}: unknown field of a {kind} spec; "
                            f"allowed: {', '.join(sorted(known))}")
    out = {}
    vehicle = d.get("vehicle", "l2rov")
    try:
        v = load_vehicle(vehicle) if isinstance(vehicle, str) else None
    except ValueError as exc:
        raise SpecError("vehicle", vehicle, ", ".join(available_vehicles()) + " or a vehicle file", str(exc)) from None
    if v is None:
        raise SpecError("vehicle", vehicle, ", ".join(available_vehicles()) + " or a vehicle file")
    out["vehicle"] = vehicle
    out["scenario"] = load_scenario(d.get("scenario", "paper1"), max_depth_m=v.max_depth_m)
    out["uncertainty"] = load_uncertainty(d.get("uncertainty", "default"))
    out["seed"] = _int("seed", d.get("seed", 1), 0, MAX_SEED)
    out["chunk"] = _int("chunk", d.get("chunk", 256), 1, 65_536)
    sched = d.get("scheduler")
    if sched is not None and (not isinstance(sched, str) or not sched.startswith(("tcp://", "tls://", "inproc://"))):
        raise SpecError("scheduler", sched, "null or a Dask scheduler address tcp://HOST:PORT")
    out["scheduler"] = sched
    return out


def parse_pass_spec(v) -> dict[str, float]:
    """``{"depth.rmse": 0.01, ...}`` or the command line's ``depth.rmse=0.01,yaw.ss_err=0.002``:
    a run passes when each named metric is at most its bound."""
    if v is None or v == "":
        return {}
    if isinstance(v, str):
        items = {}
        for part in v.split(","):
            key, sep, num = part.partition("=")
            if not sep:
                raise SpecError("spec", part, "AXIS.METRIC=BOUND[,...]",
                                f"spec: {part!r} must be AXIS.METRIC=BOUND, e.g. depth.rmse=0.01")
            try:
                items[key.strip()] = float(num)
            except ValueError:
                raise SpecError(f"spec.{key.strip()}", num, "a number") from None
        v = items
    if not isinstance(v, dict):
        raise SpecError("spec", v, "an object {AXIS.METRIC: bound}")
    out = {}
    allowed = [f"{a}.{m}" for a in AXES for m in METRICS]
    for k, b in v.items():
        _choice(f"spec.{k}" if k in allowed else "spec", k, allowed)
        out[k] = _float(f"spec.{k}", b, 0.0, 1e12)
    return out


@dataclass(frozen=True)
class StudySpec:
    """One gain set flown over N Monte-Carlo vehicles on one scenario."""

    gains: GainSet
    gains_name: str = "custom"
    scenario: Scenario = field(default_factory=lambda: load_scenario("paper1"))
    uncertainty: Uncertainty = field(default_factory=lambda: load_uncertainty("default"))
    n_vehicles: int = 100
    seed: int = 1
    spec: dict[str, float] = field(default_factory=dict)
    chunk: int = 256
    scheduler: str | None = None
    traces: bool = False  # keep every run's error trajectory (for --plots envelopes)
    vehicle: str = "l2rov"  # preset name or vehicle file: the nominal vehicle (and model)

    KNOWN = frozenset({"gains", "scenario", "uncertainty", "n_vehicles", "seed", "spec", "chunk",
                       "scheduler", "traces", "vehicle"})

    @classmethod
    def from_json(cls, d: dict) -> StudySpec:
        c = _common(d, set(cls.KNOWN), "study")
        g = d.get("gains", "paper-case2")
        return cls(gains=load_gains(g), gains_name=g if isinstance(g, str) else "custom",
                   n_vehicles=_int("n_vehicles", d.get("n_vehicles", 100), 1, MAX_VEHICLES),
                   spec=parse_pass_spec(d.get("spec")), traces=bool(d.get("traces", False)), **c)

    def to_json(self) -> dict:
        return {"gains": self.gains.to_json(), "gains_name": self.gains_name,
                "scenario": self.scenario.to_json(), "uncertainty": self.uncertainty.to_json(),
                "n_vehicles": self.n_vehicles, "seed": self.seed, "spec": self.spec,
                "chunk": self.chunk, "scheduler": self.scheduler, "vehicle": self.vehicle}


@dataclass(frozen=True)
class TuneSpec:
    """Find gains minimising ISTSE (and, with two objectives, INT) on a scenario."""

    axes: tuple[str, ...] = ("depth",)
    law: str = "case2"
    scenario: Scenario = field(default_factory=lambda: load_scenario("paper1"))
    uncertainty: Uncertainty = field(default_factory=lambda: load_uncertainty("none"))
    n_vehicles: int = 1
    robust: str = "mean"  # "mean" | "quantile" over the N vehicles
    quantile: float = 0.9
    objectives: tuple[str, ...] = ("istse",)  # or ("istse", "int"): the Pareto front
    sampler: str = "cmaes"  # "cmaes" | "tpe"; two objectives always use NSGA-II
    n_trials: int = 200
    batch: int = 20  # candidates per batch (CMA-ES population, NSGA-II generation)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)  # "depth.b_p": (lo, hi)
    sat_budget_s: float | None = None  # per tuned axis, mean over vehicles
    base: GainSet = field(default_factory=lambda: PRESETS["paper-case2"])
    seed: int = 1
    chunk: int = 256
    scheduler: str | None = None
    vehicle: str = "l2rov"

    KNOWN = frozenset({"axes", "law", "scenario", "uncertainty", "n_vehicles", "robust", "quantile",
                       "objectives", "sampler", "n_trials", "batch", "ranges", "sat_budget_s", "base",
                       "seed", "chunk", "scheduler", "vehicle"})

    @classmethod
    def from_json(cls, d: dict) -> TuneSpec:
        c = _common({**{"uncertainty": "none"}, **d} if isinstance(d, dict) else d, set(cls.KNOWN), "tune")
        axes = d.get("axes", ["depth"])
        if isinstance(axes, str):
            axes = [a.strip() for a in axes.split(",")]
        if not isinstance(axes, (list, tuple)) or not axes or len(set(axes)) != len(axes):
            raise SpecError("axes", axes, "depth, yaw or both")
        for a in axes:
            _choice("axes", a, AXES)
        law = _choice("law", d.get("law", "case2"), LAWS)
        objectives = d.get("objectives", ["istse"])
        if isinstance(objectives, str):
            objectives = [o.strip() for o in objectives.split(",")]
        if list(objectives) not in (["istse"], ["istse", "int"]):
            raise SpecError("objectives", objectives, '["istse"] or ["istse", "int"]')
        n_vehicles = _int("n_vehicles", d.get("n_vehicles", 1), 1, 4096)
        ranges = {}
        raw = d.get("ranges") or {}
        if not isinstance(raw, dict):
            raise SpecError("ranges", raw, 'an object {"AXIS.GAIN": [low, high]}')
        for k, r in raw.items():
            axis, _, g = k.partition(".")
            if axis not in axes or g not in LAW_PARAMS[law]:
                allowed = ", ".join(f"{a}.{p}" for a in axes for p in LAW_PARAMS[law])
                raise SpecError(f"ranges.{k}", r, allowed, f"ranges.{k}: not a gain being tuned; allowed: {allowed}")
            if not isinstance(r, (list, tuple)) or len(r) != 2:
                raise SpecError(f"ranges.{k}", r, "[low, high]")
            # a search box inside the gains the API accepts: every candidate is a gain set it takes
            lo_lim, hi_lim = {"b": B_RANGE, "d": D_RANGE, "m": MU_RANGE}[g[0]]
            lo = _float(f"ranges.{k}[0]", r[0], lo_lim, hi_lim)
            hi = _float(f"ranges.{k}[1]", r[1], lo, hi_lim)
            ranges[k] = (lo, hi)
        budget = d.get("sat_budget_s")
        if budget is not None:
            budget = _float("sat_budget_s", budget, 0.0, c["scenario"].duration_s)
        base = d.get("base", "paper-case1" if law == "case1" else "paper-case2")
        return cls(axes=tuple(axes), law=law, n_vehicles=n_vehicles,
                   robust=_choice("robust", d.get("robust", "mean"), ("mean", "quantile")),
                   quantile=_float("quantile", d.get("quantile", 0.9), 0.5, 1.0),
                   objectives=tuple(objectives),
                   sampler=_choice("sampler", d.get("sampler", "cmaes"), ("cmaes", "tpe")),
                   n_trials=_int("n_trials", d.get("n_trials", 200), 2, 100_000),
                   batch=_int("batch", d.get("batch", 20), 2, 1024),
                   ranges=ranges, sat_budget_s=budget, base=load_gains(base), **c)

    def search_box(self) -> dict[str, tuple[float, float]]:
        """``{"AXIS.GAIN": (low, high)}`` of every gain searched."""
        return {f"{a}.{p}": self.ranges.get(f"{a}.{p}", DEFAULT_RANGES[a][p])
                for a in self.axes for p in LAW_PARAMS[self.law]}

    def to_json(self) -> dict:
        return {"axes": list(self.axes), "law": self.law, "scenario": self.scenario.to_json(),
                "uncertainty": self.uncertainty.to_json(), "n_vehicles": self.n_vehicles,
                "robust": self.robust, "quantile": self.quantile, "objectives": list(self.objectives),
                "sampler": self.sampler, "n_trials": self.n_trials, "batch": self.batch,
                "ranges": {k: list(v) for k, v in self.search_box().items()},
                "sat_budget_s": self.sat_budget_s, "base": self.base.to_json(), "seed": self.seed,
                "chunk": self.chunk, "scheduler": self.scheduler, "vehicle": self.vehicle}
