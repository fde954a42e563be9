"""The guided Case 2 assistant's session: the procedure flown on the live vehicle, step by step.

Each step of the paper's Case 2 procedure (:mod:`gcs.tuning.guided_procedure`) is one experiment
around a safe set-point: the proposed gains are applied to one axis, the set-point steps by a
small amount, and the error is watched for a fixed (vehicle) time, then read by
:func:`gcs.tuning.oscillation.detect_oscillation`. :class:`GuidedSession` runs the experiments in
the station server as an asyncio task, driven by the pilot's accept/undo/abort/finish, issuing
every change as a command through :meth:`gcs.server.station.Station.command` (the control loop
applies it), never on the loop's thread; :func:`start_session` checks the vehicle and starts one.

It is its own module because it is the part with a clock and a vehicle: telemetry, the
control lease, the pilot's dashboard, the safe envelope and putting the gains back when
anything goes wrong. The procedure and the detection it relies on are pure and live apart; the
names of both are importable from here as well, where the station's API, the missions and the
tests have always found them.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from gcs.control import metrics
from gcs.control.gains import AxisGains
from gcs.flight import commands as cmd
from gcs.server.auth import LeaseConflict
from gcs.shared.errors import Conflict
from gcs.tuning.guided_procedure import (
    AXES,
    B_D_OFF,
    PHASE_FIELD,
    PHASES,
    GuidedConfig,
    Proposal,
    Step,
    best_mu_step,
    phase_gains,
    propose,
    with_value,
)
from gcs.tuning.oscillation import Oscillation, detect_oscillation
from sim.errors import RangeError

log = logging.getLogger(__name__)

#: The telemetry fields of an axis: measured value, its reference and the error (m or deg).
AXIS_FIELDS = {"depth": ("depth_m", "depth_ref_m", "depth_err_m"), "yaw": ("yaw_deg", "yaw_ref_deg", "yaw_err_deg")}
#: The mode that must be engaged for the axis's loop to be closed.
AXIS_MODE = {"depth": "auto_depth", "yaw": "auto_heading"}
#: How long (wall seconds) the session waits for its pilot's dashboard to come back.
PILOT_GRACE_S = 10.0
#: The states of a session that has not ended.
ACTIVE = ("settling", "ready", "running", "finishing")

__all__ = [
    # the session (this module)
    "ACTIVE", "AXIS_FIELDS", "AXIS_MODE", "PILOT_GRACE_S", "GuidedError", "GuidedSession", "setpoint_now",
    "start_session",
    # the procedure (gcs.tuning.guided_procedure)
    "AXES", "B_D_OFF", "PHASES", "PHASE_FIELD", "GuidedConfig", "Proposal", "Step", "best_mu_step", "phase_gains",
    "propose", "with_value",
    # the detection (gcs.tuning.oscillation)
    "Oscillation", "detect_oscillation",
]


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
