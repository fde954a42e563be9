"""The failsafe logic, pure and clock-driven: one method per failsafe.

Each control tick the wiring (:mod:`gcs.flight.failsafe.wiring`) feeds :class:`FailsafeMonitor` the
newest sensor sample, the station clock's ``now`` and a snapshot of the control state
(:class:`Vitals`), and it returns a :class:`Decision`: the sample the controller should use
(``None``: send neutral and skip the controller), one-shot actions for the core, events for the
log, and the full set of failsafe alarms. It does no I/O and reads no clock, so each failsafe is
tested on a stepped clock with exact timing (tests/test_failsafe.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from gcs.control.estimator import HeldReadings
from gcs.flight.core import PilotInput
from gcs.flight.failsafe.config import (
    DEPTH_OFF,
    DISARM,
    EPS,
    HEADING_OFF,
    HOLD_DEPTH,
    HOLD_HEADING,
    REHOLD,
    SURFACE,
    FailsafeConfig,
)
from gcs.shared.bus import Event
from gcs.shared.units import fmt_heading
from sim.sensors import SensorSample


@dataclass(frozen=True)
class Vitals:
    """The station's state that the failsafes look at, one snapshot per tick."""

    armed: bool
    auto_depth: bool
    auto_heading: bool
    surfacing: bool
    pilot: PilotInput
    pilot_connected: bool
    link_ok: bool = True
    link_problem: str | None = None
    #: the net push of the last tick on the heave and yaw axes, as fractions of each axis's
    #: maximum: thrust less what holds the vehicle at rest (its net buoyancy on heave)
    push: tuple[float, float] = (0.0, 0.0)
    #: the period the vehicle's samples arrive at, as the link measures it (0: the configured
    #: one): a stream slowed by another ground station stretches the link timeout with it
    sample_period_s: float = 0.0


@dataclass
class Decision:
    #: the sample the controller ticks on (NaN readings replaced by held values), or None:
    #: send neutral and do not run the controller this tick
    sample: SensorSample | None
    actions: list[str] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    #: every failsafe alarm, each tick: code -> (active, severity, message)
    alarms: dict[str, tuple[bool, str, str]] = field(default_factory=dict)

    def act(self, action: str) -> None:
        if action not in self.actions:
            self.actions.append(action)


class _Debounce:
    """A condition that must hold (or stop holding) for ``hold_s`` before it counts."""

    def __init__(self, hold_s: float):
        self.hold_s = hold_s
        self.active = False
        self._since: float | None = None  # when the raw condition last differed from ``active``

    def update(self, now: float, condition: bool) -> bool | None:
        """Returns True on activation, False on release, None otherwise."""
        if condition == self.active:
            self._since = None
            return None
        if self._since is None:
            self._since = now
        if now - self._since >= self.hold_s - EPS:
            self.active = condition
            self._since = None
            return condition
        return None


class FailsafeMonitor:
    """Pure failsafe logic; see the module docstring. One instance per station.

    ``period_s`` is the control period on the station clock (the loop's wall period); the link
    timeout is ``link_lost_periods`` of it, or of the sensor period if that is longer, so a
    loop that runs faster than the vehicle's sensors does not call every gap a loss.
    """

    def __init__(self, config: FailsafeConfig, period_s: float, *, sensor_period_s: float = 0.0,
                 max_depth_m: float = math.inf):
        self.config = config
        self.period_s = period_s
        self.link_timeout_s = config.link_lost_periods * max(period_s, sensor_period_s)
        self.timeout_in_force_s = self.link_timeout_s
        self.stale_s = config.sensor_stale_periods * max(period_s, sensor_period_s)
        # Ticks fall on a grid of periods, give or take the loop's jitter: timeouts counted in
        # periods are met by the tick closest to them, not by the one after if that tick woke
        # a little early.
        self._tol = period_s / 2.0
        self.max_depth_m = max_depth_m
        # link
        self.link_up = False
        self._ever_up = False
        self._last_t: float | None = None  # vehicle time of the newest sample seen
        self._fresh_at: float | None = None  # station time it arrived
        self._fresh = False  # this tick's sample is a new one
        self._last_sample: SensorSample | None = None
        self.suspended: dict[str, bool] = {}
        # sensors
        self._held = HeldReadings()
        self._depth_at: float | None = None
        self._attitude_at: float | None = None
        self.depth_stale = False
        self.attitude_stale = False
        #: per axis ("depth", "heading"): [last reading, since when it repeats while pushed]
        self._repeat: dict[str, list[float | None]] = {"depth": [None, None], "heading": [None, None]}
        self.frozen: dict[str, bool] = {"depth": False, "heading": False}
        self._leak = False
        self._too_deep = False
        hold = config.threshold_hold_s
        self._battery = _Debounce(hold)
        self._pressure = _Debounce(hold)
        self._temp = _Debounce(hold)
        # pilot
        self.pilot_stale = False
        self.pilot_seen = False
        self._absent_since: float | None = None
        self._pilot_tripped = False
        self.pilot_lost = False

    # --- the tick ----------------------------------------------------------------------------
    def update(self, now: float, sample: SensorSample | None, v: Vitals) -> Decision:
        d = Decision(sample=None)
        if sample is None:  # no sample this tick: as good as no new one, until the timeout
            sample = self._last_sample
        self._last_sample = sample
        self._link(now, sample, v, d)
        if self.link_up and sample is not None:  # (up: this tick's sample is there)
            d.sample = self._vehicle(now, sample, v, d)
        self._pilot_input(now, v, d)
        self._pilot(now, v, d)
        return d

    def _link(self, now: float, s: SensorSample | None, v: Vitals, d: Decision) -> None:
        fresh = self._fresh = s is not None and s.t != self._last_t
        if fresh and s is not None:
            self._last_t, self._fresh_at = s.t, now
        age = math.inf if self._fresh_at is None else now - self._fresh_at
        timeout = max(self.link_timeout_s, self.config.link_lost_periods * v.sample_period_s)
        self.timeout_in_force_s = timeout
        up = v.link_ok and s is not None and age < timeout - self._tol
        if up and not self.link_up:
            d.act(REHOLD)
            on = [m for m, was in self.suspended.items() if was]
            if self._ever_up:
                d.events.append(Event("link_restored", "info", "vehicle link restored" + (
                    f"; {' and '.join(on)} resumed at the present depth/heading" if on else "")))
            else:
                d.events.append(Event("link_up", "info", "vehicle link up"))
            self.suspended = {}
            self._ever_up = True
        elif not up and self.link_up:
            self.suspended = {"auto_depth": v.auto_depth, "auto_heading": v.auto_heading}
            d.events.append(Event("link_lost", "critical", f"vehicle link lost: {self._why(v, age)}; "
                                                            "neutral thrust, auto modes suspended"))
        self.link_up = up
        if up:
            d.alarms["link_lost"] = (False, "critical", "")
        elif self._ever_up:
            d.alarms["link_lost"] = (True, "critical", f"vehicle link lost: {self._why(v, age)}")
        else:
            d.alarms["link_lost"] = (True, "warning", f"no vehicle link yet: {self._why(v, age)}")

    def _why(self, v: Vitals, age: float) -> str:
        if not v.link_ok:
            return v.link_problem or "link down"
        if math.isinf(age):
            return "no sensor frame received"
        return f"no sensor frame for {age * 1e3:.0f} ms"

    def _vehicle(self, now: float, s: SensorSample, v: Vitals, d: Decision) -> SensorSample:
        """The failsafes that look at the vehicle's readings, in the order they are checked."""
        core_sample = self._held.fill(s)
        self._sensors(now, s, v, d)
        self._frozen(now, s, v, d)
        self._leak_failsafe(s, v, d)
        self._thresholds(now, s, v, d)
        self._max_depth(s, d)
        return core_sample

    def _sensors(self, now: float, s: SensorSample, v: Vitals, d: Decision) -> None:
        """Stale depth or attitude: disengage the auto mode that flies on it."""
        if self._fresh:
            if self._held.depth_valid:
                self._depth_at = now
            if self._held.attitude_valid:
                self._attitude_at = now
        # counted in sample periods as the link measures them, as the link timeout is
        stale_s = max(self.stale_s, self.config.sensor_stale_periods * v.sample_period_s)
        depth_stale = self._depth_at is None or now - self._depth_at >= stale_s - self._tol
        self._stale_edge(d, "depth", depth_stale, self.depth_stale, now, self._depth_at)
        self.depth_stale = depth_stale
        if depth_stale and v.auto_depth:
            d.act(DEPTH_OFF)
            d.events.append(Event("auto_depth_off", "warning", "auto-depth disengaged: depth sensor stale"))
        att_stale = self._attitude_at is None or now - self._attitude_at >= stale_s - self._tol
        self._stale_edge(d, "attitude", att_stale, self.attitude_stale, now, self._attitude_at)
        self.attitude_stale = att_stale
        if att_stale and v.auto_heading:
            d.act(HEADING_OFF)
            d.events.append(Event("auto_heading_off", "warning",
                                  "auto-heading disengaged: attitude sensor stale"))

    def _frozen(self, now: float, s: SensorSample, v: Vitals, d: Decision) -> None:
        """A reading that repeats bit for bit while a net push must be moving the vehicle is a
        stuck sensor (or a firmware resending its last value): the auto mode flying on it is
        disengaged, as for a stale one, and the critical alarm ``sensor_frozen`` names it.
        Noise makes a live sensor's readings differ; at rest on target the net push is zero, so
        a quiet sensor holding a steady vehicle is not called frozen."""
        c = self.config
        for axis, value, push, mode, off in (("depth", s.depth_m, v.push[0], v.auto_depth, DEPTH_OFF),
                                             ("heading", s.yaw, v.push[1], v.auto_heading, HEADING_OFF)):
            if not self._fresh:
                continue
            rep = self._repeat[axis]
            repeat = math.isfinite(value) and value == rep[0]
            if not repeat:
                rep[1] = None
            elif rep[1] is None and v.armed and abs(push) >= c.sensor_frozen_push:
                rep[1] = now  # the second identical reading under a push starts the clock
            rep[0] = value
            frozen = rep[1] is not None and now - rep[1] >= c.sensor_frozen_s - self._tol
            if frozen and not self.frozen[axis]:
                d.events.append(Event("sensor_frozen", "critical",
                                      f"{axis} reading frozen at {self._show(axis, value)} for "
                                      f"{c.sensor_frozen_s:g} s while the thrusters push"
                                      + (f": auto-{axis} disengaged" if mode else "")))
            elif self.frozen[axis] and not frozen:
                d.events.append(Event(f"{axis}_unfrozen", "info", f"{axis} readings change again"))
            self.frozen[axis] = frozen
            if frozen and mode:
                d.act(off)
        on = [a for a, f in self.frozen.items() if f]
        d.alarms["sensor_frozen"] = (bool(on), "critical",
                                     f"{' and '.join(on)} sensor frozen: its reading no longer changes")

    @staticmethod
    def _show(axis: str, value: float) -> str:
        return f"{value:.3f} m" if axis == "depth" else fmt_heading(math.degrees(value))

    def _leak_failsafe(self, s: SensorSample, v: Vitals, d: Decision) -> None:
        """Leak: surface at once, whatever the pilot was doing."""
        if s.leak and not self._leak:
            d.events.append(Event("leak", "critical", "water leak detected in the hull"))
        elif self._leak and not s.leak:
            d.events.append(Event("leak_cleared", "info", "leak sensor dry again (surfacing stays on until disarmed)"))
        self._leak = bool(s.leak)
        d.alarms["leak"] = (self._leak, "critical", "water leak detected in the hull")
        if self._leak:
            self._surface(v, d, "leak")

    def _thresholds(self, now: float, s: SensorSample, v: Vitals, d: Decision) -> None:
        """Battery, hull pressure and hull temperature past their thresholds, debounced."""
        c = self.config
        for deb, code, cond, action, text in (
            (self._battery, "battery_low", s.battery_v < c.battery_min_v, c.battery_action,
             f"battery {s.battery_v:.1f} V below {c.battery_min_v:g} V"),
            (self._pressure, "internal_pressure_high", s.internal_pressure_pa > c.internal_pressure_max_pa,
             c.internal_pressure_action,
             f"hull pressure {s.internal_pressure_pa / 1e3:.1f} kPa above {c.internal_pressure_max_pa / 1e3:g} kPa"),
            (self._temp, "internal_temp_high", s.internal_temp_c > c.internal_temp_max_c, c.internal_temp_action,
             f"hull temperature {s.internal_temp_c:.1f} degC above {c.internal_temp_max_c:g} degC"),
        ):
            edge = deb.update(now, bool(cond))  # NaN (not measured) compares False: no alarm
            severity = "critical" if action == SURFACE else "warning"
            if edge is True:
                d.events.append(Event(code, severity, f"{text}: {action}"))
            elif edge is False:
                d.events.append(Event(f"{code}_cleared", "info", f"{code.replace('_', ' ')} cleared"))
            d.alarms[code] = (deb.active, severity, f"{text}" + (": surfacing" if action == SURFACE else ""))
            if deb.active and action == SURFACE:
                self._surface(v, d, code)

    def _max_depth(self, s: SensorSample, d: Decision) -> None:
        """The core never commands past the maximum depth; say so if the vehicle is there anyway."""
        too_deep = math.isfinite(s.depth_m) and s.depth_m > self.max_depth_m
        if too_deep and not self._too_deep:
            d.events.append(Event("max_depth", "warning",
                                  f"depth {s.depth_m:.2f} m beyond the maximum {self.max_depth_m:g} m"))
        self._too_deep = too_deep
        d.alarms["max_depth"] = (too_deep, "warning",
                                 f"beyond the maximum depth {self.max_depth_m:g} m: no further descent commanded")

    def _stale_edge(self, d: Decision, what: str, stale: bool, was: bool, now: float, at: float | None) -> None:
        code = f"{what}_stale"
        msg = f"{what} sensor stale: no valid reading" + (
            "" if at is None else f" for {(now - at) * 1e3:.0f} ms")
        if stale and not was:
            d.events.append(Event(code, "warning", msg))
        elif was and not stale:
            d.events.append(Event(f"{what}_restored", "info", f"{what} sensor readings back"))
        d.alarms[code] = (stale, "warning", msg)

    def _surface(self, v: Vitals, d: Decision, reason: str) -> None:
        if v.armed and not v.surfacing and SURFACE not in d.actions:
            d.act(SURFACE)
            d.events.append(Event("surfacing", "critical", f"surfacing ({reason})"))

    def _pilot_input(self, now: float, v: Vitals, d: Decision) -> None:
        """Manual input that stops arriving while it commands something: the axes go neutral."""
        p = v.pilot
        commanding = any(x != 0.0 for x in (p.surge, p.sway, p.heave, p.yaw))
        stale = v.armed and math.isfinite(p.received) and commanding and not p.fresh(now)
        if stale and not self.pilot_stale:
            d.events.append(Event("pilot_input_stale", "warning",
                                  f"pilot input stopped {now - p.received:.2f} s ago while commanding: "
                                  "manual axes neutral"))
        self.pilot_stale = stale
        d.alarms["pilot_input_stale"] = (stale, "warning", "pilot input stale: manual axes neutral")

    def _pilot(self, now: float, v: Vitals, d: Decision) -> None:
        """No pilot holds control for ``pilot_lost_s`` while armed: the configured action."""
        c = self.config
        if v.pilot_connected:
            if self.pilot_lost:
                d.events.append(Event("pilot_back", "info", "a pilot is connected again"))
            self.pilot_seen, self.pilot_lost, self._pilot_tripped = True, False, False
            self._absent_since = None
        elif self.pilot_seen and v.armed:
            if self._absent_since is None:
                self._absent_since = now
            if not self._pilot_tripped and now - self._absent_since >= c.pilot_lost_s - self._tol:
                self._pilot_tripped = self.pilot_lost = True
                action = c.pilot_lost_action
                what = {"hold": "holding depth and heading", "warn": "warning only",
                        "surface": "surfacing", "disarm": "disarming"}[action]
                d.events.append(Event("pilot_lost", "warning",
                                      f"no pilot connected for {c.pilot_lost_s:g} s while armed: {what}"))
                if action == "hold":
                    if not self.depth_stale:
                        d.act(HOLD_DEPTH)
                    if not self.attitude_stale:
                        d.act(HOLD_HEADING)
                elif action == "surface":
                    self._surface(v, d, "pilot lost")
                elif action == "disarm":
                    d.act(DISARM)
        else:
            self._absent_since = None
            self._pilot_tripped = False
        d.alarms["pilot_lost"] = (self.pilot_lost, "warning",
                                  f"no pilot connected (action: {c.pilot_lost_action})")

    # --- views -------------------------------------------------------------------------------
    def state(self, now: float) -> dict[str, Any]:
        return {
            "link_up": self.link_up,
            "link_timeout_s": self.link_timeout_s,
            "link_timeout_in_force_s": round(self.timeout_in_force_s, 4),
            "last_frame_age_s": None if self._fresh_at is None else max(0.0, now - self._fresh_at),
            "suspended": dict(self.suspended),
            "depth_stale": self.depth_stale,
            "attitude_stale": self.attitude_stale,
            "frozen": dict(self.frozen),
            "pilot_seen": self.pilot_seen,
            "pilot_lost": self.pilot_lost,
            "pilot_input_stale": self.pilot_stale,
        }
