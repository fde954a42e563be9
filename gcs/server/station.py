"""The station's server side, wired in one place: the bus and everything that subscribes to it.

Read this constructor to see the whole station. The flight (:mod:`gcs.flight.flight`: core, link,
loop, failsafes) is reached only through a control port (:mod:`gcs.server.control_port`), in a control
process of its own or in this process; what it produces arrives in :meth:`Station.flight_output`
and is published on the bus (:mod:`gcs.shared.bus`), where each consumer subscribes:

====================  ==========================================================
topic                 subscribers
====================  ==========================================================
telemetry             recorder, mission runner, chart history; while live, becomes ``shown``
shown                 websocket hub, 3D view (live samples, or the replayed dive)
command               recorder (commands, gains, disturbances channels), mission runner
event                 event log (``events``), recorder, mission runner (pre-emption)
mission               recorder (the ``/mission`` channel)
alarm                 recorder
status, link_state    the status mirror of the control port
====================  ==========================================================

Commands enter through :meth:`Station.command`: the replay veto and the control lease are
checked here, then the control loop applies the command and answers.
"""

from __future__ import annotations

import asyncio
import json
import logging
import time

import numpy as np

from gcs.control.gains import load_gains
from gcs.flight import commands as cmd
from gcs.flight.build import build_flight
from gcs.mission.runner import MissionRunner
from gcs.recording.attach import attach as attach_recording
from gcs.server.alarm_log import AlarmLog
from gcs.server.auth import ControlLease, Holder, LoginThrottle, Tokens
from gcs.server.config import StationConfig
from gcs.server.control_port import InProcessControl
from gcs.server.history import LiveHistory
from gcs.server.hub import TelemetryHub
from gcs.shared import bus
from gcs.shared.alarms import Alarms
from gcs.shared.clock import WallClock
from gcs.shared.errors import Conflict
from gcs.shared.telemetry import TelemetrySample
from sim.errors import RangeError
from sim.vehicle import Vehicle, load_vehicle

log = logging.getLogger(__name__)


class RefusedInReplay(RangeError):
    def __init__(self, name: str):
        super().__init__("type", name, "live mode",
                         f"{name}: commands are refused during replay; return to live first")


REPLAY_REFUSAL = ("the station is replaying a recorded dive: commands are refused; "
                  "DELETE /api/v1/replay returns to live")


class Station:
    MAX_EVENTS = 10_000
    #: Events of pilots coming and going: the log keeps at most MAX_CONNECTION_EVENTS of them and
    #: drops them first, so reconnecting dashboards never push failsafe, alarm and link events out.
    CONNECTION_EVENTS = frozenset({"control_taken", "control_released", "pilot_connection_dropped",
                                   "pilot_connection_resumed"})
    MAX_CONNECTION_EVENTS = 500

    def __init__(self, vehicle: Vehicle | str = "l2rov", *, config: StationConfig | None = None,
                 link=None, clock=None, view=None, tokens: Tokens | None = None, port=None,
                 **options):
        """``config`` (or, for tests, its fields as keyword arguments: ``rate_hz``,
        ``time_scale``, ``seed``, ``initial_depth_m``, ``failsafe``, ``recordings``) says what to
        fly. Without ``port`` the flight runs in this process on ``clock`` (and ``link``, when
        given); ``gcs run`` passes the port of its control process."""
        name = vehicle if isinstance(vehicle, str) else vehicle.name
        config = config or StationConfig(vehicle=name, **options)
        self.config = config
        self.vehicle = load_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
        self.clock = clock or WallClock()
        self.bus = bus.Bus()
        self.alarms = Alarms(on_change=lambda action, a: self.bus.publish(bus.ALARM, (action, a)))
        #: what happened, oldest first: Event.to_json() dicts with their id
        self.events: list[dict] = []
        self._connection_events = 0  # how many of them are CONNECTION_EVENTS
        self.last_telemetry: TelemetrySample | None = None
        # access control (gcs/server/auth.py): the pilot and observer tokens, the one-pilot lease, and
        # the open dashboard websockets (client id -> gcs.server.api.ws.WsClient) to tell of changes
        self.tokens = tokens or Tokens.create()
        self.throttle = LoginThrottle()
        self.lease = ControlLease(clock=self.clock.now)
        self.lease.listeners.append(self._control_changed)
        self.ws_clients: dict = {}
        #: called first when the station stops (e.g. the tuning jobs' worker processes)
        self.on_stop: list = []
        #: each open websocket's REST credential (its hello's client_secret) -> its client id
        self.ws_secrets: dict[str, str] = {}
        #: pilot dashboards whose websocket dropped while holding control: secret -> WsClient
        self.ws_away: dict = {}
        if port is None:
            flight = build_flight(config.flight_part(), self.clock, self.flight_output, link=link,
                                  vehicle=self.vehicle)
            port = InProcessControl(flight)
        self.port = port
        port.out = self.flight_output
        self.hub = TelemetryHub()
        self.view = view
        self.foxglove = None
        if config.foxglove_port is not None:
            from gcs.server.foxglove import Foxglove  # the SDK loads only where Foxglove is served

            self.foxglove = Foxglove(self, config.host, config.foxglove_port)
        self._status_cache: tuple[float, str] | None = None
        self._shown_t = 0.0  # the newest sample shown live (a smaller one: time started again)

        # --- the wiring: every subscriber of the bus, in one place -------------------------
        self.recording = attach_recording(self, config.recordings)
        self.replayer = self.recording.replayer
        self.bus.subscribe(bus.TELEMETRY, self._show_live)
        self.history = LiveHistory()  # what a dashboard that opens draws at once (gcs/server/history.py)
        self.bus.subscribe(bus.TELEMETRY, self.history.on_telemetry)
        self.bus.subscribe(bus.SHOWN, self._to_dashboards)
        if view is not None:
            self.bus.subscribe(bus.SHOWN, lambda shown: view.update(shown.data))
        self.bus.subscribe(bus.EVENT, self._log_event)
        self.bus.subscribe(bus.LINK_STATE, self._control_link)
        # the alarm panel: stays until acknowledged (gcs/server/alarm_log.py)
        self.alarm_log = AlarmLog(vehicle_time=self.vehicle_time)
        self.bus.subscribe(bus.ALARM, self.alarm_log.on_alarm)
        self.recording.subscribe(self.bus)
        # missions the station flies itself (gcs/mission): telemetry, commands, events in
        self.missions = MissionRunner(self)

    # --- the single-process station's parts (tests, --single-process) ------------------------
    @property
    def flight(self):
        return self.port.flight

    @property
    def core(self):
        return self.port.flight.core

    @property
    def loop(self):
        return self.port.flight.loop

    @property
    def link(self):
        return self.port.flight.link

    @property
    def failsafes(self):
        return self.port.flight.failsafes

    @property
    def replay(self):
        """The replay session on show, or None when live."""
        return self.replayer.session

    # --- life cycle ----------------------------------------------------------------------------
    async def start(self) -> None:
        self.bus.bind(asyncio.get_running_loop())
        await self.port.start()
        if self.foxglove is not None:
            await self.foxglove.start()
        self._presence()
        await self.replayer.started()

    async def stop(self) -> None:
        """Neutral thrust first, then stop the loop and the viewers."""
        await self.missions.stop()
        await self.port.stop()
        for fn in self.on_stop:
            fn()
        log.info("neutral thrust commanded; stopping")
        if self.foxglove is not None:
            await self.foxglove.stop()
        await self.replayer.stop()
        await asyncio.to_thread(self.recording.close)
        if self.view is not None:
            self.view.close()

    # --- what the flight sends ---------------------------------------------------------------
    def flight_output(self, topic: str, payload) -> None:
        """Everything the control side produces comes through here, in the order produced."""
        if topic == bus.TELEMETRY:
            self.last_telemetry = payload
            self.lease.current()  # a REST holder's lease may have run out: tell the flight
        elif topic == bus.ALARM:  # mirrored into the station's alarms, which publish it
            action, a = payload
            if action == "raised":
                self.alarms.raise_(a.code, a.message, a.severity, since=a.since)
            else:
                self.alarms.clear(a.code)
            return
        elif topic == bus.EVENT:
            self._store_event(payload)
            return
        self.bus.publish(topic, payload)

    def vehicle_time(self) -> float:
        """The vehicle time of the newest sample (0 before the first)."""
        return self.last_telemetry.t if self.last_telemetry is not None else 0.0

    def record_event(self, code: str, message: str, severity: str = "info") -> dict:
        """An event of the station itself (control lease, recording...)."""
        t = self.vehicle_time()
        return self._store_event(bus.Event(code, severity, message, t=t, station_time=self.clock.now(),
                                           wall_time=time.time()))

    def _store_event(self, e: bus.Event) -> dict:
        e = bus.Event(e.code, e.severity, e.message, e.t, e.station_time, e.wall_time,
                      id=(self.events[-1]["id"] + 1) if self.events else 1)
        self.events.append(e.to_json())
        if e.code in self.CONNECTION_EVENTS:
            self._connection_events += 1
        if self._connection_events > self.MAX_CONNECTION_EVENTS or (
                len(self.events) > self.MAX_EVENTS and self._connection_events > 0):
            i = next(i for i, x in enumerate(self.events) if x["code"] in self.CONNECTION_EVENTS)
            del self.events[i]
            self._connection_events -= 1
        if len(self.events) > self.MAX_EVENTS:
            del self.events[: len(self.events) - self.MAX_EVENTS]
        self.bus.publish(bus.EVENT, e)
        return self.events[-1]

    @staticmethod
    def _log_event(e: bus.Event) -> None:
        (log.warning if e.severity != "info" else log.info)("event %s: %s", e.code, e.message)

    def _show_live(self, tel: TelemetrySample) -> None:
        if self.replay is not None:  # the dashboard is shown a recorded dive instead
            return
        data = tel.to_dict()
        back = tel.t < self._shown_t  # a control process started afresh: its time starts again
        self._shown_t = tel.t
        self.bus.publish(bus.SHOWN, bus.Shown(tel.t, json.dumps({"type": "telemetry", "data": data}), data,
                                              rewound=back))

    def _to_dashboards(self, shown: bus.Shown) -> None:
        if shown.rewound:
            self.hub.reset_decimation()
        self.hub.publish(shown.t, shown.text)

    # --- commands ------------------------------------------------------------------------------
    async def command(self, command: cmd.Command, *, client_id: str | None = None, name: str | None = None,
                      via: str = "rest", source: str | None = None) -> dict:
        """Check, then have the control loop apply ``command``; returns the control state after
        it. Raises LeaseConflict (409), RefusedInReplay (422) / Conflict (409) / Unavailable (503). ``source``
        is what the dive records (default: ``websocket`` or ``api`` after ``via``)."""
        source = source or ("websocket" if via == "websocket" else "api")
        try:
            self.gate(command, client_id=client_id, name=name, via=via)
            answer = await self.port.call(command, source=source)
        except Exception as exc:
            self._tell_dashboard(client_id, command, "refused", str(getattr(exc, "detail", None) or exc))
            raise
        self._tell_dashboard(client_id, command, "accepted", None)
        self._status_cache = None  # the dashboards' next status shows what the command did
        return answer

    def _tell_dashboard(self, client_id: str | None, command: cmd.Command, result: str, detail) -> None:
        """A REST command sent with a dashboard's secret: that dashboard hears of it, whatever
        the outcome (someone else holding its secret cannot act unseen)."""
        client = self.ws_clients.get(client_id) if client_id is not None else None
        if client is not None:
            client.send({"type": "command", "via": "rest", "command": command.name, "result": result,
                         "detail": detail})

    def client_by_secret(self, secret: str) -> str | None:
        """The client id of the open websocket given ``secret`` in its hello, or None."""
        return self.ws_secrets.get(secret)

    def impostor(self, value: str, address: str) -> None:
        """A REST request presented an X-GCS-Client that is no live secret (it was refused). If
        the value is a dashboard's public id, that dashboard is told someone tried to act as it."""
        log.warning("refused a request from %s: X-GCS-Client is not a client secret", address)
        client = self.ws_clients.get(value)
        if client is not None:
            client.send({"type": "command", "via": "rest", "command": None, "result": "refused",
                         "detail": f"a request from {address} tried to act as this dashboard with its "
                                   "public client id and was refused"})

    def send(self, command: cmd.Command, *, client_id: str, name: str, via: str = "websocket", reply=None) -> None:
        """Like :meth:`command` but without waiting (pilot input at the stick's rate)."""
        self.gate(command, client_id=client_id, name=name, via=via)
        self.port.submit(command, source=via if via == "websocket" else "api", reply=reply)

    def gate(self, command: cmd.Command, *, client_id, name, via) -> None:
        if self.replay is not None and not command.in_replay:
            if via == "websocket":
                raise RefusedInReplay(command.name)
            raise Conflict(REPLAY_REFUSAL)
        if command.needs_control and client_id is not None:
            self.lease.check(client_id, name or client_id, via)

    def lease_command(self, command: cmd.Command) -> None:
        """Take or release control (the lease lives here); recorded like any command."""
        if isinstance(command, cmd.TakeControl):
            self.lease.take(command.client_id, command.who, "websocket" if command.client_id in self.ws_clients
                            else "rest")
        elif isinstance(command, cmd.ReleaseControl):
            self.lease.release(command.client_id)
        t = self.vehicle_time()
        self.bus.publish(bus.COMMAND, bus.AcceptedCommand(t, command.name, command.args(), "api"))

    def _control_link(self, state: dict) -> None:
        """The control process went away or came back: the pilot must know at once.

        Lost: the event goes into the dive, then the dive is closed (what the vehicle did from
        here is unknown to the station), and every report says so (see :meth:`status`). Back (a
        fresh control process the port started): disarmed, given the gains the lost one flew
        with (a pilot's live tuning is not lost with it), and told of the pilot's presence."""
        self._status_cache = None
        if state["up"]:
            self.alarms.clear("control_lost")
            if state.get("restarted"):
                self.last_telemetry = None  # the dead process's last sample says nothing of now
                self._restore_gains(state.get("gains"))
                self.record_event("control_restarted", (
                    f"control process restarted (pid {state['pid']}, {state['down_s']:.1f} s after pid "
                    f"{state['old_pid']} was lost): disarmed, neutral thrust, the gains it had; arm again to fly"),
                    "warning")
            self._presence()
            return
        self.alarms.raise_("control_lost", "the control process is gone: the vehicle is not controlled "
                           "(its link's own watchdog stops the thrusters); restarting it", "critical")
        if "retry_in_s" in state:
            self.record_event("control_restart_failed", f"{state['why']}; trying again in "
                              f"{state['retry_in_s']:g} s", "critical")
            return
        self.record_event("control_lost", f"control process {state.get('pid')} lost: {state.get('why')}",
                          "critical")
        if self.recording.recorder is not None:
            self.recording.recorder.end_dive()

    def _restore_gains(self, gains: dict | None) -> None:
        if not gains or gains == (self.state() or {}).get("gains"):
            return
        g = load_gains(gains)
        # answered like any command, so the state mirror shows them as soon as they apply
        self.port.submit(cmd.SetGains(depth=g.depth, yaw=g.yaw), source="station", reply=lambda r: None)

    def recording_risk(self) -> str | None:
        """Why the dive an arm would start may not be recorded (None: nothing known against it).
        Read before the arm: the dive's start, in the recorder's thread, then rewrites the
        recorder's error in its own words, and the pilot must get the same answer however soon
        that thread runs."""
        r = self.recording.recorder
        return r.arm_warning() if r is not None else None

    def arm_warnings(self, why: str | None) -> list[str]:
        """What the pilot who just armed must know that does not stop the flight (``why``, from
        :meth:`recording_risk` before the arm); each one is also an event."""
        if why is None:
            return []
        self.record_event("recording_at_risk", why, "warning")
        return [why]

    # --- pilots --------------------------------------------------------------------------------
    def pilot_connected(self) -> bool:
        """The one definition of "a pilot is connected": someone holds the control lease (a
        pilot's dashboard websocket, or a script that keeps commanding), or a mission flies
        (gcs/mission: it is somebody in charge). Observers do not count."""
        return self.lease.present() or self.missions.flying

    def control_state(self, client_id: str | None = None) -> dict:
        h = self.lease.current()
        return {"holder": h.to_json() if h else None,
                "you_hold": bool(h and client_id is not None and h.client_id == client_id)}

    def _presence(self) -> None:
        h = self.lease.holder  # not current(): this runs inside the lease's own listeners
        connected = (h is not None and h.away_since is None) or self.missions.flying
        self.port.submit(cmd.PilotPresence(connected=connected), source="station")

    # --- dashboards whose websocket dropped ------------------------------------------------------
    def ws_dropped(self, client, secret: str) -> bool:
        """A pilot dashboard's websocket dropped without closing. If it held control, it is kept
        away (its id, secret and lease) for the lease's grace, for the same page to resume; True
        then. Otherwise (False) the caller forgets it as for any close."""
        if not self.lease.away(client.client_id):
            return False
        self.ws_away[secret] = client
        self._presence()
        self.record_event("pilot_connection_dropped",
                          f"{client.name}'s connection dropped: control kept for it "
                          f"{self.lease.away_grace_s:g} s", "warning")
        for cid, other in list(self.ws_clients.items()):
            if cid != client.client_id:
                other.send({"type": "control", **self.control_state(cid)})
        return True

    def ws_resume(self, secret: str | None, role):
        """The dropped dashboard whose secret this is, back in time with the same role (its
        ``WsClient``, taken out of the away list), or None: a new dashboard."""
        client = self.ws_away.get(secret) if secret else None
        if client is None or client.role is not role or not self.lease.holds(client.client_id):
            return None
        del self.ws_away[secret]
        self.lease.back(client.client_id)
        self._presence()
        self.record_event("pilot_connection_resumed", f"{client.name} is back, holding control")
        return client

    def _forget_away(self, old: Holder | None) -> None:
        """The lease moved on from a dropped dashboard: it is gone for good."""
        if old is None or old.away_since is None:
            return
        for secret, client in list(self.ws_away.items()):
            if client.client_id == old.client_id:
                del self.ws_away[secret]
                self.ws_secrets.pop(secret, None)
                self.ws_clients.pop(client.client_id, None)

    def presence_changed(self) -> None:
        """A mission started or ended: tell the no-pilot failsafe."""
        self._presence()

    def _control_changed(self, old: Holder | None, new: Holder | None) -> None:
        """Tell the flight (the no-pilot failsafe) and every dashboard at once, and log it."""
        self._forget_away(old)
        self._presence()
        for cid, client in list(self.ws_clients.items()):
            client.send({"type": "control", **self.control_state(cid)})
        if new is None:
            self.record_event("control_released", f"{old.name} no longer holds control")
        else:
            who = f" from {old.name}" if old is not None else ""
            self.record_event("control_taken", f"{new.name} ({new.via}) holds control{who}")

    # --- views ---------------------------------------------------------------------------------
    def state(self) -> dict:
        """The control state (modes, gains, set-point, trajectory...) as of the last command."""
        return self.port.state()

    def status(self, flight_status: dict | None = None) -> dict:
        f = dict(flight_status or self.port.status())
        if self.last_telemetry is not None:
            f["t"] = max(f.get("t", 0.0), self.last_telemetry.t)
        state = self.state() or f.get("state") or {}
        f.pop("state", None)
        for k in ("armed", "modes"):  # as of the last command answered, not the last status sent
            if k in state:
                f[k] = state[k]
        if not self.port.up:  # what the loop last said is no longer true: nobody knows
            f["armed"] = None
            f["link"] = {**(f.get("link") or {}), "ok": False,
                         "problem": "the control process is gone: nothing is known of the vehicle"}
        f.pop("last_telemetry", None)
        process = f.pop("process", {})
        return {
            **f,
            "realtime": bool(process.get("realtime")),
            "pilot_connected": self.pilot_connected(),
            "control": {"holder": self.control_state()["holder"]},
            "control_process": {**process, **self.port.describe()},
            "alarms": [a.to_json() for a in self.alarms.active()],
            "alarm_panel": self.alarm_log.panel(),
            "vehicle": self.vehicle.name,
            "viser_port": self.view.port if self.view is not None else None,
            "foxglove": None if self.foxglove is None else self.foxglove.describe(),
            "clients": len(self.hub.subscribers),
            "telemetry_dropped": sum(s.dropped for s in self.hub.subscribers),
            "mode": "live" if self.replay is None else "replay",
            "replay": None if self.replay is None else self.replay.state(),
            "recording": self.recording.status(),
            "mission": None if self.missions.current is None else self.missions.current.brief(),
        }

    def status_message(self, max_age_s: float = 0.5) -> str:
        """The websocket's status message, computed at most every ``max_age_s`` for all clients
        together (twenty dashboards must not mean twenty percentile computations a second)."""
        now = time.monotonic()
        if self._status_cache is None or now - self._status_cache[0] > max_age_s:
            self._status_cache = (now, json.dumps({"type": "status", "data": self.status()}))
        return self._status_cache[1]

    def modes(self) -> dict:
        return self.state()["modes"]

    def _now_t(self) -> float:
        """Vehicle time of the newest thing known: the last telemetry or the last answer."""
        tel = self.last_telemetry
        return max(self.state().get("t", 0.0), tel.t if tel is not None else 0.0)

    def setpoint(self) -> dict:
        """The references now: the last tick's, unless a command changed them since."""
        tel, state = self.last_telemetry, self.state()
        if tel is not None and tel.t > state.get("t", 0.0):
            return {"depth_m": tel.depth_ref_m, "yaw_deg": tel.yaw_ref_deg}
        return state["setpoint"]

    def trajectory(self, tr: dict | None = None) -> dict:
        """The trajectory in effect (as last answered), its progress at the newest time known, and
        the vehicle time each axis's trajectory started at (``started_t``: a script measures its
        window from there, not from when it sent the command)."""
        tr = dict(tr or self.state()["trajectory"])
        for key in ("depth_m", "yaw_deg"):  # the flight's waypoint arrays, as JSON lists
            if isinstance(tr.get(key), np.ndarray):
                tr[key] = tr[key].tolist()
        t0 = tr.pop("t0", {})
        if t0:
            tr["started_t"] = dict(t0)
            now = self._now_t()
            tr["elapsed_s"] = max(min(now - t, tr["duration_s"]) for t in t0.values())
            tr["active"] = tr["elapsed_s"] < tr["duration_s"]
        return tr

    def describe(self) -> dict:
        """The dive metadata, read when a dive starts."""
        s = self.state()
        out = {**self.port.describe_flight(), "gains": s["gains"]}
        if s.get("environment") is not None:
            out["environment"] = s["environment"]
        if s.get("model") is not None:
            out["model"] = s["model"]
        return out
