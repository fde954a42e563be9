"""The flight's commands: arming, modes, gains, set-points, trajectories, pilot input, the
failsafes' actions, the control lease, status and shutdown (see :mod:`gcs.flight.commands`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
from numpy.typing import NDArray

from gcs.control.gains import AxisGains, GainSet, preset
from gcs.control.reference import waypoint_array
from gcs.flight.commands.base import Command
from gcs.link import ArmingLink, Deferred, ModeLink, SimulatedLink
from gcs.shared.errors import Conflict
from sim.environment import AXES as ENV_AXES
from sim.environment import Environment

if TYPE_CHECKING:
    from gcs.flight.flight import Flight


@dataclass(frozen=True)
class Arm(Command):
    """``accept_vehicle_failsafes``: arm a vehicle whose own failsafe parameters are not what the
    station requires (docs/mavlink.md, "Arming"); the pilot's explicit choice, recorded."""

    name: ClassVar[str] = "arm"
    accept_vehicle_failsafes: bool = False

    def apply(self, f: Flight) -> Deferred | None:
        if isinstance(f.link, ArmingLink):  # the vehicle arms itself: it must say yes first
            return f.link.arming(f, arm=True, accept_vehicle_failsafes=self.accept_vehicle_failsafes)
        f.core.arm()
        return None

    def args(self) -> dict[str, Any]:
        """Recorded as before the override existed, unless it was used (then it shows)."""
        return {"accept_vehicle_failsafes": True} if self.accept_vehicle_failsafes else {}


@dataclass(frozen=True)
class Disarm(Command):
    name: ClassVar[str] = "disarm"
    in_replay: ClassVar[bool] = True

    def apply(self, f: Flight) -> Deferred | None:
        f.core.disarm()  # neutral from this tick, whatever the vehicle answers
        if isinstance(f.link, ArmingLink):
            return f.link.arming(f, arm=False)
        return None


@dataclass(frozen=True)
class SetModes(Command):
    """Engaging an auto mode holds the present depth or heading (bumpless transfer)."""

    name: ClassVar[str] = "set_modes"
    auto_depth: bool | None = None
    auto_heading: bool | None = None

    def apply(self, f: Flight) -> None:
        if isinstance(f.link, ModeLink):
            if self.auto_depth and (why := f.link.depth_held_by_vehicle() or f.link.auto_refusal("depth")):
                raise Conflict(why)
            if self.auto_heading and (why := f.link.heading_held_by_vehicle() or f.link.auto_refusal("heading")):
                raise Conflict(why)
        f.core.set_modes(auto_depth=self.auto_depth, auto_heading=self.auto_heading)


@dataclass(frozen=True)
class SetGains(Command):
    """New gains for one axis or both; an axis left out keeps its gains. Merged on the loop, so
    two pilots changing different axes at once both get what they asked for."""

    name: ClassVar[str] = "set_gains"
    depth: AxisGains | None = None
    yaw: AxisGains | None = None

    def apply(self, f: Flight) -> None:
        g = f.core.gains
        f.core.set_gains(GainSet(depth=self.depth or g.depth, yaw=self.yaw or g.yaw))

    def args(self) -> dict[str, Any]:
        return {k: (None if v is None else v.to_json()) for k, v in
                (("depth", self.depth), ("yaw", self.yaw))}


@dataclass(frozen=True)
class ApplyPreset(Command):
    name: ClassVar[str] = "apply_preset"
    preset: str = ""

    def apply(self, f: Flight) -> None:
        f.core.set_gains(preset(self.preset))


@dataclass(frozen=True)
class SetSetpoint(Command):
    name: ClassVar[str] = "set_setpoint"
    depth_m: float | None = None
    yaw_deg: float | None = None

    def apply(self, f: Flight) -> None:
        f.core.set_setpoint(depth_m=self.depth_m, yaw_deg=self.yaw_deg)


@dataclass(frozen=True)
class SetTrajectory(Command):
    """Waypoints ``[[t, value], ...]`` per axis, t relative to when the loop applies it.

    They are checked and turned into arrays where the command is made (the server, or a
    mission), not on the control loop: a legal trajectory has tens of thousands of waypoints,
    and everything the loop then does with it (the depth limit, the start from the present
    reference, the trajectory itself) costs it the same whatever their number. The arrays cross
    to the control process as they are (a memory copy to unpickle)."""

    name: ClassVar[str] = "set_trajectory"
    depth_m: tuple[Any, ...] | list[Any] | NDArray[np.float64] | None = None
    yaw_deg: tuple[Any, ...] | list[Any] | NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        for name in ("depth_m", "yaw_deg"):
            pts = getattr(self, name)
            if pts is not None and not isinstance(pts, np.ndarray):
                object.__setattr__(self, name, waypoint_array(name, pts))

    def apply(self, f: Flight) -> None:
        f.core.set_trajectory(depth_m=self.depth_m, yaw_deg=self.yaw_deg)

    def args(self) -> dict[str, Any]:
        """The waypoint arrays as they are: the loop publishes every accepted command, and
        turning twenty thousand waypoints into lists there cost it milliseconds; the recorder
        makes them JSON in the server (gcs.recording.schemas.jsonable)."""
        return {"depth_m": self.depth_m, "yaw_deg": self.yaw_deg}


@dataclass(frozen=True)
class CancelTrajectory(Command):
    name: ClassVar[str] = "cancel_trajectory"

    def apply(self, f: Flight) -> None:
        f.core.cancel_trajectory()


@dataclass(frozen=True)
class PilotInput(Command):
    """Manual axes in [-1, 1], fresh for the core's pilot timeout from when they are applied."""

    name: ClassVar[str] = "set_pilot_input"
    surge: float = 0.0
    sway: float = 0.0
    heave: float = 0.0
    yaw: float = 0.0

    def apply(self, f: Flight) -> None:
        f.core.set_pilot_input(f.clock.now(), surge=self.surge, sway=self.sway, heave=self.heave,
                               yaw=self.yaw)


@dataclass(frozen=True)
class SetDisturbance(Command):
    """The simulator's environment: extra buoyancy, damping per axis, current (simulator only)."""

    name: ClassVar[str] = "set_environment"
    buoyancy_n: float = 0.0
    damping_scale: dict[str, float] = field(default_factory=dict)
    current_mps: tuple[float, ...] = (0.0, 0.0, 0.0)

    def environment(self) -> Environment:
        return Environment(buoyancy_n=self.buoyancy_n,
                           damping_scale={**dict.fromkeys(ENV_AXES, 1.0), **self.damping_scale},
                           current_mps=cast(tuple[float, float, float], tuple(self.current_mps)))  # checked there

    def apply(self, f: Flight) -> None:
        if not f.link.simulated:
            raise Conflict("disturbances exist only on the simulator; this link is hardware")
        cast(SimulatedLink, f.link).set_environment(self.environment())  # a simulated link is one


@dataclass(frozen=True)
class Surface(Command):
    """Failsafe surfacing: the heave axis pushes up until disarmed (gcs.flight.core.StationCore.surface)."""

    name: ClassVar[str] = "surface"

    def apply(self, f: Flight) -> None:
        f.core.surface()


@dataclass(frozen=True)
class Hold(Command):
    """Hold the present depth and/or heading: stop any trajectory and engage the auto mode."""

    name: ClassVar[str] = "hold"
    depth: bool = False
    heading: bool = False

    def apply(self, f: Flight) -> None:
        core = f.core
        if core.trajectory_active():
            core.cancel_trajectory()
        # a vehicle holding depth itself (ArduSub's ALT_HOLD) already does what is asked
        depth = self.depth and not (isinstance(f.link, ModeLink) and f.link.depth_held_by_vehicle())
        core.set_modes(auto_depth=True if depth else None,
                       auto_heading=True if self.heading else None)


@dataclass(frozen=True)
class Rehold(Command):
    """After a gap in the sensor stream: re-hold the engaged auto modes where the vehicle is."""

    name: ClassVar[str] = "rehold"

    def apply(self, f: Flight) -> None:
        f.core.rehold()


# --- the control lease: applied by the server, which holds the lease --------------------------


@dataclass(frozen=True)
class TakeControl(Command):
    name: ClassVar[str] = "take_control"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    client_id: str = ""
    who: str = ""


@dataclass(frozen=True)
class ReleaseControl(Command):
    name: ClassVar[str] = "release_control"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    client_id: str = ""


# --- station internals: not recorded --------------------------------------------------------


@dataclass(frozen=True)
class PilotPresence(Command):
    """Whether a pilot holds the control lease (the no-pilot failsafe's input). The server
    sends it on every change and when it attaches; a control process that loses its server
    sets it to False itself."""

    name: ClassVar[str] = "pilot_presence"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    recorded: ClassVar[bool] = False
    connected: bool = False

    def apply(self, f: Flight) -> None:
        f.pilot_connected = self.connected


@dataclass(frozen=True)
class QueryStatus(Command):
    """The control side's status as of now, its loop timing as raw samples: the server
    computes the percentiles over any window itself (gcs.server.control_port), so a flood of status
    requests costs the tick no statistics, and it coalesces them to at most one in flight."""

    name: ClassVar[str] = "status"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    recorded: ClassVar[bool] = False

    def apply(self, f: Flight) -> dict[str, Any]:
        f.status_queries += 1
        return f.status(raw=True)


@dataclass(frozen=True)
class Shutdown(Command):
    """Disarm, neutral thrust, and stop the control loop (the station is stopping)."""

    name: ClassVar[str] = "shutdown"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    recorded: ClassVar[bool] = False

    def apply(self, f: Flight) -> None:
        f.core.disarm()
        f.link.neutral()
        f.loop.stop()


# --- system identification (gcs/identify): the manoeuvre and the nominal model ---------------
