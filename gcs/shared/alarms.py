"""Alarms: conditions a pilot must see, raised and cleared by code, listed in the status."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gcs.shared.bus import SEVERITIES  # one scale for events and alarms


@dataclass
class Alarm:
    code: str
    message: str
    severity: str
    since: float

    def to_json(self) -> dict[str, Any]:
        return {"code": self.code, "message": self.message, "severity": self.severity,
                "since": self.since}


class Alarms:
    """The active alarms. ``on_change(action, alarm)`` is told of each raise and clear: the
    station publishes it on its bus, the control process sends it to the server."""

    def __init__(self, on_change: Callable[[str, Alarm], None] | None = None) -> None:
        self._active: dict[str, Alarm] = {}
        self.on_change = on_change

    def raise_(self, code: str, message: str, severity: str = "warning", since: float | None = None) -> None:
        if severity not in SEVERITIES:
            raise ValueError(f"severity = {severity!r}; allowed: {', '.join(SEVERITIES)}")
        a = self._active.get(code)
        if a is not None and a.message == message and a.severity == severity:
            return
        a = Alarm(code, message, severity, a.since if a else (since or time.time()))
        self._active[code] = a
        if self.on_change is not None:
            self.on_change("raised", a)

    def clear(self, code: str) -> None:
        a = self._active.pop(code, None)
        if a is not None and self.on_change is not None:
            self.on_change("cleared", a)

    def set(self, code: str, active: bool, message: str, severity: str = "warning") -> None:
        if active:
            self.raise_(code, message, severity)
        else:
            self.clear(code)

    def active(self) -> list[Alarm]:
        return list(self._active.values())

    def __contains__(self, code: str) -> bool:
        return code in self._active
