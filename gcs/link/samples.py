"""Sensor samples across the wire: the station's :class:`sim.sensors.SensorSample` and the
protocol's :class:`gcs.link.protocol.SensorSample`, in both directions.

The virtual vehicle (``gcs device``) encodes with :func:`to_wire` and the serial link decodes
with :func:`from_wire`, so the field mapping and the meaning of NaN ("not measured in this
sample") are written down once. The station's control code never sees a missing depth as
"depth from pressure or not at all": that decision is made here, with the station's own surface
pressure and water density, as docs/protocol.md (section 5.2) prescribes.
"""

from __future__ import annotations

import math

from gcs.link import protocol as proto
from sim.sensors import ATMOSPHERE_PA, SensorSample


def depth_from_pressure(pressure_pa: float, *, rho_g: float,
                        surface_pressure_pa: float = ATMOSPHERE_PA) -> float:
    """Depth below the surface (m, positive down) of an absolute water pressure; NaN stays NaN."""
    if not math.isfinite(pressure_pa):
        return math.nan
    return (pressure_pa - surface_pressure_pa) / rho_g


def to_wire(s: SensorSample, seq: int, *, send_depth: bool = True) -> proto.SensorSample:
    """The frame a vehicle board sends for one reading. ``send_depth=False`` leaves ``depth_m``
    NaN, as a board that only has a pressure sensor does."""
    return proto.SensorSample(
        seq=seq,
        time_s=s.t,
        pressure_pa=s.pressure_pa,
        depth_m=s.depth_m if send_depth else math.nan,
        water_temp_c=s.water_temp_c,
        roll_rad=s.roll,
        pitch_rad=s.pitch,
        yaw_rad=s.yaw,
        p_radps=s.p,
        q_radps=s.q,
        r_radps=s.r,
        battery_v=s.battery_v,
        internal_pressure_pa=s.internal_pressure_pa,
        internal_temp_c=s.internal_temp_c,
        leak=s.leak,
    )


def from_wire(m: proto.SensorSample, *, rho_g: float,
              surface_pressure_pa: float = ATMOSPHERE_PA) -> SensorSample:
    """The station's sample for one received frame. Unmeasured fields stay NaN; depth comes
    from the pressure when the board did not fill it, and is NaN when neither is measured
    (the failsafe monitor then treats the depth sensor as stale)."""
    depth = m.depth_m
    if not math.isfinite(depth):
        depth = depth_from_pressure(m.pressure_pa, rho_g=rho_g, surface_pressure_pa=surface_pressure_pa)
    return SensorSample(
        t=m.time_s,
        pressure_pa=m.pressure_pa,
        depth_m=depth,
        roll=m.roll_rad,
        pitch=m.pitch_rad,
        yaw=m.yaw_rad,
        p=m.p_radps,
        q=m.q_radps,
        r=m.r_radps,
        water_temp_c=m.water_temp_c,
        battery_v=m.battery_v,
        leak=m.leak,
        internal_pressure_pa=m.internal_pressure_pa,
        internal_temp_c=m.internal_temp_c,
    )
