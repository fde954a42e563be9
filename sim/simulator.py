"""The simulated vehicle: plant, thrusters, sensors and environment behind one small interface.

``Simulator.step(commands, duration)`` holds six normalised thruster commands for one control
period (zero-order hold) and integrates with RK4 steps of at most ``max_step`` seconds;
``Simulator.sense()`` reads the sensors. This is the same exchange a vehicle board has with the
station over the serial link: commands in, sensor samples out.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim import dynamics as dyn
from sim.environment import Environment
from sim.sensors import SensorModel, SensorSample
from sim.vehicle import Vehicle, forces_from_commands

DEFAULT_FLOOR_M = 1.2  # the paper's pool
#: How far above the floor a depth target may be: the vehicle's origin on the floor is a hull
#: pushed into it (the floor's spring acts from there), so a target closer than this is a thruster
#: held against the floor, not a depth held.
FLOOR_MARGIN_M = 0.1


class Simulator:
    def __init__(
        self,
        vehicle: Vehicle,
        *,
        seed: int = 0,
        noise: bool = True,
        coriolis: bool = True,
        floor_depth_m: float | None = DEFAULT_FLOOR_M,
        max_step: float = 0.005,
        initial_depth_m: float = 0.0,
        initial_yaw: float = 0.0,
        direct_wrench: bool = False,
    ):
        if not 0.0 < max_step <= 0.005:
            raise ValueError(f"max_step = {max_step} is outside the allowed range (0, 0.005] s")
        self.vehicle = vehicle
        self.max_step = max_step
        self.P = dyn.pack_params(
            vehicle,
            coriolis=coriolis,
            floor_depth_m=math.inf if floor_depth_m is None else floor_depth_m,
            direct_wrench=direct_wrench,
        )
        self.environment = Environment()
        self.E = self.environment.pack()
        self.x = np.zeros(dyn.NX)
        self.x[2] = initial_depth_m
        self.x[5] = initial_yaw
        self.t = 0.0
        self.sensors = SensorModel(
            vehicle.sensors,
            rho=vehicle.water_density_kgm3,
            g=vehicle.gravity_mps2,
            seed=seed,
            noise=noise,
        )
        self._u = np.zeros(6)
        self._lo, self._hi = vehicle.thruster_limits()

    # --- the link-shaped interface -------------------------------------------------------
    def step(self, commands: ArrayLike, duration: float) -> None:
        """Hold normalised thruster commands (each in [-1, 1]) for ``duration`` seconds."""
        self._u[:] = forces_from_commands(commands, self._lo, self._hi)
        self._integrate(duration)

    def step_wrench(self, tau: ArrayLike, duration: float) -> None:
        """Hold a body wrench directly (only with ``direct_wrench=True``: ideal actuators)."""
        self._u[:] = tau
        self._integrate(duration)

    def sense(self) -> SensorSample:
        return self.sensors.read(self.t, self.x)

    def neutral(self) -> None:
        """Zero thrust from now on, without advancing the world (a stop or a watchdog)."""
        self._u[:] = 0.0

    # --- perturbations ------------------------------------------------------------------
    def set_environment(self, env: Environment) -> None:
        self.environment = env
        env.pack(self.E)

    def set_external_wrench(self, wrench: ArrayLike) -> None:
        self.E[dyn.E_EXT : dyn.E_EXT + 6] = wrench

    # --- truth, for tests and the 3D view -------------------------------------------------
    @property
    def eta(self) -> NDArray[np.float64]:
        return self.x[:6]

    @property
    def nu(self) -> NDArray[np.float64]:
        return self.x[6:12]

    @property
    def thrust(self) -> NDArray[np.float64]:
        return self.x[12:18]

    def _integrate(self, duration: float) -> None:
        if duration <= 0.0:
            return
        n = max(1, math.ceil(duration / self.max_step - 1e-9))
        dyn.rk4_steps(self.x, self._u, self.P, self.E, duration / n, n)
        self.t += duration
