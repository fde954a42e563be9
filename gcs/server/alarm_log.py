"""What the alarm panel shows: alarms that stay until a pilot acknowledges them, and their history.

:class:`gcs.shared.alarms.Alarms` lists what is active *now*; a critical alarm that lasted five seconds
(a loop stall, a short link loss) is gone from it before a busy pilot looks. :class:`AlarmLog`
subscribes to the alarm topic of the bus and keeps, for the panel:

- every active alarm, with whether it has been acknowledged;
- every critical alarm that cleared but has not been acknowledged yet (it stays until it is);
- the history of raises, clears and acknowledgements, oldest first, numbered so a dashboard
  asks only for what it has not seen.

Every raise, clear and acknowledgement carries the vehicle time (``t``, ``cleared_t``) beside the
wall clock (``since``, ``cleared_at``, ``wall_time``): the dashboard shows vehicle time, the one
time base of its charts and events, with the wall clock on hover. An alarm has no vehicle time of
its own (the control process raises it on wall time), so the log stamps each with the vehicle
time of the newest sample the station has when it hears of it: within a tick of the raise.

An acknowledgement is the station's, not one dashboard's, so observers see the same list (they
cannot acknowledge: the API refuses them as any other command). A critical alarm raised again
after it was acknowledged needs acknowledging again.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from gcs.shared.alarms import Alarm


@dataclass
class PanelEntry:
    code: str
    severity: str
    message: str
    since: float  # wall clock, s
    t: float = 0.0  # vehicle time, s
    active: bool = True
    acknowledged: bool = False
    cleared_at: float | None = None
    cleared_t: float | None = None
    acknowledged_by: str | None = None

    def to_json(self) -> dict:
        return {"code": self.code, "severity": self.severity, "message": self.message,
                "since": self.since, "t": self.t, "active": self.active, "acknowledged": self.acknowledged,
                "cleared_at": self.cleared_at, "cleared_t": self.cleared_t,
                "acknowledged_by": self.acknowledged_by,
                "needs_ack": self.severity == "critical" and not self.acknowledged}


class AlarmLog:
    HISTORY = 2000

    def __init__(self, clock=time.time, vehicle_time: Callable[[], float] = lambda: 0.0):
        """``clock``: the wall clock; ``vehicle_time``: the vehicle time now (the station's
        newest sample)."""
        self.clock = clock
        self.vehicle_time = vehicle_time
        self.entries: dict[str, PanelEntry] = {}
        self.history: deque[dict] = deque(maxlen=self.HISTORY)
        self._next_id = 1

    def on_alarm(self, payload) -> None:
        """Bus subscriber of the alarm topic: ``(action, Alarm)``."""
        action, a = payload
        if action == "raised":
            self._raised(a)
        else:
            self._cleared(a)

    def _raised(self, a: Alarm) -> None:
        e = self.entries.get(a.code)
        if e is None or not e.active:  # new, or back after it cleared: acknowledge it again
            e = PanelEntry(a.code, a.severity, a.message, a.since, self.vehicle_time())
            self.entries[a.code] = e
        else:  # the same alarm with a new message or severity
            if a.severity == "critical" and e.severity != "critical":
                e.acknowledged = False
            e.severity, e.message = a.severity, a.message
        self._note("raised", e)

    def _cleared(self, a: Alarm) -> None:
        e = self.entries.get(a.code)
        if e is None:
            return
        e.active, e.cleared_at, e.cleared_t = False, self.clock(), self.vehicle_time()
        self._note("cleared", e)
        if e.severity != "critical" or e.acknowledged:
            del self.entries[a.code]

    def acknowledge(self, code: str | None, who: str) -> list[str]:
        """Acknowledge one alarm (``code``) or all (``None``); returns the codes acknowledged.
        A cleared one leaves the panel; an active one stays, marked acknowledged."""
        codes = [c for c, e in self.entries.items() if not e.acknowledged and (code is None or c == code)]
        for c in codes:
            e = self.entries[c]
            e.acknowledged, e.acknowledged_by = True, who
            self._note("acknowledged", e)
            if not e.active:
                del self.entries[c]
        return codes

    def _note(self, what: str, e: PanelEntry) -> None:
        self.history.append({"id": self._next_id, "kind": "alarm", "what": what, "code": e.code,
                             "severity": e.severity, "message": e.message, "wall_time": self.clock(),
                             "t": self.vehicle_time(),
                             **({"by": e.acknowledged_by} if what == "acknowledged" else {})})
        self._next_id += 1

    def panel(self) -> list[dict]:
        """Unacknowledged critical first, then by severity, newest first within each."""
        rank = {"critical": 0, "warning": 1, "info": 2}
        rows = sorted(self.entries.values(),
                      key=lambda e: (not (e.severity == "critical" and not e.acknowledged),
                                     rank.get(e.severity, 3), -e.since))
        return [e.to_json() for e in rows]

    def since(self, after: int = 0) -> list[dict]:
        return [h for h in self.history if h["id"] > after]
