"""Unit conversions at the station's edges. Inside, everything is SI and radians."""

from __future__ import annotations

import math


def deg(x_deg: float) -> float:
    """Degrees to radians."""
    return x_deg * math.pi / 180.0


def to_deg(x_rad: float) -> float:
    """Radians to degrees."""
    return x_rad * 180.0 / math.pi
