"""The paper's Case 2 tuning heuristic, as a step-by-step assistant on the live vehicle.

The paper obtains its Table 4 gains by a procedure a pilot can follow in the water
(docs/tuning-station.md): choose d_p (the linear region); with b_d ≈ 0 and μ_p = 0 raise b_p until the
closed loop oscillates; choose d_d > d_p with μ_d = 0; raise b_d until the oscillations die down;
finally adjust μ_p < μ_d. Each step here is one experiment around a safe set-point: the
proposed gains are applied to one axis, the set-point steps by a small amount, and the error is
watched for a fixed (vehicle) time. :func:`detect_oscillation` reads the amplitude, the period
and the decay of the response from that telemetry; :func:`propose` turns the steps done so far
into the next one. Both are pure (tested on signals with known answers); :class:`GuidedSession`
runs the experiments in the station server as an asyncio task, issuing every change as a
command through :meth:`gcs.server.station.Station.command` (the control loop applies it), never on the
loop's thread.

The gain ranges are the API's (:class:`gcs.control.gains.AxisGains` validates every proposal):
``b_d = 0`` is outside them, so the "no derivative action" of the first phase is the smallest
value this assistant uses, :data:`B_D_OFF`.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import find_peaks

from gcs.control import metrics
from gcs.control.gains import PAPER_CASE2, AxisGains
from gcs.flight import commands as cmd
from gcs.server.auth import LeaseConflict
from gcs.shared.errors import Conflict
from sim.errors import RangeError

log = logging.getLogger(__name__)

AXES = ("depth", "yaw")
#: The telemetry fields of an axis: measured value, its reference and the error (m or deg).
AXIS_FIELDS = {"depth": ("depth_m", "depth_ref_m", "depth_err_m"), "yaw": ("yaw_deg", "yaw_ref_deg", "yaw_err_deg")}
#: The mode that must be engaged for the axis's loop to be closed.
AXIS_MODE = {"depth": "auto_depth", "yaw": "auto_heading"}
#: "No derivative action": the smallest b_d used (the API refuses 0; docs/tuning-station.md).
B_D_OFF = 1e-3
PHASES = ("raise_b_p", "raise_b_d", "mu_p", "done")
#: How long (wall seconds) the session waits for its pilot's dashboard to come back.
PILOT_GRACE_S = 10.0
#: The states of a session that has not ended.
ACTIVE = ("settling", "ready", "running", "finishing")
#: What each phase varies.
PHASE_FIELD = {"raise_b_p": "b_p", "raise_b_d": "b_d", "mu_p": "mu_p", "done": None}


# --- reading an oscillation from telemetry ----------------------------------------------------


@dataclass(frozen=True)
class Oscillation:
    """What a step response shows. Amplitudes are half peak-to-trough, in the error's unit."""

    amplitude: float  # mean of the last two half-cycle amplitudes (0 without any)
    period_s: float | None  # twice the mean time between alternate extrema
    half_cycles: int  # half-cycles of at least the detection threshold
    decay_per_cycle: float | None  # ratio of amplitudes one full cycle apart (geometric mean)
    sustained: bool  # it keeps oscillating to the end of the window without dying out
    died_down: bool  # at most one overshoot and one undershoot above the threshold
    threshold: float

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def _alternating(x: np.ndarray, threshold: float) -> list[int]:
    """Indices of the maxima and minima of ``x`` with a prominence of at least 2·threshold,
    in time order, forced to alternate (of two maxima in a row the higher is kept)."""
    peaks, _ = find_peaks(x, prominence=2.0 * threshold)
    troughs, _ = find_peaks(-x, prominence=2.0 * threshold)
    out: list[tuple[int, int]] = []
    for i, kind in sorted([(int(i), 1) for i in peaks] + [(int(i), -1) for i in troughs]):
        if out and out[-1][1] == kind:
            if kind * x[i] > kind * x[out[-1][0]]:
                out[-1] = (i, kind)
            continue
        out.append((i, kind))
    return [i for i, _ in out]


def detect_oscillation(t, e, *, threshold: float, sustained_decay: float = 0.9,
                       min_cycles: int = 2, died_half_cycles: int = 2) -> Oscillation:
    """The oscillation of the error ``e(t)`` after a set-point step.

    The analysis starts where the error first changes sign (the response has reached the
    reference). Extrema are found with ``scipy.signal.find_peaks`` by prominence, so sensor
    noise below ``threshold`` (half-amplitude) is ignored. It is *sustained* when there are at
    least ``min_cycles`` full cycles, the amplitude one cycle later is at least
    ``sustained_decay`` times the one before (geometric mean over the window), and the last
    extremum is within one and a half periods of the window's end; it has *died down* when at
    most ``died_half_cycles`` half-cycles reach the threshold.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float)
    none = Oscillation(0.0, None, 0, None, False, True, threshold)
    s = np.signbit(e)
    cross = np.nonzero(s[1:] != s[:-1])[0]
    if t.size < 3 or cross.size == 0:
        return none
    i0 = int(cross[0])
    x, tx = e[i0:], t[i0:]
    ext = _alternating(x, threshold)
    if len(ext) < 2:
        return none
    halves = np.abs(np.diff(x[ext])) / 2.0
    n = int(np.sum(halves >= threshold))
    period = float(2.0 * np.mean(np.diff(tx[ext]))) if len(ext) >= 3 else None
    decay = None
    if halves.size >= 3 and halves[0] > 0:
        decay = float((halves[-1] / halves[0]) ** (2.0 / (halves.size - 1)))
    amplitude = float(np.mean(halves[-2:]))
    reaches_end = period is not None and tx[-1] - tx[ext[-1]] <= 1.5 * period
    sustained = bool(n >= 2 * min_cycles and decay is not None and decay >= sustained_decay and reaches_end)
    return Oscillation(amplitude, period, n, decay, sustained, n <= died_half_cycles, threshold)


# --- the procedure --------------------------------------------------------------------------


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


# --- the session, in the station server --------------------------------------------------------


class GuidedError(Exception):
    """The session cannot go on (the vehicle was disarmed, control was taken, ...)."""


@dataclass
class GuidedSession:
    """One axis's guided tuning on the live vehicle, driven by the pilot's accept/undo/abort.

    ``station`` is the :class:`gcs.server.station.Station`; ``who`` the caller identity its commands
    go out as (so they pass through the same lease as the pilot's own).
    """

    station: object
    cfg: GuidedConfig
    who: dict
    before: dict  # the gains in force when the session started (both axes, JSON)
    steps: list[Step] = field(default_factory=list)
    state: str = "ready"  # settling | ready | running | finishing | finished | aborted | failed
    message: str = ""
    live: dict | None = None  # the running experiment's progress
    _task: asyncio.Task | None = None
    _samples: asyncio.Queue | None = None
    _target: float | None = None
    _pilot_missing_since: float | None = None
    _watchdog: asyncio.Task | None = None
    final: AxisGains | None = None  # the gains kept, once finished

    # --- what the page shows ----------------------------------------------------------------
    def to_json(self) -> dict:
        active = self.state in ACTIVE
        prop = propose(self.cfg, self.steps) if active else None
        return {"axis": self.cfg.axis, "state": self.state, "message": self.message,
                "config": self.cfg.to_json(), "before": self.before[self.cfg.axis],
                "steps": [s.to_json() for s in self.steps],
                "proposal": prop.to_json() if prop else None,
                "detection": {"threshold": self.cfg.threshold, "unit": "m" if self.cfg.axis == "depth" else "deg",
                              "sustained_decay": 0.9, "min_cycles": 2, "died_half_cycles": 2},
                "live": self.live}

    def publish(self) -> None:
        msg = {"type": "tuning", "guided": self.to_json()}
        for client in list(self.station.ws_clients.values()):
            client.send(msg)

    # --- telemetry ---------------------------------------------------------------------------
    def on_telemetry(self, tel) -> None:
        """Bus subscriber (event loop thread): only while an experiment listens."""
        if self._samples is not None:
            self._samples.put_nowait(tel)

    def _check_pilot(self) -> None:
        """The session is its pilot's. A dashboard that reconnects gets a new client id: the
        session follows the pilot dashboard of the same name. With no such dashboard for
        :data:`PILOT_GRACE_S` it stops (and a closed dashboard's id is never handed the lease
        again by this session's commands)."""
        if self.who.get("via") != "websocket" or self.who["client_id"] in self.station.ws_clients:
            self._pilot_missing_since = None
            return
        again = [cid for cid, c in self.station.ws_clients.items()
                 if c.name == self.who["name"] and getattr(c.role, "value", c.role) == "pilot"]
        if again:
            self.who = {**self.who, "client_id": again[0]}
            self._pilot_missing_since = None
            return
        now = time.monotonic()
        if self._pilot_missing_since is None:
            self._pilot_missing_since = now
        if now - self._pilot_missing_since >= PILOT_GRACE_S:
            raise GuidedError("the pilot's dashboard that started the session has closed")

    async def _command(self, c: cmd.Command) -> dict:
        while True:  # while the pilot's dashboard reconnects, wait (at most the grace time)
            self._check_pilot()
            if self.who.get("via") != "websocket" or self.who["client_id"] in self.station.ws_clients:
                break
            await asyncio.sleep(0.2)
        _, state = await self.station.command(c, **self.who)
        return state

    async def _set_axis_gains(self, g: AxisGains) -> None:
        await self._command(cmd.SetGains(**{self.cfg.axis: g}))

    async def _setpoint(self, v: float) -> float:
        """Command the set-point; returns the vehicle time from which it applies."""
        kw = {"depth_m": v} if self.cfg.axis == "depth" else {"yaw_deg": v}
        state = await self._command(cmd.SetSetpoint(**kw))
        self._target = v
        return state["t"]

    async def _watch(self, t_from: float, duration: float, *, safety: bool):
        """Samples from vehicle time ``t_from`` for ``duration``; stops early, with the reason,
        when the vehicle leaves the safe envelope (depth limit, error too large) or the loop is
        no longer closed on this axis."""
        pos_f, _, err_f = AXIS_FIELDS[self.cfg.axis]
        mode = AXIS_MODE[self.cfg.axis]
        max_depth = self.station.status().get("max_depth_m") or math.inf
        ts, es = [], []
        q = self._samples = asyncio.Queue()
        try:
            while True:
                try:
                    # asyncio.timeout, not wait_for: on Python 3.11 a wait_for whose queue get
                    # completes as the task is cancelled swallows the cancellation, and an abort
                    # would wait for the whole experiment (telemetry comes every tick)
                    async with asyncio.timeout(5.0):
                        tel = await q.get()
                except TimeoutError:
                    raise GuidedError("no telemetry for 5 s: the experiment stopped") from None
                self._check_pilot()
                if tel.t < t_from:
                    continue
                if not tel.armed or not getattr(tel, mode):
                    raise GuidedError(f"the {self.cfg.axis} loop was opened (disarmed or {mode} off): stopped")
                ts.append(tel.t - t_from)
                es.append(getattr(tel, err_f))
                self.live = {"t": ts[-1], "duration_s": duration, "error": es[-1], "value": getattr(tel, pos_f)}
                if safety:
                    if self.cfg.axis == "depth" and tel.depth_m > max_depth - self.cfg.step:
                        return ts, es, f"unsafe: depth {tel.depth_m:.3f} m within a step of the limit {max_depth:g} m"
                    if abs(es[-1]) > 4.0 * self.cfg.step:
                        return ts, es, f"unsafe: error {es[-1]:.3g} beyond four steps ({4 * self.cfg.step:g})"
                if ts[-1] >= duration:
                    return ts, es, "ok"
        finally:
            self._samples = None

    # --- the pilot's actions ----------------------------------------------------------------
    def _busy(self) -> None:
        if self._task is not None and not self._task.done():
            raise Conflict(f"the session is {self.state}: wait for the step to end (or abort)")

    def _ended(self, action: str) -> None:
        if self.state in ("finished", "aborted", "failed"):
            raise Conflict(f"{action}: the session has {self.state}; start a new one")

    async def start(self) -> None:
        """Hold the safe set-point with the gains in force (the loop must be closed already)."""
        self.state = "settling"
        self._task = asyncio.create_task(self._run(self._settle()), name="guided-settle")
        self._watchdog = asyncio.create_task(self._pilot_watchdog(), name="guided-pilot")

    async def _pilot_watchdog(self) -> None:
        """Between experiments too: a session whose pilot has gone stops and puts back the last
        safe gains (the last step's may be the ones that oscillate)."""
        while self.state in ACTIVE:
            await asyncio.sleep(1.0)
            try:
                self._check_pilot()
            except GuidedError as exc:
                if self._task is not None and not self._task.done():
                    self._task.cancel()
                    with contextlib.suppress(asyncio.CancelledError, Exception):
                        await self._task
                if self.state in ACTIVE:
                    await self._run(self._fail(exc))
                return

    async def _fail(self, exc: Exception) -> None:
        raise exc

    async def _settle(self) -> None:
        t0 = await self._setpoint(self.cfg.setpoint)
        await self._watch(t0, self.cfg.settle_s, safety=False)
        self.state = "ready"
        self.message = "holding the set-point: accept the proposal to run the first experiment"

    def accept(self, value=None) -> None:
        self._ended("accept")
        self._busy()
        p = propose(self.cfg, self.steps)
        if value is not None:
            p = with_value(p, value)
        if p.phase == "done":
            self.state = "finishing"
            self._task = asyncio.create_task(self._run(self._finish(p.gains, "finished: the proposed gains kept")))
            return
        self.state = "running"
        self._task = asyncio.create_task(self._run(self._experiment(p)), name="guided-step")

    async def _experiment(self, p: Proposal) -> None:
        cfg = self.cfg
        self.message = f"experiment {len(self.steps) + 1}: {p.field} = {p.value:g}"
        self.publish()
        await self._set_axis_gains(p.gains)
        # alternate between the set-point and one step below it (deeper, or to the right)
        target = cfg.setpoint + cfg.step if self._target == cfg.setpoint else cfg.setpoint
        t0 = await self._setpoint(target)
        ts, es, outcome = await self._watch(t0, cfg.observe_s, safety=True)
        osc = detect_oscillation(ts, es, threshold=cfg.threshold)
        e_si = np.asarray(es) if cfg.axis == "depth" else np.radians(es)
        step = Step(len(self.steps) + 1, p.phase, p.field, p.value, p.gains, target, osc,
                    metrics.istse(ts, e_si) if len(ts) > 1 else math.nan, outcome, t0, t0 + (ts[-1] if ts else 0.0))
        if not step.safe:  # back to the last gains flown safely, at the set-point
            await self._set_axis_gains(self._gains_after(self.steps))
            await self._setpoint(cfg.setpoint)
        self.steps.append(step)
        self._record(step)
        self.state = "ready"
        self.message = (f"step {step.index}: {step.outcome}; amplitude {osc.amplitude:.3g}, "
                        f"period {osc.period_s if osc.period_s is None else round(osc.period_s, 2)} s, "
                        f"{'sustained oscillation' if osc.sustained else 'no sustained oscillation'}")

    def _gains_after(self, steps: list[Step]) -> AxisGains:
        """The gains in force after ``steps`` (the last safe one's, else those before)."""
        safe = [s for s in steps if s.safe]
        return safe[-1].gains if safe else AxisGains.from_json(self.before[self.cfg.axis])

    def undo(self) -> None:
        self._ended("undo")
        self._busy()
        if not self.steps:
            raise RangeError("action", "undo", "a step to undo", "no step to undo")
        self.steps.pop()
        g = self._gains_after(self.steps)
        self.state = "running"
        self._task = asyncio.create_task(self._run(self._undo(g)), name="guided-undo")

    async def _undo(self, g: AxisGains) -> None:
        await self._set_axis_gains(g)
        await self._setpoint(self.cfg.setpoint)
        self.station.record_event("guided_tuning", f"{self.cfg.axis}: step {len(self.steps) + 1} undone; "
                                  f"gains back to {json.dumps(g.to_json())}")
        self.state = "ready"
        self.message = f"step {len(self.steps) + 1} undone"

    async def abort(self, *, back_to_setpoint: bool = True) -> None:
        """Stop any experiment and restore the gains in force before the session (and, with
        ``back_to_setpoint``, its safe set-point: not when whoever stopped it has set their own)."""
        self._ended("abort")
        if self._task is not None and not self._task.done():
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._task
        g = AxisGains.from_json(self.before[self.cfg.axis])
        try:
            await self._set_axis_gains(g)
            if back_to_setpoint:
                await self._setpoint(self.cfg.setpoint)
            self.message = "aborted: the gains in force before the session are restored"
        except Exception as exc:  # noqa: BLE001 - told to the pilot
            self.message = f"aborted, but the gains could not be restored: {exc}"
        self.state = "aborted"
        self.station.record_event("guided_tuning",
                                  f"{self.cfg.axis}: aborted; gains restored to {json.dumps(g.to_json())}")
        self.publish()

    def finish(self) -> None:
        """End, keeping the gains in force now."""
        self._ended("finish")
        self._busy()
        self.state = "finishing"
        self._task = asyncio.create_task(self._run(self._finish(self._gains_after(self.steps), "finished")))

    async def _finish(self, g: AxisGains, why: str) -> None:
        await self._set_axis_gains(g)
        await self._setpoint(self.cfg.setpoint)
        self.state = "finished"
        self.final = g
        self.message = f"{why}: {self.cfg.axis} gains {json.dumps(g.to_json())}"
        self.station.record_event("guided_tuning", f"{self.cfg.axis}: {self.message}")

    async def _run(self, coro) -> None:
        try:
            await coro
        except asyncio.CancelledError:
            raise
        except Exception as exc:  # noqa: BLE001 - the session stops and says why
            log.warning("guided tuning stopped: %r", exc)
            msg = f"stopped: {exc}"
            if not isinstance(exc, LeaseConflict):  # nobody else has taken over: no gains left
                msg += await self._restore_safe()  # an experiment's may oscillate
            self.state, self.message = "failed", msg  # once the gains are back
            self.station.record_event("guided_tuning", f"{self.cfg.axis}: {self.message}", "warning")
        finally:
            self.live = None
            self.publish()

    async def _restore_safe(self) -> str:
        """After a failure: the gains in force before the session (the session's own are
        experiments), as the station's own command (like a failsafe's: the pilot who started
        the session may be gone)."""
        g = AxisGains.from_json(self.before[self.cfg.axis])
        try:
            await self.station.command(cmd.SetGains(**{self.cfg.axis: g}))
            return f"; {self.cfg.axis} gains back to those in force before the session"
        except Exception as exc:  # noqa: BLE001 - told to the pilot
            return f"; the gains could not be restored: {exc}"

    def _record(self, s: Step) -> None:
        o = s.oscillation
        self.station.record_event(
            "guided_tuning",
            f"{self.cfg.axis} step {s.index} ({s.phase}): {s.field} = {s.value:g} -> {s.outcome}; amplitude "
            f"{o.amplitude:.4g}, period {o.period_s}, decay/cycle {o.decay_per_cycle}, sustained {o.sustained}, "
            f"died down {o.died_down}, ISTSE {s.istse:.4g}; gains {json.dumps(s.gains.to_json())}")


def setpoint_now(station, axis: str) -> float:
    sp = station.setpoint()
    return float(sp["depth_m"] if axis == "depth" else sp["yaw_deg"])



async def start_session(station, axis: str, who: dict, *, setpoint: float | None = None, **given) -> GuidedSession:
    """Start a session on ``axis`` as ``who`` (the caller identity its commands go out as): the
    vehicle armed with the axis's auto mode on, no trajectory and no other session running.
    Used by ``POST /api/v1/tuning/guided`` and by a mission's ``guided_tuning`` step. Raises
    Conflict (409), RangeError (422) or LeaseConflict before anything changes."""
    s = getattr(station, "guided", None)
    if s is not None and s.state in ACTIVE:
        raise Conflict(f"a guided session on {s.cfg.axis} is running: finish or abort it first")
    state = station.state()
    mode = AXIS_MODE.get(axis)
    if mode is None:
        raise RangeError("axis", axis, ", ".join(AXES), f"axis = {axis!r}: allowed: {', '.join(AXES)}")
    if not state["armed"] or not state["modes"][mode]:
        raise Conflict(f"arm the vehicle and engage {mode} before guided tuning of {axis}")
    if state["trajectory"]["active"]:
        raise Conflict("a trajectory is running: cancel it first")
    sp = setpoint if setpoint is not None else round(setpoint_now(station, axis), 3)
    cfg = GuidedConfig.defaults(axis, sp, **given)
    cfg.check(station.status().get("max_depth_m"))
    station.gate(cmd.SetGains(), client_id=who.get("client_id"), name=who.get("name"),
                 via=who.get("via", "rest"))  # the lease, before anything starts
    session = GuidedSession(station, cfg, who, before=state["gains"])
    station.guided = session
    station.record_event("guided_tuning", f"{axis}: guided Case 2 tuning started around "
                         f"{sp:g} with gains {state['gains'][axis]}")
    await session.start()
    return session
