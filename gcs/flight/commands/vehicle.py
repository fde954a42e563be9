"""Commands of a MAVLink vehicle: its own disarming, its flight mode, its pilot gain.

They go through the same path as every command (applied by the loop, recorded once), so a dive
shows when the vehicle disarmed itself (its failsafes, a pilot on another ground station) and
when the pilot handed depth hold to the vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from gcs.flight.commands.base import Command
from gcs.flight.core import CommandError
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.link import MavlinkLink
from gcs.shared.errors import Conflict

if TYPE_CHECKING:
    from gcs.flight.flight import Flight


@dataclass(frozen=True)
class VehicleDisarmed(Command):
    """The vehicle reports it is disarmed while the station flew it armed: follow it."""

    name: ClassVar[str] = "vehicle_disarmed"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True

    def apply(self, f: Flight) -> None:
        if f.core.armed:
            f.core.disarm()
            f.record_event("vehicle_disarmed_itself", "the vehicle disarmed: the station disarms too", "warning")


@dataclass(frozen=True)
class SetVehicleMode(Command):
    """The vehicle's flight mode. MANUAL: the station's laws fly it. ALT_HOLD: the vehicle's
    own depth hold (the station's auto-depth is switched off first, never both). STABILIZE:
    the vehicle levels roll and pitch itself."""

    name: ClassVar[str] = "set_vehicle_mode"
    mode: str = "MANUAL"

    def apply(self, f: Flight) -> None:
        if self.mode not in ardusub.OFFERED_MODES:
            raise CommandError("mode", self.mode, ", ".join(ardusub.OFFERED_MODES))
        if not isinstance(f.link, MavlinkLink):
            raise Conflict("vehicle modes exist only on a MAVLink link")
        if f.link.target is None:
            raise Conflict("no vehicle on the link yet")
        if self.mode != "MANUAL":
            f.core.set_modes(auto_depth=False)
            if self.mode == "STABILIZE":
                f.core.set_modes(auto_heading=False)
        f.link.request_mode(self.mode)


@dataclass(frozen=True)
class SetVehicleAuthority(Command):
    """Bring the vehicle to pilot gain 1 (the pilot's explicit choice; the link says what it
    writes: JS_GAIN_MAX, JS_GAIN_DEFAULT, and gain_inc presses)."""

    name: ClassVar[str] = "set_vehicle_authority"

    def apply(self, f: Flight) -> dict[str, Any]:
        if not isinstance(f.link, MavlinkLink):
            raise Conflict("the pilot gain exists only on a MAVLink link")
        return f.link.request_full_authority()


#: What a vehicle's link reports by name (gcs.link.ArmingLink.attach), as the command the
#: flight follows it with.
VEHICLE_FACTS: dict[str, type[Command]] = {"disarmed": VehicleDisarmed}
