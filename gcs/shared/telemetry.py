"""The telemetry sample: one immutable record per control tick.

This is the single definition of what the station publishes. The websocket stream, the REST
``/api/v1/telemetry`` endpoint, the recording's channel schema, CSV export and the dashboard all
read these field names, so a field is added here once and appears everywhere. Units are carried
in the names (``_m``, ``_deg``, ``_n``...) because degrees appear only at the station's edges.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

#: Field name -> (unit, description). Order is the CSV column order.
FIELDS: dict[str, tuple[str, str]] = {
    "t": ("s", "vehicle (or simulated) time"),
    "wall_time": ("s", "station wall-clock time (Unix epoch) when the tick ran"),
    "seq": ("", "tick counter since the loop started"),
    "depth_m": ("m", "measured depth (positive down)"),
    "depth_ref_m": ("m", "depth reference"),
    "depth_err_m": ("m", "depth error e = z - z_d"),
    "depth_rate_mps": ("m/s", "estimated depth rate"),
    "depth_rate_ref_mps": ("m/s", "reference depth rate"),
    "yaw_deg": ("deg", "measured heading"),
    "yaw_ref_deg": ("deg", "heading reference"),
    "yaw_err_deg": ("deg", "heading error wrapped to (-180, 180]"),
    "yaw_rate_dps": ("deg/s", "heading rate"),
    "yaw_rate_ref_dps": ("deg/s", "reference heading rate"),
    "roll_deg": ("deg", "roll"),
    "pitch_deg": ("deg", "pitch"),
    "tau_surge_n": ("N", "applied surge force after saturation"),
    "tau_sway_n": ("N", "applied sway force after saturation"),
    "tau_heave_n": ("N", "applied heave force after saturation"),
    "tau_roll_nm": ("N*m", "applied roll moment after saturation"),
    "tau_pitch_nm": ("N*m", "applied pitch moment after saturation"),
    "tau_yaw_nm": ("N*m", "applied yaw moment after saturation"),
    "thrust_n": ("N", "the six thruster forces after saturation"),
    "saturated": ("", "true when any thruster hit its limit this tick"),
    "armed": ("", "thrusters enabled"),
    "auto_depth": ("", "depth loop closed"),
    "auto_heading": ("", "heading loop closed"),
}


@dataclass(frozen=True, slots=True)
class TelemetrySample:
    """What the station knew and did during one tick (SI units except where names say deg)."""

    t: float
    wall_time: float
    seq: int
    depth_m: float
    depth_ref_m: float
    depth_err_m: float
    depth_rate_mps: float
    depth_rate_ref_mps: float
    yaw_deg: float
    yaw_ref_deg: float
    yaw_err_deg: float
    yaw_rate_dps: float
    yaw_rate_ref_dps: float
    roll_deg: float
    pitch_deg: float
    tau_surge_n: float
    tau_sway_n: float
    tau_heave_n: float
    tau_roll_nm: float
    tau_pitch_nm: float
    tau_yaw_nm: float
    thrust_n: tuple[float, ...] = field(default=(0.0,) * 6)
    saturated: bool = False
    armed: bool = False
    auto_depth: bool = False
    auto_heading: bool = False

    def to_dict(self) -> dict[str, Any]:
        """A plain dict for JSON. Built field by field: ``dataclasses.asdict`` deep-copies and
        costs about ten times more, and this runs on every tick for each consumer."""
        d = {name: getattr(self, name) for name in _NAMES}
        d["thrust_n"] = list(self.thrust_n)
        return d


_NAMES = tuple(FIELDS)
assert [f.name for f in fields(TelemetrySample)] == list(_NAMES), "FIELDS and the dataclass differ"
