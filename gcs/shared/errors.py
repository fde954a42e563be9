"""The station's refusals, by what the caller can do about them, mapped to HTTP in one place
(:mod:`gcs.server.api.errors`):

- :class:`Refused` (422): a value outside its allowed range; it names the field, the value and
  the range (``sim.errors.RangeError``: the simulator refuses with it too, and ``sim`` never
  imports the station). Fix the value and send it again.
- :class:`Conflict` (409): the request is well formed but cannot apply in the present state
  (disarmed, a trajectory running, another pilot holding control). Change the state first.
- :class:`Unavailable` (503): the part that would carry it out is not there now (the control
  process lost or restarting, no answer in time). Try again later.

Each crosses the process boundary as what it is (gcs.server.control_port), so a refusal the control
loop raised reaches the client with the same status as one the server raised.
"""

from __future__ import annotations

from typing import ClassVar

from sim.errors import RangeError

Refused = RangeError


class Refusal(Exception):
    """A request refused as a whole (not one of its values): ``status`` is its HTTP status and
    ``detail`` the sentence shown to the pilot or the script."""

    status: ClassVar[int] = 409

    @property
    def detail(self) -> str:
        return str(self)


class Conflict(Refusal):
    """Cannot apply in the station's or the vehicle's present state (HTTP 409)."""

    status = 409


class Unavailable(Refusal):
    """The control loop (or what it needs) is not there to carry it out now (HTTP 503)."""

    status = 503


__all__ = ["Conflict", "Refusal", "Refused", "Unavailable"]
