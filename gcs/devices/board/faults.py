"""Vehicle-side failures to inject: a leak, a failing depth sensor, a frozen depth or heading
reading, battery sag, a board that goes silent.

Kept apart from the board's state machine because the failsafe tests inject the same faults
into the simulator link on a stepped clock, with no board and no serial port involved.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from sim.sensors import SensorSample


@dataclass(frozen=True)
class Faults:
    """Vehicle-side failures, each starting at a vehicle time (s) or off (None).

    The same object corrupts the samples of the real-time device and of the simulator link in
    the stepped-clock tests, so both exercise one definition of each fault.
    """

    leak_after_s: float | None = None
    depth_fails_after_s: float | None = None  # pressure and depth become NaN (not measured)
    battery_sag_vps: float = 0.0  # battery voltage drops this many volts per second
    silent_after_s: float | None = None  # the board stops sending anything (the port stays open)
    #: from this time the reading repeats, bit for bit, the first one taken at or after it (a
    #: stuck pressure sensor; a firmware that resends its last attitude)
    depth_freezes_after_s: float | None = None
    heading_freezes_after_s: float | None = None
    #: the values frozen so far (filled by apply; the only state a Faults holds)
    _frozen: dict = field(default_factory=dict, compare=False, repr=False)

    @staticmethod
    def _after(t: float, start: float | None) -> bool:
        return start is not None and t >= start - 1e-9

    def apply(self, s: SensorSample) -> SensorSample:
        changes = {}
        if self._after(s.t, self.leak_after_s):
            changes["leak"] = True
        if self._after(s.t, self.depth_fails_after_s):
            changes["pressure_pa"] = changes["depth_m"] = math.nan
        if self.battery_sag_vps:
            changes["battery_v"] = self.sagged_battery_v(s.battery_v, s.t)
        for start, names in ((self.depth_freezes_after_s, ("pressure_pa", "depth_m")),
                             (self.heading_freezes_after_s, ("yaw",))):
            if self._after(s.t, start):
                for name in names:
                    changes[name] = self._frozen.setdefault(name, changes.get(name, getattr(s, name)))
        return dataclasses.replace(s, **changes) if changes else s

    def sagged_battery_v(self, battery_v: float, t: float) -> float:
        """A battery reading of ``battery_v`` after sagging until vehicle time ``t``."""
        return max(0.0, battery_v - self.battery_sag_vps * t)

    def leaking(self, t: float) -> bool:
        return self._after(t, self.leak_after_s)

    def silent(self, t: float) -> bool:
        return self._after(t, self.silent_after_s)

    def depth_failed(self, t: float) -> bool:
        return self._after(t, self.depth_fails_after_s)


NO_FAULTS = Faults()
