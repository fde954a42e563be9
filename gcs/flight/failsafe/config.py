"""Every failsafe threshold and action, with its default, unit and command-line flag, in one place.

The command line (:mod:`gcs.cli`) builds one ``gcs run`` option per field from the metadata
here; docs/failsafes.md explains the choices.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from sim.errors import RangeError

#: Comparisons of station-clock times allow for the rounding of ``deadline += period``.
EPS = 1e-9

PILOT_LOST_ACTIONS = ("hold", "warn", "surface", "disarm")
THRESHOLD_ACTIONS = ("warn", "surface")

# Actions a Decision may ask of the core, applied by the station before the controller runs.
REHOLD = "rehold"  # link back: re-hold the engaged auto modes at the present depth/heading
HOLD_DEPTH = "hold_depth"  # engage auto depth at the present depth, stop any trajectory
HOLD_HEADING = "hold_heading"  # the same for the heading
SURFACE = "surface"  # take the heave axis and push up (StationCore.surface)
DISARM = "disarm"
DEPTH_OFF = "auto_depth_off"
HEADING_OFF = "auto_heading_off"


def _opt(flag: str, unit: str, help: str, allowed: tuple[str, ...] | None = None) -> dict[str, Any]:
    return {"flag": flag, "unit": unit, "help": help, "allowed": allowed}


@dataclass(frozen=True)
class FailsafeConfig:
    """Every failsafe threshold and action, SI units. Validated on construction."""

    link_lost_periods: int = field(default=3, metadata=_opt(
        "--link-lost-periods", "periods", "link lost after this many control periods without a new sensor frame"))
    pilot_lost_s: float = field(default=5.0, metadata=_opt(
        "--pilot-lost-after", "s", "no pilot connected this long while armed (after one was seen): act"))
    pilot_lost_action: str = field(default="hold", metadata=_opt(
        "--pilot-lost-action", "", "what to do when the pilot is gone", PILOT_LOST_ACTIONS))
    sensor_stale_periods: int = field(default=3, metadata=_opt(
        "--sensor-stale-periods", "periods", "depth/attitude stale after this many periods without a reading"))
    sensor_frozen_s: float = field(default=1.0, metadata=_opt(
        "--sensor-frozen-after", "s",
        "a depth or heading reading repeated exactly this long while the thrusters push is frozen"))
    sensor_frozen_push: float = field(default=0.05, metadata=_opt(
        "--sensor-frozen-push", "",
        "the net push that must move the vehicle, fraction of the axis maximum, for a repeat to count"))
    battery_min_v: float = field(default=42.0, metadata=_opt(
        "--battery-min", "V", "battery voltage below which the battery action is taken"))
    battery_action: str = field(default="warn", metadata=_opt(
        "--battery-action", "", "action on a low battery", THRESHOLD_ACTIONS))
    internal_pressure_max_pa: float = field(default=110_000.0, metadata=_opt(
        "--internal-pressure-max", "Pa", "hull internal pressure above which its action is taken"))
    internal_pressure_action: str = field(default="surface", metadata=_opt(
        "--internal-pressure-action", "", "action on a high internal pressure", THRESHOLD_ACTIONS))
    internal_temp_max_c: float = field(default=60.0, metadata=_opt(
        "--internal-temp-max", "degC", "hull internal temperature above which its action is taken"))
    internal_temp_action: str = field(default="warn", metadata=_opt(
        "--internal-temp-action", "", "action on a high internal temperature", THRESHOLD_ACTIONS))
    threshold_hold_s: float = field(default=1.0, metadata=_opt(
        "--threshold-hold", "s", "a reading must stay past its threshold (or back) this long"))
    max_depth_m: float | None = field(default=None, metadata=_opt(
        "--max-depth", "m", "deepest depth ever commanded, at most the vehicle's rating"))
    surface_thrust: float = field(default=0.5, metadata=_opt(
        "--surface-thrust", "", "upward heave thrust while surfacing, fraction of the heave axis maximum"))
    loop_stall_periods: int = field(default=3, metadata=_opt(
        "--loop-stall-periods", "periods", "the watchdog thread sends neutral when the loop has not ticked this long"))

    def __post_init__(self) -> None:
        lo: float
        hi: float
        for name, lo, hi in (("link_lost_periods", 1, 100), ("sensor_stale_periods", 1, 1000),
                             ("loop_stall_periods", 1, 100)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise RangeError(name, v, f"integers in [{lo}, {hi}]")
        for name, lo, hi, unit in (("pilot_lost_s", 0.1, 3600.0, " s"),
                                   ("battery_min_v", 0.0, 1000.0, " V"),
                                   ("internal_pressure_max_pa", 50_000.0, 1_000_000.0, " Pa"),
                                   ("internal_temp_max_c", 0.0, 150.0, " degC"),
                                   ("threshold_hold_s", 0.0, 60.0, " s"),
                                   ("sensor_frozen_s", 0.1, 60.0, " s"),
                                   ("sensor_frozen_push", 0.01, 1.0, ""),
                                   ("surface_thrust", 0.0, 1.0, "")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or not lo <= v <= hi:
                raise RangeError(name, v, f"[{lo:g}, {hi:g}]{unit}")
        if self.max_depth_m is not None and (not math.isfinite(self.max_depth_m) or self.max_depth_m <= 0.0):
            raise RangeError("max_depth_m", self.max_depth_m, "(0, vehicle rating] m")
        for name in ("pilot_lost_action", "battery_action", "internal_pressure_action",
                     "internal_temp_action"):
            allowed = self.__dataclass_fields__[name].metadata["allowed"]
            v = getattr(self, name)
            if v not in allowed:
                raise RangeError(name, v, ", ".join(allowed),
                                 f"{name} = {v!r} is not an action; allowed: {', '.join(allowed)}")

    def max_depth_for(self, rating_m: float) -> float:
        """The maximum depth to enforce: the configured one, which may not exceed the rating."""
        if self.max_depth_m is None:
            return rating_m
        if self.max_depth_m > rating_m:
            raise RangeError("max_depth_m", self.max_depth_m, f"(0, {rating_m:g}] m (the vehicle's rating)")
        return float(self.max_depth_m)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)
