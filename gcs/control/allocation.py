"""Thruster allocation (docs/paper.md §9): tau -> six thruster forces -> normalised commands.

The configuration matrix T (tau = T f) is built from each thruster's position and direction
(``Vehicle.thruster_matrix``). Its inverse (the pseudo-inverse where a vehicle cannot actuate
every axis) gives the forces; each is then clipped to its thruster's limits, and the wrench
actually applied, T f_sat, is reported, so the telemetry never claims more than the thrusters
could give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gcs.control.kernels import allocate, pack_allocation
from sim.vehicle import Vehicle


@dataclass(frozen=True, slots=True)
class Allocation:
    forces: NDArray[np.float64]  # N, after saturation
    commands: NDArray[np.float64]  # normalised, in [-1, 1]
    tau_applied: NDArray[np.float64]  # T forces
    saturated: NDArray[np.bool_]  # per thruster


class Allocator:
    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.T = vehicle.thruster_matrix()
        self.T_inv = np.asarray(np.linalg.pinv(self.T), dtype=np.float64)  # (typed: float64, no copy)
        self.lo, self.hi = vehicle.thruster_limits()
        # The largest wrench each axis can have on its own, for scaling pilot input.
        with np.errstate(divide="ignore"):
            col = np.abs(self.T_inv)
            lim = np.minimum(-self.lo, self.hi)[:, None]
            self.axis_max = np.min(np.where(col > 1e-12, lim / col, np.inf), axis=0)
        self.axis_max[~np.isfinite(self.axis_max)] = 0.0

        self.vector = pack_allocation(self.T, self.T_inv, self.lo, self.hi)

    def allocate(self, tau: ArrayLike) -> Allocation:
        """The compiled :func:`gcs.control.kernels.allocate`, which the batch runs use too."""
        f, c, a = np.empty(6), np.empty(6), np.empty(6)
        sat = np.empty(6, dtype=bool)
        allocate(self.vector, np.ascontiguousarray(tau, dtype=float), f, c, a, sat)
        return Allocation(forces=f, commands=c, tau_applied=a, saturated=sat)
