"""The station's one bus: typed topics, one error policy, safe delivery from any thread.

Everything downstream of the control tick (the websocket hub, the 3D view, the recorder, the
event log, the alarm list) subscribes here, in one place (:mod:`gcs.server.station`), instead of each
component keeping its own listener list with its own idea of what a failing listener means.

The policy is the same for every topic: a subscriber that raises is logged with its topic and
counted, and the others still receive the message. Nothing a subscriber does can reach the
control output: in the two-process station the bus lives in the server process, and in the
single-process one the control loop hands its outputs over after the thrusters were commanded.

``publish`` runs the subscribers at once, on the caller's thread; producers that run off the
event loop's thread (the replay thread, a watchdog) use :meth:`Bus.publish_threadsafe`, which
hands the message to the event loop with ``call_soon_threadsafe``.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

log = logging.getLogger(__name__)

#: One telemetry sample per tick (:class:`gcs.shared.telemetry.TelemetrySample`).
TELEMETRY = "telemetry"
#: A command the control loop (or the server, for the control lease) accepted and applied:
#: :class:`AcceptedCommand`.
COMMAND = "command"
#: Something that happened (failsafes, link, station): :class:`Event`.
EVENT = "event"
#: An alarm raised or cleared: ``(action, gcs.shared.alarms.Alarm)`` with action "raised"/"cleared".
ALARM = "alarm"
#: The control side's status snapshot (dict, :meth:`gcs.flight.flight.Flight.status`).
STATUS = "status"
#: The control process attached or lost: dict ``{"up": bool, "why": str}``.
LINK_STATE = "link_state"
#: A sample the control process flew while no server was attached, handed to the next server
#: when it attaches (in order, before the live ones): recorded into the dive, not shown live.
TELEMETRY_ALONE = "telemetry_alone"

#: A mission's start, steps, pauses and end (dict; gcs.mission.runner), recorded in ``/mission``.
MISSION = "mission"

#: What the dashboards and the 3D view show: live telemetry, or a replayed dive (:class:`Shown`).
SHOWN = "shown"

TOPICS = (TELEMETRY, COMMAND, EVENT, ALARM, STATUS, LINK_STATE, SHOWN, MISSION, TELEMETRY_ALONE)
SEVERITIES = ("info", "warning", "critical")


@dataclass(frozen=True)
class Event:
    """One thing that happened, the same shape for failsafes, the station and the recording.

    ``t`` is vehicle time (s), ``station_time`` the station clock, ``wall_time`` Unix time;
    ``id`` is given by the station's event log when it stores the event.
    """

    code: str
    severity: str
    message: str
    t: float = 0.0
    station_time: float = 0.0
    wall_time: float = 0.0
    id: int = 0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class AcceptedCommand:
    """What the recorder and the event log see of a command once it took effect."""

    t: float  # vehicle time of the last tick before it was applied
    name: str  # e.g. "set_setpoint": stable, recorded in the dive files
    args: dict[str, Any]
    source: str  # "api", "websocket", "failsafe", "station", "mission"
    state: dict[str, Any] | None = None  # the control state right after it (gains, environment...)


@dataclass(frozen=True)
class Shown:
    """One sample on show, encoded once for every dashboard: ``text`` is the websocket message,
    ``data`` the sample for the 3D view; ``rewound`` says the position moved back (replay)."""

    t: float
    text: str
    data: dict[str, Any]
    rewound: bool = False


Subscriber = Callable[[object], None]


class Bus:
    def __init__(self) -> None:
        self._subs: dict[str, list[Subscriber]] = {t: [] for t in TOPICS}
        #: Failures per subscriber name, for the status and the tests.
        self.failures: dict[str, int] = {}
        self._aio: asyncio.AbstractEventLoop | None = None
        self._last_log = 0.0

    def subscribe(self, topic: str, fn: Subscriber) -> None:
        if topic not in self._subs:
            raise ValueError(f"topic = {topic!r}; allowed: {', '.join(TOPICS)}")
        self._subs[topic].append(fn)

    def publish(self, topic: str, payload: object) -> None:
        for fn in self._subs[topic]:
            try:
                fn(payload)
            except Exception:
                name = f"{topic}:{getattr(fn, '__qualname__', repr(fn))}"
                self.failures[name] = self.failures.get(name, 0) + 1
                now = time.monotonic()
                if now - self._last_log > 1.0:  # a subscriber failing every tick logs once a second
                    self._last_log = now
                    log.exception("bus subscriber %s failed (isolated; %d failures)", name,
                                  self.failures[name])

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        """The event loop that owns the subscribers (set when the station starts)."""
        self._aio = loop

    def publish_threadsafe(self, topic: str, payload: object) -> None:
        """Publish from any thread: delivered on the event loop's thread (or here, if none)."""
        aio = self._aio
        if aio is None:
            self.publish(topic, payload)
        elif not aio.is_closed():
            aio.call_soon_threadsafe(self.publish, topic, payload)
