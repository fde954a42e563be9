"""Wiring recording and replay into a station: which station events become which messages.

:func:`attach` is called once by :class:`gcs.station.Station` and returns the pieces it keeps
(:class:`DiveRecording`). It subscribes the recorder to the loop (every tick), to the alarms
(raised and cleared), to the station's events (``station.event_listeners``: failsafes and
other things the station did, each a dict with ``t, code, severity, message``), and to the
command log, which it installs on the core and the link.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from gcs.recording import schemas
from gcs.recording.commands import CORE_COMMANDS, LINK_COMMANDS, CommandLog
from gcs.recording.library import DiveLibrary
from gcs.recording.replay import ReplayController
from gcs.recording.writer import Recorder
from sim.errors import RangeError

log = logging.getLogger(__name__)


class RefusedInReplay(RangeError):
    def __init__(self, name: str):
        super().__init__("type", name, "live mode",
                         f"{name}: commands are refused during replay; return to live first")


@dataclass
class DiveRecording:
    commands: CommandLog
    recorder: Recorder | None
    library: DiveLibrary | None
    replayer: ReplayController

    def status(self) -> dict | None:
        return None if self.recorder is None else self.recorder.status()

    def close(self) -> None:
        """Stop replay and recording (blocking: run it off the event loop)."""
        if self.recorder is not None:
            self.recorder.close()


def describe(station) -> dict:
    """The dive metadata, read when a dive starts (on the loop's side, so it is cheap)."""
    out = {
        "vehicle": station.vehicle.name,
        "link": station.link.kind,
        "simulated": bool(station.link.simulated),
        "rate_hz": station.loop.rate_hz,
        "time_scale": station.loop.time_scale,
        "max_depth_m": station.core.max_depth_m,
        "gains": station.core.gains.to_json(),
    }
    env = getattr(station.link, "environment", None)
    if env is not None:
        out["environment"] = env.to_dict()
    return out


def attach(station, recordings: Path | str | None) -> DiveRecording:
    commands = CommandLog()
    commands.watch(station.core, CORE_COMMANDS)
    commands.watch(station.link, LINK_COMMANDS)

    def refuse(name: str) -> None:
        # HTTP commands are refused before they get here (gcs.api.replay); pilot input comes
        # over the websocket, so it is stopped here. Disarm always goes through.
        if station.replay is not None and name == "set_pilot_input":
            raise RefusedInReplay(name)

    commands.refuse = refuse
    recorder = library = None
    if recordings is not None:
        recorder = Recorder(recordings, lambda: describe(station), alarms=station.alarms)
        library = DiveLibrary(recordings, recorder)
        for rid in library.recover_all():
            log.warning("dive %s was not closed properly and has been recovered", rid)
        station.loop.subscribe(recorder.on_tick)
        _feed(station, commands, recorder)
    return DiveRecording(commands, recorder, library, ReplayController(station, library))


def _feed(station, commands: CommandLog, recorder: Recorder) -> None:
    def now() -> float:
        return station.core.t

    def on_command(name: str, args: dict) -> None:
        args = {k: v for k, v in args.items() if k not in ("self", "now")}
        if name == "set_gains":
            recorder.note(schemas.GAINS, {"t": now(), "source": "command",
                                          **schemas.jsonable(args.get("gains"))})
        elif name == "set_environment":
            recorder.note(schemas.DISTURBANCE, {"t": now(), "source": "command",
                                                **schemas.jsonable(args.get("env"))})
        else:
            recorder.note(schemas.COMMANDS, {"t": now(), "command": name, "args": schemas.jsonable(args)})

    def on_alarm(event: str, alarm) -> None:
        recorder.note(schemas.ALARMS, {"t": now(), "event": event, "code": alarm.code,
                                       "severity": alarm.severity, "message": alarm.message})

    def on_event(event) -> None:
        data = schemas.jsonable(event)
        if not isinstance(data, dict):
            data = {"value": data}
        kind = str(data.get("code") or data.get("kind") or "event")
        t = data.get("t")
        recorder.note(schemas.EVENTS, {"t": t if isinstance(t, (int, float)) else now(), "kind": kind,
                                       "severity": str(data.get("severity", "info")),
                                       "message": str(data.get("message") or kind), "data": data})

    commands.listeners.append(on_command)
    station.alarms.listeners.append(on_alarm)
    listeners = getattr(station, "event_listeners", None)
    if isinstance(listeners, list):
        listeners.append(on_event)
