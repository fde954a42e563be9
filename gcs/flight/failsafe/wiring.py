"""The failsafes wired into the control loop: the monitor runs as the loop's guard each tick.

:class:`FlightFailsafes` feeds :class:`~gcs.flight.failsafe.monitor.FailsafeMonitor` what it looks at,
turns its decision into commands (recorded like any other, with source ``failsafe``), events
and alarms, and owns the loop watchdog. It needs a :class:`gcs.flight.flight.Flight`: the core, the
link, the loop, the clock, the alarms and ``record_event``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from gcs.flight import commands as cmd
from gcs.flight.failsafe.config import (
    DEPTH_OFF,
    DISARM,
    HEADING_OFF,
    HOLD_DEPTH,
    HOLD_HEADING,
    REHOLD,
    SURFACE,
    FailsafeConfig,
)
from gcs.flight.failsafe.floor import FloorContact
from gcs.flight.failsafe.monitor import FailsafeMonitor, Vitals
from gcs.flight.failsafe.watchdog import LoopWatchdog
from gcs.link import WatchedLink
from sim.sensors import SensorSample

if TYPE_CHECKING:
    from gcs.flight.flight import Flight

#: The command each monitor action stands for.
ACTIONS = {
    REHOLD: cmd.Rehold(),
    HOLD_DEPTH: cmd.Hold(depth=True),
    HOLD_HEADING: cmd.Hold(heading=True),
    SURFACE: cmd.Surface(),
    DISARM: cmd.Disarm(),
    DEPTH_OFF: cmd.SetModes(auto_depth=False),
    HEADING_OFF: cmd.SetModes(auto_heading=False),
}


#: What a link's condition does when it rises (gcs.link.WatchedLink.conditions).
LINK_ACTIONS = {"depth_off": cmd.SetModes(auto_depth=False), "heading_off": cmd.SetModes(auto_heading=False),
                "auto_off": cmd.SetModes(auto_depth=False, auto_heading=False)}

#: The link's note that the vehicle board rebooted (gcs.link.serial_link).
VEHICLE_RESTARTED = "vehicle_restarted"


class FlightFailsafes:
    STALL_ALARM_S = 5.0

    def __init__(self, flight: Flight, config: FailsafeConfig) -> None:
        self.flight = flight
        self.config = config
        loop = flight.loop
        scale = loop.time_scale
        self.monitor = FailsafeMonitor(config, loop.wall_period_s,
                                       sensor_period_s=1.0 / flight.vehicle.sensors.rate_hz / scale,
                                       max_depth_m=flight.core.max_depth_m)
        self.watchdog = LoopWatchdog(loop, flight.link, stall_s=config.loop_stall_periods * loop.period_s,
                                     now=flight.clock.now)
        self._stalls_seen = 0
        self._stall_logged_at = -math.inf
        self.floor = FloorContact()
        flight.core.surface_thrust = config.surface_thrust

    def guard(self, now: float, sample: SensorSample | None) -> SensorSample | None:
        """The loop's guard: the sample the controller flies on, or None for neutral."""
        f = self.flight
        core, link = f.core, f.link
        while link.notes:
            code, severity, message = link.notes.popleft()
            f.record_event(code, message, severity)
            if code == VEHICLE_RESTARTED:
                # a freshly booted board is not handed the old set-points: the auto modes go
                # off (not suspended) until the pilot engages them again
                self.monitor.suspended = {}
                if core.auto_depth or core.auto_heading:
                    f.apply_now(cmd.SetModes(auto_depth=False, auto_heading=False), source="failsafe")
        watched = link if isinstance(link, WatchedLink) else None
        if watched is not None:
            self._link_conditions(watched)
        v = Vitals(armed=core.armed, auto_depth=core.auto_depth, auto_heading=core.auto_heading,
                   surfacing=core.surfacing, pilot=core.pilot, pilot_connected=f.pilot_connected,
                   link_ok=bool(link.ok), link_problem=link.problem, push=self.push(),
                   sample_period_s=watched.sample_period_s() if watched is not None else 0.0)
        d = self.monitor.update(now, sample, v)
        for a in d.actions:
            f.apply_now(ACTIONS[a], source="failsafe")
        for e in d.events:
            f.record_event(e.code, e.message, e.severity)
        for code, (active, severity, message) in d.alarms.items():
            f.alarms.set(code, active, message, severity)
        wd = self.watchdog
        if wd.stalls > self._stalls_seen:
            self._stalls_seen = wd.stalls
            self._stall_logged_at = now
            f.record_event("loop_stall", f"control loop stalled for {wd.longest_stall_s * 1e3:.0f} ms: "
                                         "the watchdog commanded neutral", "critical")
        f.alarms.set("loop_stall", now - self._stall_logged_at < self.STALL_ALARM_S,
                     "control loop stalled: the watchdog commanded neutral", "critical")
        self._floor(sample, v.push[0])
        return d.sample

    def _floor(self, sample: SensorSample | None, heave_push: float) -> None:
        """The vehicle pushing on the known floor (gcs.flight.failsafe.floor): a warning."""
        core = self.flight.core
        floor = core.floor_depth_m
        if sample is None or floor is None:
            return
        was = self.floor.active
        push_n = heave_push * core.allocator.axis_max[2]  # the tick's push, as the monitor saw it
        if self.floor.update(sample.t, sample.depth_m, push_n, floor, core.armed) and not was:
            self.flight.record_event("floor_contact", self.floor.message(floor), "warning")
        self.flight.alarms.set("floor_contact", self.floor.active,
                               f"pushing on the floor at {floor:g} m (a thruster held against it)", "warning")

    def _link_conditions(self, link: WatchedLink) -> None:
        """The link's own alarms (another driver, streams overridden, depth disagreeing, the
        vehicle's gain or mode): raised and cleared as the link says; the action of one that
        rises (an auto mode off) applied once, as a failsafe command."""
        f = self.flight
        for code, (active, severity, message, action) in link.conditions(f.core.armed).items():
            rising = active and code not in f.alarms
            f.alarms.set(code, active, message, severity)
            if rising and action is not None and action in LINK_ACTIONS:
                c = LINK_ACTIONS[action]
                if (c.auto_depth is False and f.core.auto_depth) or (c.auto_heading is False and f.core.auto_heading):
                    f.apply_now(c, source="failsafe")
                    f.record_event(code, message, severity)

    def push(self) -> tuple[float, float]:
        """The last tick's net push on heave and yaw, fractions of each axis's maximum: the
        thrust less the net buoyancy that holding a depth takes (z is down, buoyancy up)."""
        core, tel = self.flight.core, self.flight.core.last
        if tel is None:
            return (0.0, 0.0)
        amax = core.allocator.axis_max
        heave = (tel.tau_heave_n - self.flight.vehicle.net_buoyancy_n) / amax[2] if amax[2] else 0.0
        yaw = tel.tau_yaw_nm / amax[5] if amax[5] else 0.0
        return (float(heave), float(yaw))

    def status(self, now: float) -> dict[str, Any]:
        return {**self.monitor.state(now), "surfacing": self.flight.core.surfacing,
                "loop_stalls": self.watchdog.stalls, "config": self.config.to_json()}
