"""The simulator as a vehicle link: sensor samples out, thruster commands in.

It is the same exchange as the serial link's, so the loop cannot tell them apart. The plant
advances one control period each time a command is sent (zero-order hold), which keeps the
simulated vehicle in lock-step with the loop whatever the time scale.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from numpy.typing import ArrayLike

from sim.environment import Environment
from sim.sensors import SensorSample
from sim.simulator import Simulator
from sim.vehicle import Vehicle


class SimLink:
    kind = "sim"
    simulated = True

    def __init__(self, vehicle: Vehicle, period_s: float, *, seed: int = 0, **sim_kw: Any) -> None:
        self.sim = Simulator(vehicle, seed=seed, **sim_kw)
        self.period_s = period_s
        self.ok = True
        self.problem: str | None = None
        self.notes: deque[tuple[str, str, str]] = deque(maxlen=100)

    def read(self) -> SensorSample | None:
        """The newest sensor sample (None when the link has none; never for the simulator)."""
        return self.sim.sense()

    def send(self, commands: ArrayLike) -> None:
        """Apply six normalised commands for one control period."""
        self.sim.step(commands, self.period_s)

    def neutral(self) -> None:
        """Zero thrust, without advancing the world (used when stopping)."""
        self.sim.neutral()

    def set_environment(self, env: Environment) -> None:
        self.sim.set_environment(env)

    @property
    def environment(self) -> Environment:
        return self.sim.environment

    def health(self) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        self.neutral()
