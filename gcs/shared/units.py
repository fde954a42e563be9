"""Unit conversions at the station's edges. Inside, everything is SI and radians."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, overload

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


def deg(x_deg: float) -> float:
    """Degrees to radians."""
    return x_deg * math.pi / 180.0


@overload
def to_deg(x_rad: float) -> float: ...
@overload
def to_deg(x_rad: NDArray[np.float64]) -> NDArray[np.float64]: ...
def to_deg(x_rad: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """Radians to degrees (of each element, for an array)."""
    return x_rad * 180.0 / math.pi


def fmt_heading(x_deg: float) -> str:
    """A heading as the dashboard writes it (web/js/format.js ``fmtHeading``): whole degrees,
    000-359 with the degree sign, -45 -> "315°", 359.6 -> "000°" (halves round up, as there).
    Event and alarm texts use it, so a pilot reads one heading format everywhere."""
    if not math.isfinite(x_deg):
        return "—"
    return f"{math.floor(x_deg + 0.5) % 360:03d}°"
