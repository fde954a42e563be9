"""The mission runner: flies a validated mission as an asyncio task of the station's server.

Why in the server: a mission that lives in a script dies with the script, leaving the vehicle
half-way through a manoeuvre. Here the mission is a task of the station, so it goes on when the
script or the browser that uploaded it goes away. It never touches the controller itself: every
action is one of the station's commands (:mod:`gcs.flight.commands`) handed to
:meth:`gcs.server.station.Station.command` with source ``mission``, applied by the control loop at the
start of its next tick like a pilot's, and recorded in the dive's ``/commands``. The runner's own
clock is vehicle time, read from the telemetry it receives on the bus, so holds, timeouts and
settling run at the simulator's pace under ``--time-scale`` and the loop is never waited on.

One task at a time owns the commands: pause, resume and abort only leave a request that the
task carries out at its next tick (and the handler waits for it), so a pause can never land
between two commands of a step.

Pre-emption. The mission stops at once, and says why in an event, when a pilot takes over
(non-neutral manual input; a pilot's own set-point, trajectory or mode change, which then
stands), when a failsafe acts (any command with source ``failsafe``, or a critical event such
as a lost link), or on a disarm, or when telemetry shows the vehicle disarmed or an auto mode
the mission engaged dropped. Manual input ends with a hold of the present depth and heading,
as an abort does; the others leave what the pilot, the failsafe or the disarm did in place.

Procedures. An ``identify`` step flies the identification manoeuvre as a command like any
other; a ``guided_tuning`` step runs a :class:`gcs.tuning.guided.GuidedSession` whose commands go
out as the mission's, accepting each proposal once the previous experiment has ended. A pause
requested during an experiment waits for its end (the hold would spoil it); an abort, a timeout
or a pre-emption stops the session, which puts back the gains in force before it.

While a mission flies it counts as the pilot for the no-pilot failsafe
(:meth:`gcs.server.station.Station.pilot_connected`): it is somebody in charge. When it ends, that
failsafe watches again.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import math
import time
from collections import deque

from gcs.flight import commands as cmd
from gcs.mission import spec
from gcs.mission.settle import Settle
from gcs.shared import bus
from gcs.shared.errors import Conflict
from sim.errors import RangeError

log = logging.getLogger(__name__)

RUNNING, PAUSED = "running", "paused"
#: How a mission can end.
OUTCOMES = ("completed", "aborted", "preempted", "timed_out", "failed")
#: Commands by which a pilot takes the references over (the mission then stops and they stand).
PILOT_TAKEOVER = {"set_setpoint", "set_trajectory", "cancel_trajectory", "set_modes", "hold", "surface", "arm"}
#: How long a pause, resume or abort request waits for the task to carry it out.
REQUEST_TIMEOUT_S = 5.0
HISTORY = 20

_ids = itertools.count(1)
#: Who a guided-tuning step's commands are from (no lease: the mission is in charge).
MISSION_IDENTITY = {"client_id": None, "name": "mission", "via": "mission", "source": "mission"}


class GuidedStepFailed(Exception):
    """The guided-tuning session of a step stopped on its own (its message says why)."""


class _Stop(Exception):
    """Why the mission ends; ``t``: the vehicle time it was decided (before any action)."""

    def __init__(self, outcome: str, reason: str, action: str | None, t: float | None = None):
        super().__init__(reason)
        self.outcome, self.reason, self.action, self.t = outcome, reason, action, t


def action_command(action: str) -> cmd.Command:
    """A timeout's or the finish's action as the station's command."""
    return {"hold": cmd.Hold(depth=True, heading=True), "surface": cmd.Surface(), "disarm": cmd.Disarm()}[action]


class MissionRun:
    """One mission being flown (or flown): its state, as ``GET /api/v1/missions/{id}`` shows it."""

    def __init__(self, mission: spec.Mission, started_by: str):
        self.id = f"m{next(_ids)}-{int(time.time())}"
        self.mission = mission
        self.started_by = started_by
        self.state = RUNNING
        self.outcome: str | None = None
        self.reason: str | None = None
        self.index = -1
        self.started_t: float | None = None
        self.ended_t: float | None = None
        self.started_wall = time.time()
        self.step_elapsed_s = 0.0
        self.steps = [{"index": i, "type": s.type, "label": spec.describe_step(s), "state": "pending",
                       "started_t": None, "ended_t": None} for i, s in enumerate(mission.steps)]
        self.settle: Settle | None = None
        #: vehicle time of the last tick the step's clock counted
        self.last_t = 0.0

    @property
    def active(self) -> bool:
        return self.outcome is None

    def step_progress(self) -> dict | None:
        if not 0 <= self.index < len(self.mission.steps):
            return None
        step = self.mission.steps[self.index]
        length = spec.step_duration(step)
        out = {"index": self.index, "type": step.type, "label": spec.describe_step(step),
               "elapsed_s": self.step_elapsed_s, "duration_s": length, "progress": None,
               "remaining_s": None, "timeout_s": step.timeout_s,
               "timeout_left_s": None if step.timeout_s is None else max(0.0, step.timeout_s - self.step_elapsed_s)}
        if length:
            out["progress"] = min(1.0, self.step_elapsed_s / length)
            out["remaining_s"] = max(0.0, length - self.step_elapsed_s)
        elif length == 0.0:
            out["progress"] = 1.0 if self.steps[self.index]["state"] == "done" else 0.0
            out["remaining_s"] = 0.0
        elif self.settle is not None and self.settle.for_s > 0:  # wait_settled: how long it has held
            held = self.settle.held_s(self.last_t)
            out["settled_s"] = held
            out["progress"] = min(1.0, held / self.settle.for_s)
        return out

    def to_json(self) -> dict:
        done = sum(1 for s in self.steps if s["state"] == "done")
        known = [spec.step_duration(s) for s in self.mission.steps]
        left = None
        if self.active and all(k is not None for k in known[max(self.index, 0):]):
            left = sum(known[max(self.index, 0):]) - (self.step_elapsed_s if self.index >= 0 else 0.0)
        return {
            "id": self.id, "name": self.mission.name, "description": self.mission.description,
            "state": self.state if self.active else self.outcome, "active": self.active,
            "outcome": self.outcome, "reason": self.reason, "started_by": self.started_by,
            "started_t": self.started_t, "ended_t": self.ended_t, "started_wall": self.started_wall,
            "step_index": self.index, "step": self.step_progress(),
            "steps_done": done, "steps_total": len(self.steps),
            "progress": done / len(self.steps),
            "time_left_s": None if left is None else max(0.0, left),
            "steps": self.steps, "mission": self.mission.model_dump(mode="json"),
        }

    def brief(self) -> dict:
        return {"id": self.id, "name": self.mission.name, "state": self.state if self.active else self.outcome,
                "step_index": self.index, "steps_total": len(self.steps), "reason": self.reason}


class MissionRunner:
    """The station's missions: at most one flying; the last few kept for ``GET``."""

    def __init__(self, station):
        self.station = station
        self.current: MissionRun | None = None
        self.history: list[MissionRun] = []
        self._task: asyncio.Task | None = None
        self._tick = asyncio.Event()
        self._tel = None
        self._stop: _Stop | None = None
        self._request: tuple[str, asyncio.Future] | None = None
        self._watch_after_t = math.inf
        #: the ticks the task has not looked at yet (it may wake once for several)
        self._samples: deque = deque(maxlen=10_000)
        station.bus.subscribe(bus.TELEMETRY, self._on_tick)
        station.bus.subscribe(bus.COMMAND, self._on_command)
        station.bus.subscribe(bus.EVENT, self._on_event)

    @property
    def flying(self) -> bool:
        return self.current is not None and self.current.active

    def get(self, mid: str) -> MissionRun | None:
        if mid == "current":
            return self.current
        return next((r for r in self.history if r.id == mid), None)

    # --- start and requests ------------------------------------------------------------------
    def start(self, mission: spec.Mission, started_by: str) -> MissionRun:
        run = MissionRun(mission, started_by)
        self.current = run
        self.history.insert(0, run)
        del self.history[HISTORY:]
        self._stop = None
        self._request = None
        self._watch_after_t = math.inf
        self._tick = asyncio.Event()
        self._task = asyncio.create_task(self._fly(run), name=f"mission-{run.id}")
        return run

    async def request(self, what: str) -> MissionRun:
        """pause, resume or abort the mission flying, carried out by its task; returns it after."""
        run = self.current
        if run is None or not run.active:
            raise RangeError("mission", None, "a mission flying", "no mission is flying")
        if what == "pause" and run.state != RUNNING or what == "resume" and run.state != PAUSED:
            raise RangeError("action", what, "pause while running, resume while paused",
                             f"cannot {what} a mission that is {run.state}")
        fut = asyncio.get_running_loop().create_future()
        self._request = (what, fut)
        self._tick.set()
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(asyncio.shield(fut), REQUEST_TIMEOUT_S)
        if what == "abort" and self._task is not None:
            with contextlib.suppress(TimeoutError, asyncio.CancelledError):
                await asyncio.wait_for(asyncio.shield(self._task), REQUEST_TIMEOUT_S)
        return run

    async def stop(self) -> None:
        """The station is stopping: end the mission (the station's own shutdown disarms)."""
        if self._task is not None and not self._task.done():
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._task

    # --- what the bus tells ------------------------------------------------------------------
    def _preempt(self, reason: str, action: str | None = None) -> None:
        if self.flying and self._stop is None:
            self._stop = _Stop("preempted", reason, action, self._now())
            self._tick.set()

    def _on_tick(self, tel) -> None:
        if not self.flying:
            return
        self._tel = tel
        self._samples.append(tel)
        if tel.t > self._watch_after_t:
            if not tel.armed:
                self._preempt("the vehicle is disarmed")
            elif not (tel.auto_depth and tel.auto_heading):
                off = [m for m, on in (("auto-depth", tel.auto_depth), ("auto-heading", tel.auto_heading)) if not on]
                self._preempt(f"{' and '.join(off)} disengaged")
        self._tick.set()

    def _on_command(self, c: bus.AcceptedCommand) -> None:
        if not self.flying or c.source == "mission":
            return
        if c.source == "failsafe":
            self._preempt(f"failsafe: {c.name}")
        elif c.name == "disarm":
            self._preempt(f"disarmed ({c.source})")
        elif c.name == "set_pilot_input":
            if any(c.args.get(k) for k in ("surge", "sway", "heave", "yaw")):
                self._preempt("pilot manual input", "hold")
        elif c.name in PILOT_TAKEOVER and c.source in ("api", "websocket"):
            self._preempt(f"a pilot's {c.name}")

    def _on_event(self, e: bus.Event) -> None:
        if e.severity == "critical" and not e.code.startswith("mission"):
            self._preempt(f"{e.code}: {e.message}")

    # --- the task ----------------------------------------------------------------------------
    def _now(self) -> float:
        tel = self._tel or self.station.last_telemetry
        return tel.t if tel is not None else 0.0

    def _record(self, run: MissionRun, event: str, message: str, severity: str = "info", t: float | None = None,
                **extra) -> None:
        step = run.mission.steps[run.index] if 0 <= run.index < len(run.mission.steps) else None
        msg = {"t": self._now() if t is None else t, "mission_id": run.id, "name": run.mission.name, "event": event,
               "step": run.index if step is not None else None, "step_type": step.type if step else None,
               "state": run.state if run.active else run.outcome, "message": message, **extra}
        self.station.bus.publish(bus.MISSION, msg)
        if event in ("started", "paused", "resumed") or event in OUTCOMES:
            self.station.record_event(f"mission_{event}", f"mission {run.mission.name!r}: {message}", severity)

    async def _command(self, c: cmd.Command) -> dict:
        _, state = await self.station.command(c, via="mission", source="mission")
        self._applied_t = state.get("t", self._now())
        return state

    _applied_t = 0.0

    def _check(self) -> None:
        if self._stop is not None:
            raise self._stop

    async def _next_tick(self):
        self._tick.clear()
        await self._tick.wait()
        self._check()
        return self._tel

    async def _fly(self, run: MissionRun) -> None:
        self.station.presence_changed()
        try:
            state = self.station.state()
            if not state.get("armed"):
                if not run.mission.arm:
                    raise _Stop("failed", "the vehicle is disarmed and the mission does not arm it", None)
                await self._command(cmd.Arm())
            answer = await self._command(cmd.SetModes(auto_depth=True, auto_heading=True))
            self._watch_after_t = answer.get("t", 0.0)
            run.started_t = self._now()
            self._record(run, "started", f"started by {run.started_by}",
                         mission=run.mission.model_dump(mode="json"))
            for i, step in enumerate(run.mission.steps):
                await self._step(run, i, step)
            # the end is recorded before its action, which may be a disarm that ends the dive
            self._end(run, "completed", f"all {len(run.steps)} steps done; finish: {run.mission.finish}")
            if run.mission.finish != "hold":
                await self._try(action_command(run.mission.finish))
        except _Stop as s:
            self._end(run, s.outcome, s.reason + (f"; {s.action}" if s.action else ""),
                      "warning" if s.outcome != "aborted" else "info", t=s.t)
            if s.action is not None:
                await self._try(action_command(s.action))
        except Exception as exc:  # a refused command (RangeError, Conflict, Unavailable): hold where we are
            log.warning("mission %s failed: %r", run.id, exc)
            await self._try(cmd.Hold(depth=True, heading=True))
            self._end(run, "failed", f"{type(exc).__name__}: {exc}; hold", "warning")
        except asyncio.CancelledError:
            self._end(run, "aborted", "the station stopped")
            raise
        finally:
            self._answer_request()
            self.station.presence_changed()

    async def _try(self, c: cmd.Command) -> None:
        try:
            await self._command(c)
        except Exception as exc:
            log.warning("mission: %s refused: %r", c.name, exc)

    def _end(self, run: MissionRun, outcome: str, reason: str, severity: str = "info",
             t: float | None = None) -> None:
        t = self._now() if t is None else t
        if run.index >= 0 and run.steps[run.index]["state"] in ("running", "paused"):
            run.steps[run.index]["state"] = {"completed": "done", "timed_out": "timed_out"}.get(outcome, "stopped")
        if run.index >= 0 and run.steps[run.index]["ended_t"] is None:
            run.steps[run.index]["ended_t"] = t
        run.outcome, run.reason, run.ended_t = outcome, reason, t
        self._record(run, outcome, reason, severity, t=t)

    def _answer_request(self) -> None:
        if self._request is not None:
            _, fut = self._request
            self._request = None
            if not fut.done():
                fut.set_result(None)

    async def _handle_request(self, run: MissionRun, i: int, step) -> str | None:
        """Carry out a pending pause/resume/abort; which one was done."""
        if self._request is None:
            return None
        what, _ = self._request
        done = None
        if what == "abort":
            self._stop = _Stop("aborted", "aborted by a pilot", "hold", self._now())
            raise self._stop
        if what == "pause" and run.state == RUNNING:
            await self._command(cmd.Hold(depth=True, heading=True))
            run.state, done = PAUSED, "pause"
            run.steps[i]["state"] = "paused"
            self._record(run, "paused", f"paused at step {i + 1} ({step.type}); holding depth and heading",
                         t=self._applied_t)
        elif what == "resume" and run.state == PAUSED:
            run.state, done = RUNNING, "resume"
            run.steps[i]["state"] = "running"
        self._answer_request()
        return done

    async def _step(self, run: MissionRun, i: int, step) -> None:
        if isinstance(step, spec.GuidedTuningStep):
            await self._guided_step(run, i, step)
        else:
            await self._timed_step(run, i, step)

    def _begin(self, run: MissionRun, i: int, step, start_t: float) -> None:
        run.last_t = start_t
        run.steps[i].update(state="running", started_t=start_t)
        self._record(run, "step_started", spec.describe_step(step), t=start_t, args=step.model_dump(mode="json"))

    def _done(self, run: MissionRun, i: int, step, done_t: float, **extra) -> None:
        run.steps[i].update(state="done", ended_t=done_t)
        self._record(run, "step_done", spec.describe_step(step), t=done_t, **extra)

    def _timeout(self, run: MissionRun, i: int, step, t: float) -> None:
        if step.timeout_s is not None and run.step_elapsed_s > step.timeout_s:
            run.steps[i]["state"] = "timed_out"
            raise _Stop("timed_out", f"step {i + 1} ({step.type}) did not finish within "
                                     f"{step.timeout_s:g} s", step.on_timeout, t)

    async def _timed_step(self, run: MissionRun, i: int, step) -> None:
        """Fly one step. Its clock is vehicle time from the tick its command was applied, less
        the time it was paused (from the tick the pause's hold was applied to the resume's)."""
        self._check()
        run.index = i
        run.step_elapsed_s = 0.0
        run.settle = None
        self._applied_t = self._now()
        await self._issue(run, step, 0.0)
        start_t = floor_t = self._applied_t
        paused_total, pause_t = 0.0, None
        self._begin(run, i, step, start_t)
        length = spec.step_duration(step)
        done_t = start_t if length == 0.0 else None
        while done_t is None:
            self._check()
            while self._samples and done_t is None:  # every tick since the last look, in order
                tel = self._samples.popleft()
                if tel.t <= floor_t or pause_t is not None and tel.t > pause_t:
                    continue  # before the step (or the resume) took effect, or while paused
                run.step_elapsed_s = tel.t - start_t - paused_total
                run.last_t = tel.t
                if run.settle is not None and run.settle.feed(tel.t, tel.depth_err_m, tel.yaw_err_deg):
                    done_t = tel.t
                elif length is not None and run.step_elapsed_s >= length - 1e-9:
                    done_t = tel.t
                else:
                    self._timeout(run, i, step, tel.t)
            if done_t is not None:
                break
            done = await self._handle_request(run, i, step)
            if done == "pause":
                pause_t = self._applied_t
                run.step_elapsed_s = pause_t - start_t - paused_total
            elif done == "resume":
                self._applied_t = self._now()
                if isinstance(step, spec.IdentifyStep) and step.wait:  # flown again from its start
                    await self._issue(run, step, 0.0)
                    start_t, paused_total = self._applied_t, 0.0
                    run.step_elapsed_s = 0.0
                else:
                    await self._issue(run, step, run.step_elapsed_s)
                    paused_total += self._applied_t - pause_t
                floor_t, pause_t = self._applied_t, None
                if run.settle is not None:
                    run.settle.reset()
                self._record(run, "resumed", f"resumed at step {i + 1} ({step.type})", t=floor_t)
            if self._request is None and not self._samples:
                await self._next_tick()
        self._done(run, i, step, done_t)

    async def _guided_step(self, run: MissionRun, i: int, step: spec.GuidedTuningStep) -> None:
        """The Case 2 assistant driven to its end: each proposal accepted once the session is
        ready, pause/resume between experiments, an abort at once. Its clock is vehicle time from
        the start less the pauses."""
        from gcs.control.gains import AxisGains
        from gcs.tuning import guided as gd

        self._check()
        run.index, run.step_elapsed_s, run.settle = i, 0.0, None
        start_t = self._now()
        given = step.model_dump(include=set(spec.GuidedIn.model_fields) - {"axis"}, exclude_none=True)
        session = await gd.start_session(self.station, step.axis, MISSION_IDENTITY, **given)
        self._begin(run, i, step, start_t)
        paused_total, pause_t = 0.0, None
        try:
            while True:
                self._check()
                t = self._now()
                if pause_t is None:
                    run.step_elapsed_s, run.last_t = t - start_t - paused_total, t
                self._timeout(run, i, step, t)
                if session.state == "finished":
                    break
                if session.state not in gd.ACTIVE:
                    raise GuidedStepFailed(f"guided tuning of {step.axis} {session.state}: {session.message}")
                ready = session.state == "ready"
                if self._request is not None and (ready or self._request[0] == "abort"):
                    done = await self._handle_request(run, i, step)
                    if done == "pause":
                        pause_t = self._applied_t
                    elif done == "resume":
                        paused_total += self._now() - pause_t
                        pause_t = None
                        self._record(run, "resumed", f"resumed at step {i + 1} ({step.type})")
                    continue
                if ready and run.state == RUNNING:
                    with contextlib.suppress(Conflict):  # the dashboard acted first: next tick
                        if len(session.steps) >= step.max_experiments:
                            session.finish()
                        else:
                            session.accept()
                await self._next_tick()
        finally:
            if session.state in gd.ACTIVE:  # stopped from outside: the gains before the session,
                await session.abort(back_to_setpoint=False)  # the references left to the stop's action
        axis_gains = session.final
        if not step.keep:
            axis_gains = AxisGains.from_json(session.before[step.axis])
            await self._command(cmd.SetGains(**{step.axis: axis_gains}))
        self._done(run, i, step, self._now(), result={
            "axis": step.axis, "experiments": len(session.steps), "kept": step.keep,
            "gains": axis_gains.to_json(), "tuned": session.final.to_json(),
            "istse": [s.istse for s in session.steps]})

    async def _issue(self, run: MissionRun, step, elapsed_s: float) -> None:
        """The step's commands, from ``elapsed_s`` into it (0 at the start, more on resume)."""
        if isinstance(step, spec.GotoStep):
            if step.duration_s is None:
                if elapsed_s == 0.0:
                    await self._command(cmd.SetSetpoint(depth_m=step.depth_m, yaw_deg=step.yaw_deg))
                return
            rows = spec.goto_rows(step)
            await self._trajectory(rows, elapsed_s)
        elif isinstance(step, spec.TrajectoryStep):
            rows = {k: v for k, v in (("depth_m", step.depth_m), ("yaw_deg", step.yaw_deg)) if v}
            await self._trajectory(rows, elapsed_s)
        elif isinstance(step, spec.WaitSettledStep):
            run.settle = Settle(step.depth_tol_m, step.yaw_tol_deg, step.for_s)
        elif elapsed_s > 0.0:
            return  # hold: the references stay; gains, presets, disturbances are done
        elif isinstance(step, spec.GainsStep):
            from gcs.control.gains import AxisGains

            await self._command(cmd.SetGains(**{a: AxisGains.from_json(getattr(step, a).model_dump())
                                                for a in ("depth", "yaw") if getattr(step, a) is not None}))
        elif isinstance(step, spec.PresetStep):
            await self._command(cmd.ApplyPreset(preset=step.name))
        elif isinstance(step, spec.DisturbanceStep):
            await self._command(cmd.SetDisturbance(buoyancy_n=step.buoyancy_n,
                                                   damping_scale=dict(step.damping_scale),
                                                   current_mps=tuple(step.current_mps)))
        elif isinstance(step, spec.IdentifyStep):
            await self._command(cmd.StartIdentification(
                axes=tuple(step.axes), depth_m=step.depth_m, yaw_deg=step.yaw_deg,
                depth_amplitude_m=step.depth_amplitude_m, yaw_amplitude_deg=step.yaw_amplitude_deg,
                duration_s=step.duration_s, seed=step.seed))
        elif isinstance(step, spec.IdentifyStopStep):
            await self._command(cmd.CancelTrajectory())

    async def _trajectory(self, rows: dict, elapsed_s: float) -> None:
        """The rows from ``elapsed_s`` on, re-timed to start now (a resumed move restarts from
        the held reference towards the next waypoint, in the time that was left to reach it)."""
        if elapsed_s > 0.0:
            rows = {k: [[t - elapsed_s, v] for t, v in pts if t > elapsed_s] for k, pts in rows.items()}
            rows = {k: v for k, v in rows.items() if v}
            if not rows:
                return
        await self._command(cmd.SetTrajectory(**rows))
