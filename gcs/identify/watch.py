"""What the identification manoeuvre is doing, as the station saw it: flying, or how it ended.

The manoeuvre is a trajectory (:mod:`gcs.identify.manoeuvre`) and the flight keeps no flag for
it: once started, only what happens next says whether it still flies. The station's server
follows it from what the bus carries, in the order the control loop produced it:

* the ``start_identification`` command (its vehicle time is the trajectory's start, its
  arguments the duration and the axes) starts one;
* each telemetry sample: one at or past the start plus the duration ends it as ``completed``;
  one that is not armed ends it as ``disarmed`` (a pilot's disarm, a failsafe's, the vehicle's
  own: whatever disarmed it, the thrusters stopped);
* a command that takes the references or an axis away from it ends it as ``aborted``, naming
  the command and who sent it (a set-point, another trajectory, a cancel, a hold or
  ``identify_stop``, a re-hold after a sensor gap, the surfacing failsafe, an auto mode of one of
  its axes turned off, another manoeuvre);
* the control process lost ends it as ``lost``.

Its end is told once, to ``on_end`` (the station makes it the event ``identification_ended``,
in the event log and in the dive), and :meth:`ManoeuvreWatch.view` is what
``GET /api/v1/identification`` answers, so every dashboard shows the station's account, not
what one page remembers having asked for.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: commands that take the references away from the manoeuvre
REPLACING = frozenset({"set_setpoint", "set_trajectory", "cancel_trajectory", "hold", "rehold", "surface",
                       "start_identification"})
#: commands that stop the thrusters (the next sample says so too; the command says who)
DISARMING = frozenset({"disarm", "vehicle_disarmed"})
#: the auto mode each axis of the manoeuvre flies on
AXIS_MODES = {"heave": "auto_depth", "yaw": "auto_heading"}


@dataclass
class Run:
    """One manoeuvre: started at vehicle time ``t0`` for ``duration_s``, over ``axes``."""

    t0: float
    duration_s: float
    axes: tuple[str, ...]
    source: str
    outcome: str | None = None  # None while it flies; completed | aborted | disarmed | lost
    ended_t: float | None = None
    ended_by: str | None = None

    def elapsed(self, now_t: float) -> float:
        if self.outcome == "completed":
            return self.duration_s  # exactly: t0 + duration - t0 need not be
        end = self.ended_t if self.ended_t is not None else now_t
        return min(max(end - self.t0, 0.0), self.duration_s)


class ManoeuvreWatch:
    def __init__(self, on_end: Callable[[Run, str], None] | None = None):
        self.run: Run | None = None
        self.on_end = on_end
        self.now_t = 0.0

    # --- what the bus carries ------------------------------------------------------------------
    def on_command(self, c: Any) -> None:
        """A command that took effect (:class:`gcs.shared.bus.AcceptedCommand`)."""
        run = self.run
        flying = run is not None and run.outcome is None
        if flying and c.name in DISARMING:
            self._end("disarmed", c.t, f"{c.name} from {c.source}")
        elif flying and (c.name in REPLACING or self._mode_off(c)):
            self._end("aborted", c.t, f"{c.name} from {c.source}")
        if c.name == "start_identification":
            args = c.args or {}
            self.run = Run(t0=float(c.t), duration_s=float(args.get("duration_s", 0.0)),
                           axes=tuple(args.get("axes") or ()), source=c.source)

    def on_tick(self, t: float, armed: bool) -> None:
        """A live telemetry sample's vehicle time and armed state."""
        self.now_t = max(self.now_t, t)
        run = self.run
        if run is None or run.outcome is not None or t < run.t0:
            return
        if t >= run.t0 + run.duration_s:
            self._end("completed", run.t0 + run.duration_s, None)
        elif not armed:
            self._end("disarmed", t, "the vehicle's own state")

    def on_link(self, state: dict) -> None:
        """The control process attached or lost (the bus's ``link_state``)."""
        if not state.get("up", True) and self.run is not None and self.run.outcome is None:
            self._end("lost", self.now_t, f"the control process was lost: {state.get('why')}")

    def _mode_off(self, c: Any) -> bool:
        if c.name != "set_modes" or self.run is None:
            return False
        args = c.args or {}
        return any(args.get(AXIS_MODES.get(a, "")) is False for a in self.run.axes)

    def _end(self, outcome: str, t: float, by: str | None) -> None:
        run = self.run
        assert run is not None
        run.outcome, run.ended_t, run.ended_by = outcome, t, by
        if self.on_end is not None:
            self.on_end(run, message(run))

    # --- what the station answers --------------------------------------------------------------
    def view(self) -> dict[str, Any]:
        """``{"state": "none" | "flying" | "completed" | "aborted" | "disarmed" | "lost", ...}``
        with the last manoeuvre's start, duration, axes, elapsed time and how it ended."""
        run = self.run
        if run is None:
            return {"state": "none", "flying": False}
        return {"state": run.outcome or "flying", "flying": run.outcome is None, "axes": list(run.axes),
                "source": run.source, "started_t": run.t0, "duration_s": run.duration_s,
                "elapsed_s": run.elapsed(self.now_t), "ended_t": run.ended_t, "ended_by": run.ended_by,
                "message": message(run, self.now_t)}


def message(run: Run, now_t: float | None = None) -> str:
    """One line for a pilot: what the manoeuvre is doing, or how it ended."""
    axes = " + ".join(run.axes) or "no axis"
    done = run.elapsed(run.t0 if now_t is None else now_t)  # an ended run counts to its end
    if run.outcome is None:
        return f"identification manoeuvre flying ({axes}): {done:.0f} of {run.duration_s:g} s"
    if run.outcome == "completed":
        return f"identification manoeuvre completed ({axes}, {run.duration_s:g} s): its dive can be identified"
    after = f"after {done:.1f} of {run.duration_s:g} s"
    if run.outcome == "aborted":
        return f"identification manoeuvre aborted {after} by {run.ended_by}"
    if run.outcome == "disarmed":
        return f"identification manoeuvre ended {after}: disarmed ({run.ended_by})"
    return f"identification manoeuvre ended {after}: {run.ended_by}"
