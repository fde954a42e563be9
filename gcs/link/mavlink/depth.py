"""The depth the station flies on, from an ArduSub vehicle's pressure messages.

ArduSub sends each barometer instance in its own message: instance 0 as SCALED_PRESSURE, 1 as
SCALED_PRESSURE2, 2 as SCALED_PRESSURE3, none with a health flag. Which instance is the water
sensor depends on the hardware (a Bar30 on a Pixhawk is usually instance 1; the firmware makes
the first water-type sensor its primary, whatever its instance), so the station takes the
instance it is told (``water_baro``, default 1) and checks it against the autopilot's own depth
estimate (GLOBAL_POSITION_INT, relative to the autopilot's surface):

* **Surface reference.** While the vehicle is disarmed the surface pressure is the mean, over the
  last :data:`SURFACE_WINDOW_S`, of p − ρ g d_autopilot: at the surface that is the pressure
  itself, and a vehicle that another ground station left disarmed at 1.2 m does not make 1.2 m
  the station's "0 m". Without the autopilot's depth it is the pressure itself, and only while
  the autopilot has never reported a depth (a vehicle without GLOBAL_POSITION_INT).
* **Agreement.** The station's depth and the autopilot's disagreeing by more than
  :func:`tolerance_m` for :data:`DISAGREE_HOLD_S` is the ``depth_disagreement`` condition:
  an alarm, auto-depth switched off, arming refused.
* **Staleness.** A pressure sample older than :data:`STALE_PERIODS` of its period is not used:
  the depth is NaN (the failsafes' stale-depth rule then acts). The period is the asked one, or
  the longest of the last few intervals as they arrived when that is longer (another client
  slowed the stream), as the link timeout counts.
"""

from __future__ import annotations

import math
from collections import deque

from gcs.link.mavlink.conventions import mav
from gcs.link.samples import depth_from_pressure

SURFACE_WINDOW_S = 1.0
DISAGREE_FLOOR_M = 0.15
DISAGREE_FRACTION = 0.05
DISAGREE_HOLD_S = 1.0
STALE_PERIODS = 3.0
#: the pressure messages, by barometer instance
PRESSURE_MESSAGES = ("SCALED_PRESSURE", "SCALED_PRESSURE2", "SCALED_PRESSURE3")
PRESSURE_IDS = (mav.MAVLINK_MSG_ID_SCALED_PRESSURE, mav.MAVLINK_MSG_ID_SCALED_PRESSURE2,
                mav.MAVLINK_MSG_ID_SCALED_PRESSURE3)


def tolerance_m(depth_m: float) -> float:
    """How far the station's depth may be from the autopilot's: a floor for the noise and the
    estimator's lag, plus a fraction for a water density other than the station's (ArduSub
    scales by its BARO_SPEC_GRAV)."""
    return DISAGREE_FLOOR_M + DISAGREE_FRACTION * abs(depth_m)


class DepthSource:
    def __init__(self, rho_g: float, *, water_baro: int = 1, asked_period_s: float = 0.02) -> None:
        if water_baro not in (0, 1, 2):
            raise ValueError(f"water_baro = {water_baro} is outside the allowed range [0, 2]")
        self.rho_g = rho_g
        self.instance = water_baro
        self.message = PRESSURE_MESSAGES[water_baro]
        self.message_id = PRESSURE_IDS[water_baro]
        self.asked_period_s = asked_period_s
        self.pressure_pa = math.nan
        self.water_temp_c = math.nan
        self.pressure_rx = -math.inf
        self._intervals: deque[float] = deque(maxlen=8)
        self.autopilot_depth_m = math.nan
        self.autopilot_rx = -math.inf
        self._surface: deque[tuple[float, float]] = deque()
        self.surface_pressure_pa: float | None = None
        self.surface_from: str | None = None  # "autopilot depth" | "pressure"
        self._disagree_since: float | None = None
        self.disagreement_m = math.nan

    def pressure(self, press_abs_hpa: float, temperature_cdeg: int, now: float, *, armed: bool) -> None:
        self.pressure_pa = press_abs_hpa * 100.0
        self.water_temp_c = temperature_cdeg / 100.0
        if math.isfinite(self.pressure_rx):
            self._intervals.append(now - self.pressure_rx)
        self.pressure_rx = now
        if armed:
            return
        if math.isfinite(self.autopilot_depth_m) and now - self.autopilot_rx < 3.0:
            ref, src = self.pressure_pa - self.rho_g * self.autopilot_depth_m, "autopilot depth"
        elif math.isinf(self.autopilot_rx):
            ref, src = self.pressure_pa, "pressure"
        else:
            return  # the autopilot's depth went quiet: keep the reference there is
        if src != self.surface_from:
            self._surface.clear()
        self.surface_from = src
        self._surface.append((now, ref))
        while self._surface and now - self._surface[0][0] > SURFACE_WINDOW_S:
            self._surface.popleft()
        self.surface_pressure_pa = sum(p for _, p in self._surface) / len(self._surface)

    def autopilot(self, depth_m: float, now: float) -> None:
        self.autopilot_depth_m, self.autopilot_rx = depth_m, now

    def depth(self, now: float) -> tuple[float, str | None]:
        """(depth m, source) for a sample taken now: the water sensor's while fresh, else the
        autopilot's estimate while that is fresh, else NaN."""
        period = max([self.asked_period_s, *self._intervals])
        fresh = now - self.pressure_rx <= STALE_PERIODS * period + 1e-9
        if fresh and self.surface_pressure_pa is not None:
            return depth_from_pressure(self.pressure_pa, rho_g=self.rho_g,
                                       surface_pressure_pa=self.surface_pressure_pa), self.message
        if math.isinf(self.pressure_rx) and math.isfinite(self.autopilot_depth_m) and now - self.autopilot_rx < 3.0:
            return self.autopilot_depth_m, "GLOBAL_POSITION_INT"  # a vehicle without the water sensor
        return math.nan, None

    def check(self, now: float) -> str | None:
        """The disagreement condition's message, or None."""
        d, src = self.depth(now)
        if src != self.message or not math.isfinite(self.autopilot_depth_m) or now - self.autopilot_rx > 3.0:
            self._disagree_since = None
            self.disagreement_m = math.nan
            return None
        self.disagreement_m = d - self.autopilot_depth_m
        if abs(self.disagreement_m) <= tolerance_m(self.autopilot_depth_m):
            self._disagree_since = None
            return None
        if self._disagree_since is None:
            self._disagree_since = now
        if now - self._disagree_since < DISAGREE_HOLD_S:
            return None
        return self.disagreement(d)

    def disagreement(self, d: float) -> str:
        return (f"depth from {self.message} (barometer {self.instance}) {d:.2f} m disagrees with the autopilot's "
                f"{self.autopilot_depth_m:.2f} m by more than {tolerance_m(self.autopilot_depth_m):.2f} m: "
                "auto-depth off; check which barometer is the water sensor (--link mavlink:...?baro=N)")

    def at_arming(self, now: float) -> str | None:
        """Why arming must wait for the depth (None: it may go ahead)."""
        d, src = self.depth(now)
        if src == self.message and math.isfinite(self.autopilot_depth_m) and now - self.autopilot_rx <= 3.0 \
                and abs(d - self.autopilot_depth_m) > tolerance_m(self.autopilot_depth_m):
            return self.disagreement(d)
        return None
