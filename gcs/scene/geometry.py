"""The vehicle and the pool as the 3D view and Foxglove draw them: hull size, thrusters, floor, extent.

Checked when built, so an inconsistent vehicle file fails when the station starts rather than
as a broken scene later.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.simulator import DEFAULT_FLOOR_M


@dataclass(frozen=True)
class ViewGeometry:
    """What the view needs to know about the vehicle and the pool, in the body frame.

    Kept separate from the simulator's vehicle description so that the view can draw a real
    vehicle too; the station builds it from whichever vehicle file it loaded.
    """

    #: Hull length, width, height (m), along body x, y, z.
    hull_size_m: tuple[float, float, float]
    #: Thruster positions in the body frame (x forward, y starboard, z down), m.
    thruster_positions_m: tuple[tuple[float, float, float], ...]
    #: Unit vectors along which each thruster pushes for a positive command, body frame.
    thruster_directions: tuple[tuple[float, float, float], ...]
    #: Force (N) that counts as effort 1 for each thruster.
    thruster_limits_n: tuple[float, ...]
    #: Pool floor depth (m, positive down); ``None`` draws no floor.
    floor_depth_m: float | None = 1.2
    #: Pool extent north x east (m), centred on the NED origin.
    pool_size_m: tuple[float, float] = (3.0, 2.0)
    #: Fraction of the hull height taken by the buoyancy block on top of the frame.
    buoyancy_fraction: float = 0.25

    @classmethod
    def from_vehicle(cls, vehicle, floor_depth_m: float | None = DEFAULT_FLOOR_M) -> ViewGeometry:
        """The view of a vehicle file (:class:`sim.vehicle.Vehicle`): its hull box as the frame,
        each thruster at its position along its axis, drawn to its forward limit; the floor
        where the simulator has it unless told otherwise."""
        return cls(
            hull_size_m=tuple(vehicle.hull_size_m),
            thruster_positions_m=tuple(tuple(t.position_m) for t in vehicle.thrusters),
            thruster_directions=tuple(tuple(t.direction) for t in vehicle.thrusters),
            thruster_limits_n=tuple(t.max_forward_n for t in vehicle.thrusters),
            floor_depth_m=floor_depth_m,
        )

    def buoyancy_block(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(size, centre) of the buoyancy block, body frame: the top of the hull (z is down)."""
        length, width, height = self.hull_size_m
        h = height * self.buoyancy_fraction
        return (length, width, h), (0.0, 0.0, -0.5 * height + 0.5 * h)

    def __post_init__(self) -> None:
        """Reject inconsistent geometry at construction, not as a broken scene later."""
        n = len(self.thruster_positions_m)
        if len(self.thruster_directions) != n or len(self.thruster_limits_n) != n:
            raise ValueError(
                "thruster_positions_m, thruster_directions and thruster_limits_n must have "
                f"the same length (got {n}, {len(self.thruster_directions)}, "
                f"{len(self.thruster_limits_n)})"
            )
        if len(self.hull_size_m) != 3 or any(not s > 0 for s in self.hull_size_m):
            raise ValueError(f"hull_size_m must be three positive lengths, got {self.hull_size_m}")
        if not 0.0 < self.buoyancy_fraction < 1.0:
            raise ValueError(f"buoyancy_fraction must be in (0, 1), got {self.buoyancy_fraction}")
        for limit in self.thruster_limits_n:
            if not limit > 0:
                raise ValueError(f"thruster limits must be positive, got {self.thruster_limits_n}")
        for d in self.thruster_directions:
            if len(d) != 3 or not math.isclose(math.hypot(*d), 1.0, rel_tol=1e-3):
                raise ValueError(f"thruster direction {d} is not a unit vector")
