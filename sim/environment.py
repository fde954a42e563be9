"""Run-time perturbations of the plant: the paper's floats and plastic sheet (docs/paper.md §6),
and currents.

The environment is what changes while the vehicle flies, as opposed to the vehicle file, which
does not. It is validated here so that a bad value from the API never reaches the kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim import dynamics as dyn
from sim.errors import RangeError

AXES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Environment:
    """Extra buoyancy (N, upward), damping scale per axis, water current (NED, m/s)."""

    buoyancy_n: float = 0.0
    damping_scale: dict[str, float] = field(default_factory=lambda: dict.fromkeys(AXES, 1.0))
    current_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not math.isfinite(self.buoyancy_n) or abs(self.buoyancy_n) > 500.0:
            raise RangeError("buoyancy_n", self.buoyancy_n, "[-500, 500] N")
        for k, v in self.damping_scale.items():
            if k not in AXES:
                raise RangeError(f"damping_scale.{k}", v, ", ".join(AXES),
                                 f"damping_scale.{k}: unknown axis; allowed: {', '.join(AXES)}")
            if not math.isfinite(v) or not 0.0 < v <= 20.0:
                raise RangeError(f"damping_scale.{k}", v, "(0, 20]")
        if len(self.current_mps) != 3:
            raise RangeError("current_mps", list(self.current_mps), "3 components",
                             f"current_mps = {list(self.current_mps)} must have 3 components")
        for i, c in enumerate(self.current_mps):
            if not math.isfinite(c) or abs(c) > 5.0:
                raise RangeError(f"current_mps[{i}]", c, "[-5, 5] m/s")

    def pack(self, E: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        E = dyn.default_environment() if E is None else E
        E[dyn.E_EXTRA_B] = self.buoyancy_n
        for i, axis in enumerate(AXES):
            E[dyn.E_DSCALE + i] = self.damping_scale.get(axis, 1.0)
        E[dyn.E_CURRENT : dyn.E_CURRENT + 3] = self.current_mps
        return E

    def to_dict(self) -> dict[str, Any]:
        return {
            "buoyancy_n": self.buoyancy_n,
            "damping_scale": {a: self.damping_scale.get(a, 1.0) for a in AXES},
            "current_mps": list(self.current_mps),
        }
