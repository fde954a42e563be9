"""Recording and replay of a station: which bus messages become which dive channels.

:func:`attach` builds the recorder, the dive library and the replay controller for a station;
:meth:`DiveRecording.subscribe` puts the recorder on the station's bus (gcs.server.station wires it):
every telemetry sample, every accepted command (``/commands``; gains and disturbances also go
to their own channels), every event, every alarm raised or cleared, and what missions did
(``/mission``). A command is recorded
because it was published, whatever its class: nothing here lists commands.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gcs.recording import schemas
from gcs.recording.library import DiveLibrary
from gcs.recording.replay import ReplayController
from gcs.recording.writer import Recorder
from gcs.scene.geometry import ViewGeometry
from gcs.shared import bus

#: Commands whose effect also has a channel of its own, and which part of the state it shows.
STATE_CHANNELS = {"set_gains": (schemas.GAINS, "gains"), "apply_preset": (schemas.GAINS, "gains"),
                  "set_environment": (schemas.DISTURBANCE, "environment"),
                  "set_model": (schemas.MODEL, "model")}


@dataclass
class DiveRecording:
    recorder: Recorder | None
    library: DiveLibrary | None
    replayer: ReplayController

    def status(self) -> dict | None:
        return None if self.recorder is None else self.recorder.status()

    def close(self) -> None:
        """Stop recording (blocking: run it off the event loop)."""
        if self.recorder is not None:
            self.recorder.close()

    def subscribe(self, b: bus.Bus) -> None:
        r = self.recorder
        if r is None:
            return
        b.subscribe(bus.TELEMETRY, r.on_tick)
        b.subscribe(bus.TELEMETRY_ALONE, r.on_tick)  # flown while no server was attached
        subscribe_channels(b, r.note, lambda: self.now())

    now = staticmethod(lambda: 0.0)


def subscribe_channels(b: bus.Bus, note: Callable[[str, dict], None], now: Callable[[], float]) -> None:
    """Put ``note(channel, message)`` on the bus for every dive channel but the telemetry: each
    accepted command (and, for those in STATE_CHANNELS, the state it set), event, alarm raised
    or cleared, and what missions did. The recorder and the live Foxglove bridge both take the
    dive's channels from here, so a dive and the live bridge carry the same messages. ``now``:
    the vehicle time of the newest sample (alarms carry none of their own)."""
    b.subscribe(bus.COMMAND, lambda c: command_messages(note, c))
    b.subscribe(bus.EVENT, lambda e: note(schemas.EVENTS, {
        "t": e.t, "kind": e.code, "severity": e.severity, "message": e.message,
        "data": schemas.jsonable(e.to_json())}))
    b.subscribe(bus.ALARM, lambda m: note(schemas.ALARMS, {
        "t": now(), "event": m[0], "code": m[1].code, "severity": m[1].severity,
        "message": m[1].message}))
    b.subscribe(bus.MISSION, lambda m: note(schemas.MISSION, m))


def command_messages(note: Callable[[str, dict], None], c: bus.AcceptedCommand) -> None:
    """An accepted command on ``/commands``, and the state it set on its own channel."""
    note(schemas.COMMANDS, {"t": c.t, "command": c.name, "args": schemas.jsonable(c.args), "source": c.source})
    channel = STATE_CHANNELS.get(c.name)
    if channel is not None and c.state is not None and c.state.get(channel[1]) is not None:
        note(channel[0], {"t": c.t, "source": "command", **schemas.jsonable(c.state[channel[1]])})


def attach(station, recordings: Path | str | None) -> DiveRecording:
    recorder = library = None
    if recordings is not None:
        recorder = Recorder(recordings, station.describe, alarms=station.alarms,
                            geometry=ViewGeometry.from_vehicle(station.vehicle))
        library = DiveLibrary(recordings, recorder)
        library.recover_all()  # each salvage is logged with what was kept and lost
    rec = DiveRecording(recorder, library, ReplayController(station, library))
    rec.now = lambda: station.last_telemetry.t if station.last_telemetry is not None else 0.0
    return rec
