"""Failsafes: what the station does on its own when the link, the pilot or a sensor fails.

:class:`FailsafeMonitor` is pure and clock-driven: each control tick the station feeds it the
newest sensor sample, the station clock's ``now`` and a snapshot of its own state
(:class:`Vitals`), and it returns a :class:`Decision`: the sample the controller should use
(``None``: send neutral and skip the controller), one-shot actions for the core, events for
the log, and the full set of failsafe alarms. It does no I/O and reads no clock, so each
failsafe is tested on a stepped clock with exact timing (tests/test_failsafe.py).

:class:`LoopWatchdog` is the one failsafe that cannot live in the tick: it guards the tick
itself. It runs in its own thread, so it still works when the event loop is stuck, and sends
neutral through the link when the loop has not ticked for a few periods.

All thresholds and actions are in :class:`FailsafeConfig`, with their defaults, units and
``gcs run`` options in one place. docs/failsafes.md explains the choices.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from gcs.core import PilotInput
from sim.errors import RangeError
from sim.sensors import SensorSample

log = logging.getLogger(__name__)

#: Comparisons of station-clock times allow for the rounding of ``deadline += period``.
EPS = 1e-9

PILOT_LOST_ACTIONS = ("hold", "warn", "surface", "disarm")
THRESHOLD_ACTIONS = ("warn", "surface")

# Actions a Decision may ask of the core, applied by the station before the controller runs.
REHOLD = "rehold"  # link back: re-hold the engaged auto modes at the present depth/heading
HOLD_DEPTH = "hold_depth"  # engage auto depth at the present depth, stop any trajectory
HOLD_HEADING = "hold_heading"  # the same for the heading
SURFACE = "surface"  # take the heave axis and push up (StationCore.surface)
DISARM = "disarm"
DEPTH_OFF = "auto_depth_off"
HEADING_OFF = "auto_heading_off"

ATTITUDE_FIELDS = ("roll", "pitch", "yaw", "p", "q", "r")


def _opt(flag: str, unit: str, help: str, allowed: tuple[str, ...] | None = None):
    return {"flag": flag, "unit": unit, "help": help, "allowed": allowed}


@dataclass(frozen=True)
class FailsafeConfig:
    """Every failsafe threshold and action, SI units. Validated on construction."""

    link_lost_periods: int = field(default=3, metadata=_opt(
        "--link-lost-periods", "periods", "link lost after this many control periods without a new sensor frame"))
    pilot_lost_s: float = field(default=5.0, metadata=_opt(
        "--pilot-lost-after", "s", "no pilot connected this long while armed (after one was seen): act"))
    pilot_lost_action: str = field(default="hold", metadata=_opt(
        "--pilot-lost-action", "", "what to do when the pilot is gone", PILOT_LOST_ACTIONS))
    sensor_stale_periods: int = field(default=3, metadata=_opt(
        "--sensor-stale-periods", "periods", "depth/attitude stale after this many periods without a reading"))
    battery_min_v: float = field(default=42.0, metadata=_opt(
        "--battery-min", "V", "battery voltage below which the battery action is taken"))
    battery_action: str = field(default="warn", metadata=_opt(
        "--battery-action", "", "action on a low battery", THRESHOLD_ACTIONS))
    internal_pressure_max_pa: float = field(default=110_000.0, metadata=_opt(
        "--internal-pressure-max", "Pa", "hull internal pressure above which its action is taken"))
    internal_pressure_action: str = field(default="surface", metadata=_opt(
        "--internal-pressure-action", "", "action on a high internal pressure", THRESHOLD_ACTIONS))
    internal_temp_max_c: float = field(default=60.0, metadata=_opt(
        "--internal-temp-max", "degC", "hull internal temperature above which its action is taken"))
    internal_temp_action: str = field(default="warn", metadata=_opt(
        "--internal-temp-action", "", "action on a high internal temperature", THRESHOLD_ACTIONS))
    threshold_hold_s: float = field(default=1.0, metadata=_opt(
        "--threshold-hold", "s", "a reading must stay past its threshold (or back) this long"))
    max_depth_m: float | None = field(default=None, metadata=_opt(
        "--max-depth", "m", "deepest depth ever commanded, at most the vehicle's rating"))
    surface_thrust: float = field(default=0.5, metadata=_opt(
        "--surface-thrust", "", "upward heave thrust while surfacing, fraction of the heave axis maximum"))
    loop_stall_periods: int = field(default=3, metadata=_opt(
        "--loop-stall-periods", "periods", "the watchdog thread sends neutral when the loop has not ticked this long"))

    def __post_init__(self):
        for name, lo, hi in (("link_lost_periods", 1, 100), ("sensor_stale_periods", 1, 1000),
                             ("loop_stall_periods", 1, 100)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise RangeError(name, v, f"integers in [{lo}, {hi}]")
        for name, lo, hi, unit in (("pilot_lost_s", 0.1, 3600.0, " s"),
                                   ("battery_min_v", 0.0, 1000.0, " V"),
                                   ("internal_pressure_max_pa", 50_000.0, 1_000_000.0, " Pa"),
                                   ("internal_temp_max_c", 0.0, 150.0, " degC"),
                                   ("threshold_hold_s", 0.0, 60.0, " s"),
                                   ("surface_thrust", 0.0, 1.0, "")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or not lo <= v <= hi:
                raise RangeError(name, v, f"[{lo:g}, {hi:g}]{unit}")
        if self.max_depth_m is not None and (not math.isfinite(self.max_depth_m) or self.max_depth_m <= 0.0):
            raise RangeError("max_depth_m", self.max_depth_m, "(0, vehicle rating] m")
        for name in ("pilot_lost_action", "battery_action", "internal_pressure_action",
                     "internal_temp_action"):
            allowed = self.__dataclass_fields__[name].metadata["allowed"]
            v = getattr(self, name)
            if v not in allowed:
                raise RangeError(name, v, ", ".join(allowed),
                                 f"{name} = {v!r} is not an action; allowed: {', '.join(allowed)}")

    def max_depth_for(self, rating_m: float) -> float:
        """The maximum depth to enforce: the configured one, which may not exceed the rating."""
        if self.max_depth_m is None:
            return rating_m
        if self.max_depth_m > rating_m:
            raise RangeError("max_depth_m", self.max_depth_m, f"(0, {rating_m:g}] m (the vehicle's rating)")
        return float(self.max_depth_m)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    # --- command line ------------------------------------------------------------------------
    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """One ``gcs run`` option per field, with the default and unit in the help."""
        g = parser.add_argument_group("failsafes (see docs/failsafes.md)")
        for f in dataclasses.fields(cls):
            m = f.metadata
            kind = {"int": int, "float": float, "str": str}[str(f.type).split(" ")[0]]
            default = "the vehicle's rating" if f.default is None else f"{f.default:g}" if isinstance(
                f.default, float) else str(f.default)
            unit = f" {m['unit']}" if m["unit"] and f.default is not None else ""
            metavar = None if m["allowed"] else (m["unit"] or "X").upper().replace("PERIODS", "N")
            g.add_argument(m["flag"], dest=f"failsafe_{f.name}", type=kind, default=None, metavar=metavar,
                           choices=m["allowed"], help=f"{m['help']} (default {default}{unit})")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> FailsafeConfig:
        given = {f.name: getattr(args, f"failsafe_{f.name}", None) for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in given.items() if v is not None})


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


@dataclass(frozen=True)
class Event:
    code: str
    severity: str
    message: str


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
        self._held: dict[str, float] = {}
        self._depth_at: float | None = None
        self._attitude_at: float | None = None
        self.depth_stale = False
        self.attitude_stale = False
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
        if self.link_up:
            d.sample = self._vehicle(now, sample, v, d)
        self._pilot(now, v, d)
        return d

    def _link(self, now: float, s: SensorSample | None, v: Vitals, d: Decision) -> None:
        fresh = self._fresh = s is not None and s.t != self._last_t
        if fresh:
            self._last_t, self._fresh_at = s.t, now
        age = math.inf if self._fresh_at is None else now - self._fresh_at
        up = v.link_ok and s is not None and age < self.link_timeout_s - self._tol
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
        fresh_now = self._fresh
        # Readings: hold the last valid value of anything not measured (NaN), and time how long
        # the depth and the attitude have gone without a valid reading.
        subst = {}
        if math.isfinite(s.depth_m):
            self._held["depth_m"] = s.depth_m
            if fresh_now:
                self._depth_at = now
        else:
            subst["depth_m"] = self._held.get("depth_m", 0.0)
        att_ok = True
        for name in ATTITUDE_FIELDS:
            x = getattr(s, name)
            if math.isfinite(x):
                self._held[name] = x
            else:
                att_ok = False
                subst[name] = self._held.get(name, 0.0)
        if att_ok and fresh_now:
            self._attitude_at = now
        core_sample = dataclasses.replace(s, **subst) if subst else s

        depth_stale = self._depth_at is None or now - self._depth_at >= self.stale_s - self._tol
        self._stale_edge(d, "depth", depth_stale, self.depth_stale, now, self._depth_at)
        self.depth_stale = depth_stale
        if depth_stale and v.auto_depth:
            d.act(DEPTH_OFF)
            d.events.append(Event("auto_depth_off", "warning", "auto-depth disengaged: depth sensor stale"))
        att_stale = self._attitude_at is None or now - self._attitude_at >= self.stale_s - self._tol
        self._stale_edge(d, "attitude", att_stale, self.attitude_stale, now, self._attitude_at)
        self.attitude_stale = att_stale
        if att_stale and v.auto_heading:
            d.act(HEADING_OFF)
            d.events.append(Event("auto_heading_off", "warning",
                                  "auto-heading disengaged: attitude sensor stale"))

        # Leak: surface at once, whatever the pilot was doing.
        if s.leak and not self._leak:
            d.events.append(Event("leak", "critical", "water leak detected in the hull"))
        elif self._leak and not s.leak:
            d.events.append(Event("leak_cleared", "info", "leak sensor dry again (surfacing stays on until disarmed)"))
        self._leak = bool(s.leak)
        d.alarms["leak"] = (self._leak, "critical", "water leak detected in the hull")
        if self._leak:
            self._surface(v, d, "leak")

        # Thresholds on the hull and the battery, debounced.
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

        # Maximum depth: the core never commands past it; say so if the vehicle is there anyway.
        too_deep = math.isfinite(s.depth_m) and s.depth_m > self.max_depth_m
        if too_deep and not self._too_deep:
            d.events.append(Event("max_depth", "warning",
                                  f"depth {s.depth_m:.2f} m beyond the maximum {self.max_depth_m:g} m"))
        self._too_deep = too_deep
        d.alarms["max_depth"] = (too_deep, "warning",
                                 f"beyond the maximum depth {self.max_depth_m:g} m: no further descent commanded")
        return core_sample

    def _stale_edge(self, d: Decision, what: str, stale: bool, was: bool, now: float, at) -> None:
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

    def _pilot(self, now: float, v: Vitals, d: Decision) -> None:
        p = v.pilot
        commanding = any(x != 0.0 for x in (p.surge, p.sway, p.heave, p.yaw))
        stale = v.armed and math.isfinite(p.received) and commanding and not p.fresh(now)
        if stale and not self.pilot_stale:
            d.events.append(Event("pilot_input_stale", "warning",
                                  f"pilot input stopped {now - p.received:.2f} s ago while commanding: "
                                  "manual axes neutral"))
        self.pilot_stale = stale
        d.alarms["pilot_input_stale"] = (stale, "warning", "pilot input stale: manual axes neutral")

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
    def state(self, now: float) -> dict:
        return {
            "link_up": self.link_up,
            "link_timeout_s": self.link_timeout_s,
            "last_frame_age_s": None if self._fresh_at is None else max(0.0, now - self._fresh_at),
            "suspended": dict(self.suspended),
            "depth_stale": self.depth_stale,
            "attitude_stale": self.attitude_stale,
            "pilot_seen": self.pilot_seen,
            "pilot_lost": self.pilot_lost,
            "pilot_input_stale": self.pilot_stale,
        }


class LoopWatchdog:
    """Sends neutral through the link, from its own thread, when the control loop stalls.

    The loop stamps ``loop.last_tick_clock`` when each tick starts. If ``stall_s`` passes
    without a new stamp (the event loop is blocked, or a tick hangs), :meth:`check` commands
    neutral, and repeats it every ``stall_s`` while the stall lasts. It counts stalls for the
    station, which logs them from the loop once it runs again: events and alarms are only
    touched from the loop, never from this thread.

    ``stall_s`` is in vehicle periods, not time-scaled ones: a stall holds a real vehicle's last
    command for real seconds, while a faster-than-real-time simulator stalls along with the loop.
    """

    def __init__(self, loop, link, *, stall_s: float, now: Callable[[], float] = time.monotonic,
                 poll_s: float | None = None):
        self.loop = loop
        self.link = link
        self.stall_s = stall_s
        self.now = now
        self.poll_s = poll_s if poll_s is not None else min(0.02, stall_s / 4.0)
        self.stalled = False
        self.stalls = 0
        self.neutral_sent = 0
        self.longest_stall_s = 0.0
        self._last_neutral = -math.inf
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def check(self, now: float) -> bool:
        """One look at the loop; True when it is stalled (and neutral was sent or is held)."""
        last = self.loop.last_tick_clock
        if not math.isfinite(last) or now - last < self.stall_s - EPS:
            self.stalled = False
            return False
        if not self.stalled:
            self.stalled = True
            self.stalls += 1
        self.longest_stall_s = max(self.longest_stall_s, now - last)
        if now - self._last_neutral >= self.stall_s - EPS:
            self._last_neutral = now
            self.neutral_sent += 1
            try:
                self.link.neutral()
            except Exception:  # the thread must survive a link that is itself failing
                log.exception("watchdog could not send neutral")
        return True

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="loop-watchdog", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.poll_s):
            self.check(self.now())

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)


class StationFailsafes:
    """The station's side of the failsafes: runs the monitor each tick (as the loop's guard),
    applies its decision to the core, the alarms and the event log, and owns the watchdog.

    ``station`` provides ``core``, ``link``, ``loop``, ``alarms``, ``clock``,
    ``record_event(code, message, severity)`` and ``pilot_connected(now)``.
    """

    STALL_ALARM_S = 5.0

    def __init__(self, station, config: FailsafeConfig):
        self.station = station
        self.config = config
        loop = station.loop
        scale = loop.time_scale
        self.monitor = FailsafeMonitor(config, loop.wall_period_s,
                                       sensor_period_s=1.0 / station.vehicle.sensors.rate_hz / scale,
                                       max_depth_m=station.core.max_depth_m)
        self.watchdog = LoopWatchdog(loop, station.link, stall_s=config.loop_stall_periods * loop.period_s,
                                     now=station.clock.now)
        self._stalls_seen = 0
        self._stall_logged_at = -math.inf
        station.core.surface_thrust = config.surface_thrust
        loop.guard = self.guard

    def guard(self, now: float, sample: SensorSample | None) -> SensorSample | None:
        st, core, link = self.station, self.station.core, self.station.link
        notes = getattr(link, "notes", None)
        while notes:
            code, severity, message = notes.popleft()
            st.record_event(code, message, severity)
        v = Vitals(armed=core.armed, auto_depth=core.auto_depth, auto_heading=core.auto_heading,
                   surfacing=core.surfacing, pilot=core.pilot, pilot_connected=st.pilot_connected(now),
                   link_ok=bool(link.ok), link_problem=getattr(link, "problem", None))
        d = self.monitor.update(now, sample, v)
        self.apply(d.actions)
        for e in d.events:
            st.record_event(e.code, e.message, e.severity)
        for code, (active, severity, message) in d.alarms.items():
            st.alarms.set(code, active, message, severity)
        wd = self.watchdog
        if wd.stalls > self._stalls_seen:
            self._stalls_seen = wd.stalls
            self._stall_logged_at = now
            st.record_event("loop_stall", f"control loop stalled for {wd.longest_stall_s * 1e3:.0f} ms: "
                                          "the watchdog commanded neutral", "critical")
        st.alarms.set("loop_stall", now - self._stall_logged_at < self.STALL_ALARM_S,
                      "control loop stalled: the watchdog commanded neutral", "critical")
        return d.sample

    def apply(self, actions: list[str]) -> None:
        core = self.station.core
        for a in actions:
            if a == REHOLD:
                core.rehold()
            elif a in (HOLD_DEPTH, HOLD_HEADING):
                if core.trajectory_active():
                    core.cancel_trajectory()
                core.set_modes(**{"auto_depth" if a == HOLD_DEPTH else "auto_heading": True})
            elif a == SURFACE:
                core.surface()
            elif a == DISARM:
                core.disarm()
            elif a == DEPTH_OFF:
                core.set_modes(auto_depth=False)
            elif a == HEADING_OFF:
                core.set_modes(auto_heading=False)
            else:
                raise ValueError(f"action = {a!r} is not a failsafe action")

    def status(self, now: float) -> dict:
        return {**self.monitor.state(now), "surfacing": self.station.core.surfacing,
                "loop_stalls": self.watchdog.stalls, "config": self.config.to_json()}
