"""The paper's Case 2 tuning procedure: which experiment comes next, from those done so far.

The paper obtains its Table 4 gains by a procedure a pilot can follow in the water
(docs/tuning-station.md): choose d_p (the linear region); with b_d ≈ 0 and μ_p = 0 raise b_p until the
closed loop oscillates; choose d_d > d_p with μ_d = 0; raise b_d until the oscillations die down;
finally adjust μ_p < μ_d. :class:`GuidedConfig` is one axis's session and its limits,
:class:`Step` one experiment done (with the :class:`gcs.tuning.oscillation.Oscillation` its
telemetry showed), and :func:`propose` turns the steps done so far into the next
:class:`Proposal`, so undoing a step is forgetting it.

It is its own module because it is the procedure alone: pure functions of a configuration and
a list of steps, with no clock, no telemetry and no station, tested on made-up steps. The
session that flies each proposal on the live vehicle is :mod:`gcs.tuning.guided`.

The gain ranges are the API's (:class:`gcs.control.gains.AxisGains` validates every proposal):
``b_d = 0`` is outside them, so the "no derivative action" of the first phase is the smallest
value this assistant uses, :data:`B_D_OFF`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from gcs.control.gains import AXES, PAPER_CASE2, AxisGains
from gcs.tuning.oscillation import Oscillation
from sim.errors import RangeError

#: "No derivative action": the smallest b_d used (the API refuses 0; docs/tuning-station.md).
B_D_OFF = 1e-3
PHASES = ("raise_b_p", "raise_b_d", "mu_p", "done")
#: What each phase varies.
PHASE_FIELD = {"raise_b_p": "b_p", "raise_b_d": "b_d", "mu_p": "mu_p", "done": None}


@dataclass(frozen=True)
class GuidedConfig:
    """One axis's session. Set-point, step and threshold in the telemetry's units (m or deg);
    gains in SI units on m and rad as everywhere (:mod:`gcs.control.gains`)."""

    axis: str
    setpoint: float
    step: float
    d_p: float
    d_d: float
    b_p_start: float
    b_p_max: float
    b_p_factor: float = 1.3
    b_d_factor: float = 1.5
    b_d_max: float = 500.0
    mu_d: float = 0.2
    mu_p_fractions: tuple = (0.0, 0.25, 0.5, 0.75)
    observe_s: float = 15.0
    settle_s: float = 3.0
    threshold: float = 0.01

    @classmethod
    def defaults(cls, axis: str, setpoint: float, **given) -> GuidedConfig:
        """Defaults scaled on the paper's Table 4 for that axis: d_p and the ratio d_d/d_p
        from it, a start of b_p a quarter of its b_p, a ceiling five times it."""
        if axis not in AXES:
            raise RangeError("axis", axis, ", ".join(AXES), f"axis = {axis!r}: allowed: {', '.join(AXES)}")
        p = getattr(PAPER_CASE2, axis)
        d_p = given.pop("d_p", None) or p.d_p
        base = {"step": 0.1 if axis == "depth" else 10.0, "d_p": d_p, "d_d": d_p * p.d_d / p.d_p,
                "b_p_start": p.b_p / 4.0, "b_p_max": p.b_p * 5.0,
                "threshold": 0.01 if axis == "depth" else 1.0}
        base.update({k: v for k, v in given.items() if v is not None})
        return cls(axis=axis, setpoint=setpoint, **base)

    def check(self, max_depth_m: float | None) -> None:
        """Refuse what would leave the gain ranges or the depth limit (RangeError: 422)."""
        _positive("step", self.step)
        _positive("threshold", self.threshold)
        _positive("observe_s", self.observe_s, hi=120.0)
        AxisGains(b_p=self.b_p_start, d_p=self.d_p, mu_p=0.0, b_d=B_D_OFF, d_d=self.d_d, mu_d=0.0)
        if not self.d_d > self.d_p:
            raise RangeError("d_d", self.d_d, f"(d_p = {self.d_p:g}, inf)",
                             f"d_d = {self.d_d:g} must be larger than d_p = {self.d_p:g} (the paper's Case 2)")
        if not self.b_p_start < self.b_p_max:
            raise RangeError("b_p_max", self.b_p_max, f"(b_p_start = {self.b_p_start:g}, inf)")
        # the ceiling is a gain the session may propose: within the gain range too
        AxisGains(b_p=self.b_p_max, d_p=self.d_p, mu_p=0.0, b_d=B_D_OFF, d_d=self.d_d, mu_d=0.0)
        if not 0.0 < self.mu_d <= 1.0:
            raise RangeError("mu_d", self.mu_d, "(0, 1]")
        if self.axis == "yaw" and not -360.0 <= self.setpoint <= 360.0 - self.step:
            raise RangeError("setpoint", self.setpoint, f"[-360, {360.0 - self.step:g}] deg")
        if self.axis == "depth":
            # the step goes down from the set-point, and an overshoot of two steps stays legal
            hi = (max_depth_m if max_depth_m is not None else math.inf) - 3.0 * self.step
            if not 0.0 <= self.setpoint <= hi:
                raise RangeError("setpoint", self.setpoint, f"[0, {hi:g}] m",
                                 f"setpoint = {self.setpoint:g} m: with a step of {self.step:g} m the "
                                 f"set-point must be in [0, {hi:g}] m (the depth limit minus three steps)")

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["mu_p_fractions"] = list(self.mu_p_fractions)
        return d


def _positive(name: str, v, hi: float = math.inf) -> None:
    if not isinstance(v, (int, float)) or not math.isfinite(v) or not 0.0 < v <= hi:
        raise RangeError(name, v, f"(0, {hi:g}]")


@dataclass(frozen=True)
class Proposal:
    """The next experiment: its phase, the field it varies and the gains to try."""

    phase: str
    field: str | None
    value: float | None
    gains: AxisGains
    why: str

    def to_json(self) -> dict:
        return {"phase": self.phase, "field": self.field, "value": self.value,
                "gains": self.gains.to_json(), "why": self.why}


@dataclass(frozen=True)
class Step:
    """One experiment done: what was tried and what the telemetry showed."""

    index: int
    phase: str
    field: str | None
    value: float | None
    gains: AxisGains
    target: float
    oscillation: Oscillation
    istse: float  # ∫ t² e² dt of the step response (t from the step, e in SI: m or rad)
    outcome: str  # "ok" or "unsafe: ..." (the experiment was stopped)
    t_start: float
    t_end: float

    @property
    def safe(self) -> bool:
        return self.outcome == "ok"

    def to_json(self) -> dict:
        return {"index": self.index, "phase": self.phase, "field": self.field, "value": self.value,
                "gains": self.gains.to_json(), "target": self.target, "oscillation": self.oscillation.to_json(),
                "istse": self.istse, "outcome": self.outcome, "t_start": self.t_start, "t_end": self.t_end}


def _of(steps: list[Step], phase: str) -> list[Step]:
    return [s for s in steps if s.phase == phase]


def phase_gains(cfg: GuidedConfig, steps: list[Step]) -> dict:
    """What the phases finished so far fixed: b_p after raise_b_p, b_d after raise_b_d."""
    out = {}
    bp = _of(steps, "raise_b_p")
    if bp and _b_p_finished(cfg, bp):
        last = bp[-1]
        # an experiment stopped as unsafe keeps the last b_p that was flown safely
        safe = [s for s in bp if s.safe]
        out["b_p"] = last.value if last.safe or not safe else safe[-1].value
    bd = _of(steps, "raise_b_d")
    if bd and _b_d_finished(cfg, bd):
        safe = [s for s in bd if s.safe]
        out["b_d"] = bd[-1].value if bd[-1].safe or not safe else safe[-1].value
    return out


def _b_p_finished(cfg: GuidedConfig, bp: list[Step]) -> bool:
    last = bp[-1]
    return last.oscillation.sustained or not last.safe or last.value >= cfg.b_p_max


def _b_d_finished(cfg: GuidedConfig, bd: list[Step]) -> bool:
    last = bd[-1]
    return (last.safe and last.oscillation.died_down) or not last.safe or last.value >= cfg.b_d_max


def _mu_p_values(cfg: GuidedConfig) -> list[float]:
    return [round(f * cfg.mu_d, 6) for f in cfg.mu_p_fractions if 0.0 <= f < 1.0]


def best_mu_step(cfg: GuidedConfig, steps: list[Step]) -> Step | None:
    """Of the μ_p experiments, the one with the lowest step-response ISTSE that did not keep
    oscillating (any, if all did)."""
    mu = [s for s in _of(steps, "mu_p") if s.safe]
    calm = [s for s in mu if not s.oscillation.sustained] or mu
    return min(calm, key=lambda s: s.istse) if calm else None


def propose(cfg: GuidedConfig, steps: list[Step]) -> Proposal:
    """The next step, from the steps done so far (so undoing a step is forgetting it)."""
    fixed = phase_gains(cfg, steps)

    def gains(**kw) -> AxisGains:
        base = {"b_p": cfg.b_p_start, "d_p": cfg.d_p, "mu_p": 0.0, "b_d": B_D_OFF, "d_d": cfg.d_d, "mu_d": 0.0}
        return AxisGains(**{**base, **kw})

    if "b_p" not in fixed:
        bp = _of(steps, "raise_b_p")
        if not bp:
            v, why = cfg.b_p_start, f"start: b_p = {cfg.b_p_start:g} with μ_p = 0 and no derivative action"
        else:
            last = bp[-1]
            v = min(last.value * cfg.b_p_factor, cfg.b_p_max)
            why = (f"no sustained oscillation at b_p = {last.value:g} "
                   f"(amplitude {last.oscillation.amplitude:.3g}): raise b_p ×{cfg.b_p_factor:g}")
        return Proposal("raise_b_p", "b_p", _round(v), gains(b_p=_round(v)), why)
    b_p = fixed["b_p"]
    if "b_d" not in fixed:
        bd = _of(steps, "raise_b_d")
        if not bd:
            v = 0.1 * b_p
            last_bp = _of(steps, "raise_b_p")[-1]
            o = last_bp.oscillation
            seen = (f"oscillation at b_p = {b_p:g} (amplitude {o.amplitude:.3g}, period "
                    f"{o.period_s:.3g} s)" if o.sustained else f"b_p stopped at {b_p:g} ({last_bp.outcome})")
            why = f"{seen}: keep it, d_d = {cfg.d_d:g} > d_p, μ_d = 0; raise b_d from {v:g}"
        else:
            last = bd[-1]
            v = min(last.value * cfg.b_d_factor, cfg.b_d_max)
            why = (f"the oscillation has not died down at b_d = {last.value:g} ({last.oscillation.half_cycles} "
                   f"half-cycles above the threshold): raise b_d ×{cfg.b_d_factor:g}")
        return Proposal("raise_b_d", "b_d", _round(v), gains(b_p=b_p, b_d=_round(v)), why)
    b_d = fixed["b_d"]
    done_mu = [s.value for s in _of(steps, "mu_p")]
    todo = [m for m in _mu_p_values(cfg) if m not in done_mu]
    if todo:
        v = todo[0]
        why = (f"b_d = {b_d:g} damps the oscillation: with μ_d = {cfg.mu_d:g}, try μ_p = {v:g} "
               f"(μ_p < μ_d); the lowest step-response ISTSE wins")
        return Proposal("mu_p", "mu_p", v, gains(b_p=b_p, b_d=b_d, mu_d=cfg.mu_d, mu_p=v), why)
    best = best_mu_step(cfg, steps)
    g = best.gains if best is not None else gains(b_p=b_p, b_d=b_d, mu_d=cfg.mu_d)
    why = (f"done: μ_p = {g.mu_p:g} gave the lowest step-response ISTSE ({best.istse:.3g}); accept to keep these gains"
           if best is not None else "done: accept to keep these gains")
    return Proposal("done", None, None, g, why)


def _round(v: float) -> float:
    return float(f"{v:.4g}")


def with_value(p: Proposal, value) -> Proposal:
    """The proposal with the pilot's own value for the field it varies (validated)."""
    if p.field is None:
        raise RangeError("value", value, "nothing (this step varies no gain)")
    g = dataclasses.replace(p.gains, **{p.field: value})  # AxisGains refuses out-of-range values
    return dataclasses.replace(p, value=float(value), gains=g, why=f"{p.field} = {value:g}, chosen by the pilot")
