"""The vehicle pushing on the floor: a warning, since nothing else would say it.

A depth target is never below the known floor (gcs.flight.core.StationCore.deepest_target_m), but
the pilot's heave, a trajectory's overshoot or a floor shallower than believed can still put the
vehicle on it with a thruster pushing down: the depth reads steady, the errors may even look
small, and the thrusters heat while the hull scrapes. Where the floor is known, a vehicle within
``CONTACT_M`` of it whose net push (thrust less net buoyancy) is downward by more than ``PUSH_N``
for ``HOLD_S`` of vehicle time raises ``floor_contact``; it clears as soon as either stops.
"""

from __future__ import annotations

import math

#: how close to the floor's depth the vehicle's origin counts as on it, m
CONTACT_M = 0.03
#: the net downward push that counts as pushing (below it: resting, or sensor noise), N
PUSH_N = 2.0
#: how long both must hold before the warning, s of vehicle time
HOLD_S = 1.0


class FloorContact:
    def __init__(self) -> None:
        self.since: float | None = None
        self.active = False
        self.push_n = 0.0

    def update(self, t: float, depth_m: float, push_down_n: float, floor_m: float | None, armed: bool) -> bool:
        """One tick: the measured depth, the net downward push; True while the warning stands."""
        pushing = (armed and floor_m is not None and math.isfinite(depth_m)
                   and depth_m >= floor_m - CONTACT_M and push_down_n > PUSH_N)
        if not pushing:
            self.since, self.active = None, False
            return False
        if self.since is None:
            self.since = t
        self.push_n = push_down_n
        self.active = t - self.since >= HOLD_S - 1e-9
        return self.active

    def message(self, floor_m: float) -> str:
        return f"pushing on the floor at {floor_m:g} m: {self.push_n:.0f} N down"
