"""The identification commands: fly the manoeuvre, and choose the nominal model (see
:mod:`gcs.flight.commands`; what they do is :mod:`gcs.identify.command`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from gcs.flight.commands.base import Command
from gcs.identify.command import PreparedModel, prepare_model, set_model, start_manoeuvre

if TYPE_CHECKING:
    from gcs.flight.flight import Flight
    from sim.vehicle import Vehicle


@dataclass(frozen=True)
class StartIdentification(Command):
    """Fly the identification manoeuvre (gcs.identify.manoeuvre) around a working depth and
    heading (None: where the vehicle is), engaging the auto mode of each axis it excites. The
    recorded command is the dive's marker of the manoeuvre."""

    name: ClassVar[str] = "start_identification"
    axes: tuple[str, ...] = ("heave", "yaw")
    depth_m: float | None = None
    yaw_deg: float | None = None
    depth_amplitude_m: float = 0.2
    yaw_amplitude_deg: float = 30.0
    duration_s: float = 180.0
    seed: int = 0

    def apply(self, f: Flight) -> dict[str, Any]:
        return start_manoeuvre(f, self)

    def args(self) -> dict[str, Any]:
        return {**asdict(self), "axes": list(self.axes)}


@dataclass(frozen=True)
class SetModel(Command):
    """The station's nominal model (feed-forward, buoyancy compensation, allocation): the
    vehicle file with an overlay of identified parameters laid over it (sim.overlay), or the
    vehicle file alone (``overlay=None``). The plant is never touched. Refused while a
    trajectory (or the identification manoeuvre) runs: its feed-forward would jump."""

    name: ClassVar[str] = "set_model"
    overlay: dict[str, Any] | None = None
    #: the overlay laid over the vehicle and the model state it gives, built where the command
    #: is made (:meth:`over`) so that the loop only swaps them in
    prepared: PreparedModel | None = field(default=None, compare=False, repr=False)

    @classmethod
    def over(cls, vehicle: Vehicle, overlay: dict[str, Any] | None) -> SetModel:
        """The command for ``vehicle`` (the flight's), its model built here, off the loop;
        RangeError for an overlay that does not fit the vehicle."""
        return cls(overlay=overlay, prepared=prepare_model(vehicle, overlay))

    def apply(self, f: Flight) -> None:
        set_model(f, self.overlay, self.prepared)

    def args(self) -> dict[str, Any]:
        return {"overlay": self.overlay}
