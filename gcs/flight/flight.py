"""The part of the station that flies: core, vehicle link, loop, failsafes, watchdog, commands.

A :class:`Flight` is everything that must keep working when nothing else does. It runs either in
a control process of its own (:mod:`gcs.flight.process`, the default of ``gcs run``) or inside
the server process (``gcs run --single-process``, the stepped-clock tests); the code is the
same. Its whole tick, in order (:meth:`gcs.flight.loop.ControlLoop.tick`):

1. apply the commands that arrived since the last tick (:meth:`apply_pending`), each entirely
   or not at all, and answer each sender;
2. read the newest sensor sample from the link;
3. run the failsafes (:mod:`gcs.flight.failsafe.wiring`), whose own actions are commands applied here;
4. run the controller (:meth:`gcs.flight.core.StationCore.tick`) and send the thruster commands;
5. hand the telemetry sample, and any events and alarm changes, to ``out``.

``out(topic, payload)`` is the only way anything leaves: the bus of the single-process
station, or the channel to the server process. Nothing else writes the controller's state.
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from collections.abc import Callable
from typing import Any, cast

from gcs.control.gains import PAPER_CASE2, GainSet
from gcs.control.reference import Convert, MinJerkTrajectory, Setpoint
from gcs.flight.commands import VEHICLE_FACTS, Command
from gcs.flight.core import StationCore
from gcs.flight.failsafe import FailsafeConfig, FlightFailsafes
from gcs.flight.loop import ControlLoop
from gcs.identify.command import model_state
from gcs.link import WAITING, ArmingLink, Deferred, PacedLink, SimulatedLink, VehicleLink, WatchedLink
from gcs.shared import bus
from gcs.shared.alarms import Alarms
from gcs.shared.clock import Clock
from gcs.shared.errors import Conflict, Unavailable
from gcs.shared.telemetry import TelemetrySample
from gcs.shared.units import to_deg
from sim.errors import RangeError
from sim.sensors import wrap_pi
from sim.simulator import DEFAULT_FLOOR_M
from sim.vehicle import Vehicle

log = logging.getLogger(__name__)

SATURATION_ALARM_S = 1.0
#: A reply is ``("ok", result, state)`` or ``("error", kind, field, value, allowed, message)``
#: with kind "range" (HTTP 422), "conflict" (409) or "lost" (503): gcs.shared.errors.
Reply = tuple[Any, ...]
ReplyFn = Callable[[Reply], None]


def refusal(exc: Exception) -> Reply:
    if isinstance(exc, RangeError):
        return ("error", "range", exc.field, exc.value, exc.allowed, str(exc))
    if isinstance(exc, Conflict):
        return ("error", "conflict", None, None, None, str(exc))
    if isinstance(exc, Unavailable):
        return ("error", "lost", None, None, None, str(exc))
    raise exc


def _refusal_of(command: Command, exc: Exception) -> Reply:
    try:
        return refusal(exc)
    except Exception:
        log.exception("command %s failed", command.name)
        return ("error", "internal", None, None, None, f"{command.name} failed: {exc}")


class Flight:
    def __init__(self, vehicle: Vehicle, link: VehicleLink, clock: Clock, *, rate_hz: float = 20.0,
                 time_scale: float = 1.0, gains: GainSet = PAPER_CASE2,
                 failsafe: FailsafeConfig | None = None,
                 out: Callable[[str, object], None] | None = None) -> None:
        failsafe = failsafe or FailsafeConfig()
        if not link.simulated and time_scale != 1.0:
            raise RangeError("time_scale", time_scale, "1 (only the simulator can run faster than real time)")
        self.vehicle = vehicle
        self.link = link
        self.clock = clock
        self.core = StationCore(vehicle, gains, max_depth_m=failsafe.max_depth_for(vehicle.max_depth_m))
        if link.simulated:  # the pool's floor: depth targets stay above it
            self.core.floor_depth_m = DEFAULT_FLOOR_M
        self.loop = ControlLoop(self.core, link, clock, rate_hz=rate_hz, time_scale=time_scale)
        self.out = out or (lambda topic, payload: None)
        self.alarms = Alarms(on_change=lambda action, a: self.out(bus.ALARM, (action, a)))
        self.failsafes = FlightFailsafes(self, failsafe)
        self.loop.guard = self.failsafes.guard
        self.loop.before_tick = self.apply_pending
        self.loop.subscribe(self._monitor)
        self.loop.subscribe(lambda tel: self.out(bus.TELEMETRY, tel))
        #: (command, source, reply function or None), appended from any thread
        self.inbox: deque[tuple[Command, str, ReplyFn | None]] = deque()
        #: commands waiting for the vehicle's confirmation (gcs.link.Deferred)
        self.deferred: list[tuple[Command, str, Deferred, ReplyFn | None, float]] = []
        #: set by the server (PilotPresence): someone holds the control lease
        self.pilot_connected = False
        #: what the control process obtained from the OS (gcs.flight.process.realtime)
        self.realtime: dict[str, Any] = {"realtime": False, "why": "runs in the server process"}
        self.status_queries = 0  # status requests the loop answered (gcs.flight.commands.QueryStatus)
        self._saturated_since: float | None = None
        if isinstance(link, PacedLink):
            self.loop.pace = link.last_arrival
        if isinstance(link, ArmingLink):
            link.attach(lambda fact: self.submit(VEHICLE_FACTS[fact](), "vehicle"))
        if isinstance(link, WatchedLink):
            self.core.vehicle_applies = link.predict
        #: the nominal model's overlay (gcs.flight.commands.SetModel; None: the vehicle file) and its view
        self.model_overlay: dict[str, Any] | None = None
        self.model_view = model_state(vehicle, None)

    # --- commands ------------------------------------------------------------------------
    def submit(self, command: Command, source: str = "api", reply: ReplyFn | None = None) -> None:
        """Queue a command for the start of the next tick (thread-safe: deque.append)."""
        self.inbox.append((command, source, reply))

    def apply_pending(self) -> None:
        if self.deferred:
            self._poll_deferred()
        while self.inbox:
            command, source, reply = self.inbox.popleft()
            try:
                result = self.apply_now(command, source, reply)
            except Exception as exc:
                r = _refusal_of(command, exc)
            else:
                if isinstance(result, Deferred):
                    continue  # answered when the vehicle has
                r = ("ok", result, self.state())
            if reply is not None:
                reply(r)

    def apply_now(self, command: Command, source: str, reply: ReplyFn | None = None) -> object:
        """Apply one command at once (the loop's defined point: between ticks, or inside the
        guard for the failsafes' own) and publish it if it took effect."""
        t = self.core.t
        result = command.apply(self)
        if isinstance(result, Deferred):
            self.deferred.append((command, source, result, reply, t))
            return result
        self._publish(command, source, t)
        return result

    def _publish(self, command: Command, source: str, t: float) -> None:
        if command.recorded:
            state = self.state() if command.name in ("set_gains", "apply_preset", "set_environment",
                                                           "set_model") else None
            self.out(bus.COMMAND, bus.AcceptedCommand(t, command.name, command.args(), source, state))

    def _poll_deferred(self) -> None:
        waiting = []
        for command, source, d, reply, t in self.deferred:
            try:
                result = d.poll()
            except Exception as exc:
                r = _refusal_of(command, exc)
            else:
                if result is WAITING:
                    waiting.append((command, source, d, reply, t))
                    continue
                self._publish(command, source, t)
                r = ("ok", result, self.state())
            if reply is not None:
                reply(r)
        self.deferred = waiting

    # --- events ----------------------------------------------------------------------------
    def record_event(self, code: str, message: str, severity: str = "info") -> None:
        self.out(bus.EVENT, bus.Event(code, severity, message, t=self.core.t,
                                      station_time=self.clock.now(), wall_time=time.time()))

    def _monitor(self, tel: TelemetrySample) -> None:
        if tel.saturated:
            if self._saturated_since is None:
                self._saturated_since = tel.t
        else:
            self._saturated_since = None
        sat = self._saturated_since is not None and tel.t - self._saturated_since >= SATURATION_ALARM_S
        self.alarms.set("thrusters_saturated", sat,
                        "thrusters at their limit: the controller cannot apply the wrench it wants")
        recent = time.time() - self.loop.stats.last_overrun_wall < 5.0
        self.alarms.set("loop_overrun", recent, "control loop missed its deadline")

    # --- views -----------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """What the commands set, right now: the server answers and reads from this."""
        core = self.core
        env = cast(SimulatedLink, self.link).environment.to_dict() if self.link.simulated else None
        return {
            "t": core.t,
            "armed": core.armed,
            "surfacing": core.surfacing,
            "modes": {"auto_depth": core.auto_depth, "auto_heading": core.auto_heading},
            "gains": core.gains.to_json(),
            "setpoint": {"depth_m": float(core.depth_ref.sample(core.t).pos),
                         "yaw_deg": to_deg(wrap_pi(core.yaw_ref.sample(core.t).pos))},
            "trajectory": self.trajectory(),
            "environment": env,
            "model": self.model_view,
            "model_overlay": self.model_overlay,  # as given: what a mission upload is checked on
        }

    def trajectory(self) -> dict[str, Any]:
        core = self.core
        out: dict[str, Any] = {"active": core.trajectory_active(), "elapsed_s": 0.0, "duration_s": 0.0,
               "depth_m": None, "yaw_deg": None, "t0": {}}
        axes: tuple[tuple[str, Setpoint | MinJerkTrajectory, Convert], ...] = (
            ("depth_m", core.depth_ref, float), ("yaw_deg", core.yaw_ref, to_deg))
        for key, ref, conv in axes:
            if isinstance(ref, MinJerkTrajectory):
                out[key] = ref.shown(conv)
                out["duration_s"] = max(out["duration_s"], ref.duration)
                out["elapsed_s"] = max(out["elapsed_s"], min(core.t - ref.t0, ref.duration))
                out["t0"][key] = ref.t0
        return out

    def status(self, window_ticks: int | None = None, *, raw: bool = False) -> dict[str, Any]:
        """The control side's status. ``raw``: the loop's timing as the samples since the last
        raw status (:meth:`LoopStats.take_new`), for the server to compute the percentiles."""
        loop, link = self.loop, self.link
        st = loop.stats.take_new() if raw else loop.stats.summary(window_ticks)
        st["rate_hz"] = loop.rate_hz
        self.realtime.setdefault("telemetry_dropped", 0)
        return {
            "armed": self.core.armed,
            "modes": {"auto_depth": self.core.auto_depth, "auto_heading": self.core.auto_heading},
            "link": {"kind": link.kind, "ok": bool(link.ok) and self.failsafes.monitor.link_up,
                     **link.health()},
            "failsafe": self.failsafes.status(self.clock.now()),
            "loop": st,
            "time_scale": loop.time_scale,
            "t": self.core.t,
            "max_depth_m": self.core.max_depth_m,
            "floor_depth_m": self.core.floor_depth_m,
            "deepest_target_m": self.core.deepest_target_m,
            "simulated": bool(link.simulated),
            "process": {**self.realtime, "pid": os.getpid(), "status_queries": self.status_queries},
            "state": self.state(),
            "last_telemetry": None if self.core.last is None else self.core.last.to_dict(),
        }

    def describe(self) -> dict[str, Any]:
        """What a dive's metadata says about the flight (vehicle, link, rate, limits)."""
        return {"vehicle": self.vehicle.name, "link": self.link.kind, "simulated": bool(self.link.simulated),
                "rate_hz": self.loop.rate_hz, "time_scale": self.loop.time_scale,
                "max_depth_m": self.core.max_depth_m}
