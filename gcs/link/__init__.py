"""Vehicle links: what the control loop talks to, the same exchange for every kind of vehicle.

:class:`VehicleLink` is the one shape the loop, the failsafes and the status rely on, so none of
them probes a link with ``hasattr``. A link that also drives a simulated world
(:class:`SimulatedLink`) accepts run-time disturbances. A link to a vehicle that arms itself
and must agree to it (:class:`ArmingLink`, MAVLink) answers arm and disarm later, and one whose
vehicle sends samples on its own clock (:class:`PacedLink`) lets the loop tick just after them.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from numpy.typing import ArrayLike

from sim.environment import Environment
from sim.sensors import SensorSample

if TYPE_CHECKING:
    from gcs.control.allocation import Allocation

#: What :attr:`Deferred.poll` returns while the vehicle has not answered yet.
WAITING = object()


@dataclass
class Deferred:
    """The answer of a request the vehicle must confirm (its COMMAND_ACK to an arm).

    A link returns it instead of a result; the flight calls ``poll()`` at the start of each tick
    until it returns something other than :data:`WAITING` (the result: the request took effect)
    or raises (the refusal), and only then answers the sender and records the command.
    """

    poll: Callable[[], object]


@runtime_checkable
class VehicleLink(Protocol):
    #: "sim", "serial", ...: shown in the status and the dive metadata
    kind: str
    #: True when the vehicle is the simulator (disturbances, faster than real time)
    simulated: bool
    #: why the link is not ok, in words for the pilot (None when it is)
    problem: str | None
    #: (code, severity, message) the link wants in the event log; drained by the failsafes
    notes: deque[tuple[str, str, str]]

    @property
    def ok(self) -> bool:
        """False while the link knows it cannot reach the vehicle (an attribute or a property)."""

    def read(self) -> SensorSample | None:
        """The newest sensor sample, or None when there is none yet."""

    def send(self, commands: ArrayLike) -> None:
        """Six normalised thruster commands in [-1, 1], for one control period."""

    def neutral(self) -> None:
        """Zero thrust now (stopping, watchdog); safe to call from any thread."""

    def health(self) -> dict[str, Any]:
        """Link-specific counters for the status (frames, errors...)."""

    def close(self) -> None:
        """Neutral, then release the port."""


@runtime_checkable
class SimulatedLink(VehicleLink, Protocol):
    @property
    def environment(self) -> Environment:
        """The perturbations in force."""

    def set_environment(self, env: Environment) -> None:
        """Perturb the simulated world (extra buoyancy, damping, current)."""


class _Arms(Protocol):
    def arm(self) -> None: ...


class ArmsTheStation(Protocol):
    """What :meth:`ArmingLink.arming` needs of the flight (gcs.flight.flight.Flight, which this
    layer may not import): its core, to arm the station once the vehicle has."""

    @property
    def core(self) -> _Arms: ...


@runtime_checkable
class ArmingLink(VehicleLink, Protocol):
    def attach(self, report: Callable[[str], None]) -> None:
        """Called once by the flight: ``report(fact)`` tells it what the vehicle did on its own
        that the station must follow ("disarmed"; gcs.flight.commands.VEHICLE_FACTS)."""

    def arming(self, flight: ArmsTheStation, *, arm: bool, accept_vehicle_failsafes: bool = False) -> Deferred | None:
        """Ask the vehicle to arm or disarm; a :class:`Deferred` answered by it."""


@runtime_checkable
class PacedLink(VehicleLink, Protocol):
    def last_arrival(self) -> float | None:
        """Station-clock time the newest sample arrived (None before the first)."""


@runtime_checkable
class WatchedLink(VehicleLink, Protocol):
    def conditions(self, station_armed: bool) -> dict[str, tuple[bool, str, str, str | None]]:
        """The link's own alarms, each tick: code -> (active, severity, message, action), the
        action (``"depth_off"``, ``"heading_off"``, ``"auto_off"`` or None) taken when it rises."""

    def sample_period_s(self) -> float:
        """The period the link-lost timeout counts: the samples' as they arrive, floored at the
        control period."""

    def predict(self, alloc: Allocation) -> Allocation:
        """What the vehicle applies of the loop's allocation (its own mixer and authority): the
        :class:`gcs.control.allocation.Allocation` the telemetry reports; its commands unchanged."""


@runtime_checkable
class ModeLink(VehicleLink, Protocol):
    def depth_held_by_vehicle(self) -> str | None:
        """Why the station's auto-depth may not engage (the vehicle holds depth itself), or None."""

    def heading_held_by_vehicle(self) -> str | None:
        """Why the station's auto-heading may not engage (the vehicle holds heading itself), or None."""

    def auto_refusal(self, axis: str) -> str | None:
        """Why an auto mode on ``axis`` ("depth", "heading") may not engage on this vehicle now."""
