"""Alarms: conditions a pilot must see, raised and cleared by code, listed in the status."""

from __future__ import annotations

import time
from dataclasses import dataclass

SEVERITIES = ("info", "warning", "critical")


@dataclass
class Alarm:
    code: str
    message: str
    severity: str
    since: float

    def to_json(self) -> dict:
        return {"code": self.code, "message": self.message, "severity": self.severity,
                "since": self.since}


class Alarms:
    def __init__(self):
        self._active: dict[str, Alarm] = {}
        self.listeners: list = []  # called with (event, alarm) on raise and clear

    def raise_(self, code: str, message: str, severity: str = "warning") -> None:
        if severity not in SEVERITIES:
            raise ValueError(f"severity = {severity!r}; allowed: {', '.join(SEVERITIES)}")
        a = self._active.get(code)
        if a is not None and a.message == message and a.severity == severity:
            return
        a = Alarm(code, message, severity, a.since if a else time.time())
        self._active[code] = a
        for fn in self.listeners:
            fn("raised", a)

    def clear(self, code: str) -> None:
        a = self._active.pop(code, None)
        if a is not None:
            for fn in self.listeners:
                fn("cleared", a)

    def set(self, code: str, active: bool, message: str, severity: str = "warning") -> None:
        if active:
            self.raise_(code, message, severity)
        else:
            self.clear(code)

    def active(self) -> list[Alarm]:
        return list(self._active.values())

    def __contains__(self, code: str) -> bool:
        return code in self._active
