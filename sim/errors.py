"""The one error for a value outside its allowed range, shared by the simulator and the station.

It carries the field, the value and the allowed range separately, so the REST API can report
them as data and the message always says all three.
"""

from __future__ import annotations


class RangeError(ValueError):
    def __init__(self, field: str, value: object, allowed: str, msg: str | None = None) -> None:
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(msg or f"{field} = {value} is outside the allowed range {allowed}")
