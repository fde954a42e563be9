"""How the vehicle is drawn, wherever it is drawn (the viser view, Foxglove): colours, sizes,
and what counts as a thruster at its limit. RGB as 0..255 ints.
"""

from __future__ import annotations

import math

#: Thruster colour at zero effort: a neutral grey, so an idle vehicle reads as idle.
EFFORT_ZERO_RGB: tuple[int, int, int] = (128, 128, 128)
#: Colour at effort +1 (full thrust along the thruster's direction).
EFFORT_POSITIVE_RGB: tuple[int, int, int] = (220, 60, 40)
#: Colour at effort -1 (full thrust against the thruster's direction).
EFFORT_NEGATIVE_RGB: tuple[int, int, int] = (40, 110, 230)

HULL_RGB = (250, 200, 40)
BUOYANCY_RGB = (235, 120, 30)
GHOST_RGB = (120, 230, 140)
SCALE_RGB = (150, 170, 190)
#: The water's surface and the pool's floor.
WATER_RGB = (60, 140, 220)
FLOOR_RGB = (90, 110, 130)
#: The hull's faces: see-through enough for the thrusters inside, solid enough to read as a body.
HULL_OPACITY = 0.35
#: The reference ghost: there, but not to be taken for the vehicle.
GHOST_OPACITY = 0.22
#: Depth scale tick spacing (m).
SCALE_STEP_M = 0.25
#: Thrust arrow colours: within the thruster's range, and at its limit (saturated).
ARROW_RGB: tuple[int, int, int] = (34, 211, 238)
ARROW_SATURATED_RGB: tuple[int, int, int] = (255, 40, 40)

THRUSTER_RADIUS_M = 0.035
THRUSTER_LENGTH_M = 0.08
#: Length of a thrust arrow at effort 1; long enough to poke out of the hull.
THRUST_VECTOR_M = 0.3
#: A thruster within this fraction of its limit counts as saturated (the allocator clips to it).
SATURATION_TOL = 1e-6


def effort_color(effort: float) -> tuple[int, int, int]:
    """Colour for a thruster effort in [-1, 1], as 0..255 RGB ints.

    Grey at 0, blending linearly to :data:`EFFORT_POSITIVE_RGB` at +1 and
    :data:`EFFORT_NEGATIVE_RGB` at -1. Values beyond +-1 are clipped so a saturated thruster
    shows the end colour rather than an overflowed one; NaN shows as grey because the effort is
    unknown. Ints, because viser's ``color`` handle attribute sends the value as given.
    """
    e = float(effort)
    if math.isnan(e):
        return EFFORT_ZERO_RGB
    e = min(1.0, max(-1.0, e))
    target = EFFORT_POSITIVE_RGB if e >= 0 else EFFORT_NEGATIVE_RGB
    a = abs(e)
    return tuple(  # type: ignore[return-value]
        int(round(z + a * (t - z))) for z, t in zip(EFFORT_ZERO_RGB, target, strict=True)
    )


def sample_float(sample: dict, key: str, default: float = 0.0) -> float:
    """A finite float from the sample; missing, None or non-finite values give ``default``."""
    v = sample.get(key, default)
    try:
        f = float(v)
    except (TypeError, ValueError):
        return default
    return f if math.isfinite(f) else default
