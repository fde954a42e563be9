"""The station: the control core, a vehicle link, the loop, the telemetry hub and the 3D view,
assembled once and shared by the REST API and the command line."""

from __future__ import annotations

import asyncio
import json
import logging
import time

from gcs.alarms import Alarms
from gcs.auth import ControlLease, Holder, LoginThrottle, Tokens
from gcs.clock import WallClock
from gcs.control.gains import PAPER_CASE2, GainSet
from gcs.core import StationCore
from gcs.failsafe import FailsafeConfig, StationFailsafes
from gcs.hub import TelemetryHub
from gcs.link.sim_link import SimLink
from gcs.loop import ControlLoop
from gcs.recording.attach import attach as attach_recording
from gcs.telemetry import TelemetrySample
from sim.simulator import DEFAULT_FLOOR_M
from sim.vehicle import Vehicle, load_vehicle

log = logging.getLogger(__name__)

SATURATION_ALARM_S = 1.0


class Station:
    def __init__(
        self,
        vehicle: Vehicle | str = "l2rov",
        *,
        rate_hz: float = 20.0,
        time_scale: float = 1.0,
        gains: GainSet = PAPER_CASE2,
        link=None,
        clock=None,
        view=None,
        seed: int = 0,
        initial_depth_m: float = 0.0,
        failsafe: FailsafeConfig | None = None,
        recordings=None,
        tokens: Tokens | None = None,
    ):
        self.vehicle = load_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
        failsafe = failsafe or FailsafeConfig()
        self.core = StationCore(self.vehicle, gains,
                                max_depth_m=failsafe.max_depth_for(self.vehicle.max_depth_m))
        self.clock = clock or WallClock()
        self.link = link or SimLink(self.vehicle, 1.0 / rate_hz, seed=seed,
                                    initial_depth_m=initial_depth_m)
        if not self.link.simulated and time_scale != 1.0:
            raise ValueError(f"time_scale = {time_scale}: only the simulator can run faster than real time")
        self.loop = ControlLoop(self.core, self.link, self.clock, rate_hz=rate_hz,
                                time_scale=time_scale)
        self.hub = TelemetryHub()
        self.alarms = Alarms()
        self.view = view
        self._task: asyncio.Task | None = None
        self._saturated_since: float | None = None
        self._status_cache: tuple[float, str] | None = None
        #: what happened, oldest first: {id, t, station_time, wall_time, code, severity, message};
        #: listeners are called with each new event, from the loop (see record_event)
        self.events: list[dict] = []
        self.event_listeners: list = []
        # access control (gcs/auth.py): the pilot and observer tokens, the one-pilot lease, and
        # the open dashboard websockets (client id -> gcs.api.ws.WsClient) to tell of changes
        self.tokens = tokens or Tokens.create()
        self.throttle = LoginThrottle()
        self.lease = ControlLease(clock=self.clock.now)
        self.lease.listeners.append(self._control_changed)
        self.ws_clients: dict = {}
        self.failsafes = StationFailsafes(self, failsafe)
        self.loop.subscribe(self._publish)
        self.loop.subscribe(self._monitor)
        if view is not None:
            self.loop.subscribe(lambda tel: self.replay is None and view.update(tel.to_dict()))
        # Dive recording and replay (gcs/recording): every armed period is recorded into the
        # folder `recordings` (None: not recorded); while a recorded dive is on show
        # (self.replay), live samples still fly and are recorded but are not shown.
        self.replay = None
        self.recording = attach_recording(self, recordings)

    # --- life cycle ------------------------------------------------------------------------
    async def start(self) -> None:
        self._task = asyncio.create_task(self.loop.run(), name="control-loop")
        self.failsafes.watchdog.start()
        await self.recording.replayer.started()

    async def stop(self) -> None:
        """Neutral thrust first, then stop the loop and the viewers."""
        self.failsafes.watchdog.stop()
        self.core.disarm()
        self.link.neutral()
        log.info("neutral thrust commanded; stopping")
        self.loop.stop()
        if self._task is not None:
            try:
                await asyncio.wait_for(self._task, timeout=1.0)
            except (TimeoutError, asyncio.CancelledError):
                self._task.cancel()
        await self.recording.replayer.stop()
        await asyncio.to_thread(self.recording.close)
        self.link.close()
        if self.view is not None:
            self.view.close()

    # --- events and pilots -------------------------------------------------------------------
    MAX_EVENTS = 10_000

    def record_event(self, code: str, message: str, severity: str = "info") -> dict:
        """Append an event to ``events`` and tell the listeners (a failing listener is logged)."""
        e = {"id": (self.events[-1]["id"] + 1) if self.events else 1, "t": self.core.t,
             "station_time": self.clock.now(), "wall_time": time.time(), "code": code,
             "severity": severity, "message": message}
        self.events.append(e)
        if len(self.events) > self.MAX_EVENTS:
            del self.events[: len(self.events) - self.MAX_EVENTS]
        (log.warning if severity != "info" else log.info)("event %s: %s", code, message)
        for fn in self.event_listeners:
            try:
                fn(e)
            except Exception:
                log.exception("event listener failed")
        return e

    def pilot_connected(self, now: float | None = None) -> bool:
        """The one definition of "a pilot is connected": someone holds the control lease (a
        pilot's dashboard websocket, or a script that keeps commanding). Observers do not count."""
        return self.lease.current() is not None

    def control_state(self, client_id: str | None = None) -> dict:
        h = self.lease.current()
        return {"holder": h.to_json() if h else None,
                "you_hold": bool(h and client_id is not None and h.client_id == client_id)}

    def _control_changed(self, old: Holder | None, new: Holder | None) -> None:
        """Tell every dashboard at once, and keep it in the event log."""
        for cid, client in list(self.ws_clients.items()):
            client.send({"type": "control", **self.control_state(cid)})
        if new is None:
            self.record_event("control_released", f"{old.name} no longer holds control")
        else:
            who = f" from {old.name}" if old is not None else ""
            self.record_event("control_taken", f"{new.name} ({new.via}) holds control{who}")

    # --- subscribers -------------------------------------------------------------------------
    def _publish(self, tel: TelemetrySample) -> None:
        if self.replay is not None:  # the dashboard is shown a recorded dive instead
            return
        self.hub.publish(tel.t, json.dumps({"type": "telemetry", "data": tel.to_dict()}))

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

    # --- views -------------------------------------------------------------------------------
    def status(self, window_ticks: int | None = None) -> dict:
        st = self.loop.stats.summary(window_ticks)
        st["rate_hz"] = self.loop.rate_hz
        return {
            "armed": self.core.armed,
            "modes": self.modes(),
            "link": {"kind": self.link.kind,
                     "ok": bool(self.link.ok) and self.failsafes.monitor.link_up,
                     **(self.link.health() if hasattr(self.link, "health") else {})},
            "failsafe": self.failsafes.status(self.clock.now()),
            "pilot_connected": self.pilot_connected(),
            "control": {"holder": self.control_state()["holder"]},
            "loop": st,
            "time_scale": self.loop.time_scale,
            "alarms": [a.to_json() for a in self.alarms.active()],
            "t": self.core.t,
            "vehicle": self.vehicle.name,
            "max_depth_m": self.core.max_depth_m,
            "floor_depth_m": DEFAULT_FLOOR_M if self.link.simulated else None,
            "simulated": bool(self.link.simulated),
            "viser_port": getattr(self.view, "port", None),
            "clients": len(self.hub.subscribers),
            "telemetry_dropped": sum(s.dropped for s in self.hub.subscribers),
            "mode": "live" if self.replay is None else "replay",
            "replay": None if self.replay is None else self.replay.state(),
            "recording": self.recording.status(),
        }

    def status_message(self, max_age_s: float = 0.5) -> str:
        """The websocket's status message, computed at most every ``max_age_s`` for all clients
        together (twenty dashboards must not mean twenty percentile computations a second)."""
        now = time.monotonic()
        if self._status_cache is None or now - self._status_cache[0] > max_age_s:
            self._status_cache = (now, json.dumps({"type": "status", "data": self.status()}))
        return self._status_cache[1]

    def modes(self) -> dict:
        return {"auto_depth": self.core.auto_depth, "auto_heading": self.core.auto_heading}

    def trajectory(self) -> dict:
        from gcs.control.reference import MinJerkTrajectory
        from gcs.units import to_deg

        out = {"active": self.core.trajectory_active(), "elapsed_s": 0.0, "duration_s": 0.0,
               "depth_m": None, "yaw_deg": None}
        for key, ref, conv in (("depth_m", self.core.depth_ref, float),
                               ("yaw_deg", self.core.yaw_ref, to_deg)):
            if isinstance(ref, MinJerkTrajectory):
                out[key] = [[t, conv(v)] for t, v in ref.points]
                out["duration_s"] = max(out["duration_s"], ref.duration)
                out["elapsed_s"] = max(out["elapsed_s"], min(self.core.t - ref.t0, ref.duration))
        return out
