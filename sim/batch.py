"""N vehicles at once, for Monte-Carlo and tuning runs.

Arrays of shape (N, ...) hold each vehicle's state, parameters and environment, so every row
may be a different (perturbed) vehicle. The integration is the single-vehicle kernel run in a
parallel loop, so row k of a batch follows exactly the same arithmetic as a lone
:class:`sim.simulator.Simulator` of the same vehicle.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sim import dynamics as dyn
from sim.vehicle import Vehicle, forces_from_commands


class BatchSimulator:
    def __init__(
        self,
        vehicles: list[Vehicle] | Vehicle,
        n: int | None = None,
        *,
        coriolis: bool = True,
        floor_depth_m: float | None = 1.2,
        max_step: float = 0.005,
    ):
        if isinstance(vehicles, Vehicle):
            if n is None:
                raise ValueError("n: the batch size is required with a single vehicle")
            vehicles = [vehicles] * n
        floor = math.inf if floor_depth_m is None else floor_depth_m
        rows = {id(v): dyn.pack_params(v, coriolis=coriolis, floor_depth_m=floor) for v in vehicles}
        self.vehicles = vehicles
        self.P = np.array([rows[id(v)] for v in vehicles])
        self.E = np.tile(dyn.default_environment(), (len(vehicles), 1))
        self.X = np.zeros((len(vehicles), dyn.NX))
        self.U = np.zeros((len(vehicles), 6))
        self.max_step = max_step
        self.t = 0.0
        lims = [v.thruster_limits() for v in vehicles]
        self._lo = np.array([lo for lo, _ in lims])
        self._hi = np.array([hi for _, hi in lims])

    def __len__(self) -> int:
        return self.X.shape[0]

    def step(self, commands: NDArray[np.float64], duration: float) -> None:
        """Hold normalised commands (N, 6) for ``duration`` s (same map as a lone thruster)."""
        self.U[:] = forces_from_commands(commands, self._lo, self._hi)
        n = max(1, math.ceil(duration / self.max_step - 1e-9))
        dyn.rk4_steps_batch(self.X, self.U, self.P, self.E, duration / n, n)
        self.t += duration
