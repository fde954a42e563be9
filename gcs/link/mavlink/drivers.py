"""Other drivers of the vehicle: senders that ArduSub takes for its ground station.

ArduSub obeys MANUAL_CONTROL, its buttons and GCS heartbeats from any sender whose system id is
its GCS id (``SYSID_MYGCS``, ``MAV_GCS_SYSID`` on newer firmware; 255 by default), whatever the
component. Cockpit sends as 255/240 through BlueOS's own services, QGroundControl as 255/190, so
"give the other station another port" isolates nothing: the last writer wins each update, its
button edges re-fire, and its heartbeats keep the vehicle's GCS failsafe from firing when the
station dies. A router (mavlink-router) forwards heartbeats, which carry no target, to every
endpoint; what it forwards of the other sender's inputs depends on the router.

:class:`OtherDrivers` keeps every sender the station sees, other than itself, that the vehicle
would take for its GCS: heartbeats of type GCS, MANUAL_CONTROL and RC_CHANNELS_OVERRIDE from the
vehicle's GCS system id. One heard within :data:`GONE_S` blocks arming: mavlink-router sends another
station's MANUAL_CONTROL to the vehicle only (it carries a target), so its heartbeats are often all
the station sees of a driver that streams its sticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: a sender's inputs this recent count as "streaming inputs" (Cockpit sends MANUAL_CONTROL at 10 Hz)
INPUTS_RECENT_S = 2.0
#: a sender not heard from for this long is gone
GONE_S = 5.0
INPUT_KINDS = ("MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE")


@dataclass
class Sender:
    sysid: int
    compid: int
    first_t: float
    last_t: float
    last_input_t: float = -math.inf
    heartbeats: int = 0
    inputs: int = 0

    @property
    def name(self) -> str:
        return f"system {self.sysid} component {self.compid}"


class OtherDrivers:
    def __init__(self, own: tuple[int, int]) -> None:
        self.own = own
        #: the vehicle's GCS system id (from its parameters; 255 until they are read)
        self.gcs_sysid = own[0]
        self.senders: dict[tuple[int, int], Sender] = {}

    def seen(self, kind: str, sysid: int, compid: int, now: float, *, gcs_heartbeat: bool = False) -> Sender | None:
        """Note one message; the sender when it is a new driver (for the event log)."""
        if (sysid, compid) == self.own or sysid != self.gcs_sysid:
            return None
        is_input = kind in INPUT_KINDS
        if not (is_input or gcs_heartbeat):
            return None
        s = self.senders.get((sysid, compid))
        new = s is None
        if s is None:
            s = self.senders[(sysid, compid)] = Sender(sysid, compid, now, now)
        s.last_t = now
        if is_input:
            s.inputs += 1
            s.last_input_t = now
        else:
            s.heartbeats += 1
        return s if new else None

    def _all(self) -> list[Sender]:
        """A snapshot: the reader thread adds senders while the loop's thread reads them."""
        return list(self.senders.values())

    def present(self, now: float) -> list[Sender]:
        return [s for s in self._all() if now - s.last_t < GONE_S]

    def streaming(self, now: float) -> list[Sender]:
        return [s for s in self._all() if now - s.last_input_t < INPUTS_RECENT_S]

    def alarm(self, now: float) -> str | None:
        """The alarm's message while another driver is there, naming it."""
        present = self.present(now)
        if not present:
            return None
        names = ", ".join(f"{s.name} ({'inputs' if now - s.last_input_t < INPUTS_RECENT_S else 'heartbeats'})"
                          for s in present)
        return (f"another ground station drives the vehicle as its GCS (system id {self.gcs_sysid}): {names}; "
                "the vehicle takes the last writer's inputs, and its heartbeats hide the station's loss from "
                "the vehicle's GCS failsafe")

    def view(self, now: float) -> list[dict[str, Any]]:
        return [{"system": s.sysid, "component": s.compid, "heartbeats": s.heartbeats, "inputs": s.inputs,
                 "last_seen_s": round(now - s.last_t, 2), "present": now - s.last_t < GONE_S}
                for s in self._all()]
