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
