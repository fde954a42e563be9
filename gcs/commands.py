"""Commands as messages: one small typed command per action, applied by the control loop.

The API handlers, the websocket and the failsafes never change the controller's state
themselves. They build one of the commands below and hand it to the control side
(:meth:`gcs.flight.Flight.submit`, through :mod:`gcs.control_port`), which applies it at one
defined point, the start of the next tick, before the sensor sample is read, and answers with
the result or the refusal. A tick therefore always sees a command either entirely or not at all,
and every command that took effect is published once on the bus (topic ``command``), which is
how it reaches the dive recording: a new command class is recorded without any change to the
recorder.

Each command says, as class attributes:

- ``name``: the stable name recorded in dive files (``set_setpoint``, ...);
- ``needs_control``: only the holder of the control lease may send it (flight commands);
- ``in_replay``: allowed while a recorded dive is on show (only disarm: stopping the thrusters
  must always be possible);
- ``recorded``: appears in the dive's ``/commands`` channel.

``apply(flight)`` validates completely before it changes anything (the core's methods do) and
raises :class:`gcs.core.CommandError` (422) or :class:`CommandConflict` (409) to refuse.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import ClassVar

import numpy as np

from gcs.control.gains import AxisGains, GainSet, preset
from sim.environment import AXES as ENV_AXES
from sim.environment import Environment


class CommandConflict(Exception):
    """A command that cannot apply in the station's present state (HTTP 409)."""


WAITING = object()


@dataclass
class Deferred:
    """The answer of a command that another party must confirm (a vehicle's COMMAND_ACK).

    ``apply`` returns it instead of a result; the flight calls ``poll()`` at the start of each
    tick until it returns something other than :data:`WAITING` (the result: the command took
    effect) or raises (the refusal), and only then answers the sender and records the command.
    """

    poll: object  # Callable[[], object]


@dataclass(frozen=True)
class Command:
    name: ClassVar[str] = "command"
    needs_control: ClassVar[bool] = True
    in_replay: ClassVar[bool] = False
    recorded: ClassVar[bool] = True

    def apply(self, f):  # pragma: no cover - every command overrides it
        """Change ``f`` (the :class:`gcs.flight.Flight`) or raise; may return a result."""
        raise NotImplementedError

    def args(self) -> dict:
        """The command's arguments as recorded (JSON-able)."""
        return asdict(self)


@dataclass(frozen=True)
class Arm(Command):
    """``accept_vehicle_failsafes``: arm a vehicle whose own failsafe parameters are not what the
    station requires (docs/mavlink.md, "Arming"); the pilot's explicit choice, recorded."""

    name: ClassVar[str] = "arm"
    accept_vehicle_failsafes: bool = False

    def apply(self, f):
        from gcs.link import ArmingLink

        if isinstance(f.link, ArmingLink):  # the vehicle arms itself: it must say yes first
            return f.link.arming(f, arm=True, accept_vehicle_failsafes=self.accept_vehicle_failsafes)
        f.core.arm()

    def args(self) -> dict:
        """Recorded as before the override existed, unless it was used (then it shows)."""
        return {"accept_vehicle_failsafes": True} if self.accept_vehicle_failsafes else {}


@dataclass(frozen=True)
class Disarm(Command):
    name: ClassVar[str] = "disarm"
    in_replay: ClassVar[bool] = True

    def apply(self, f):
        from gcs.link import ArmingLink

        f.core.disarm()  # neutral from this tick, whatever the vehicle answers
        if isinstance(f.link, ArmingLink):
            return f.link.arming(f, arm=False)


@dataclass(frozen=True)
class SetModes(Command):
    """Engaging an auto mode holds the present depth or heading (bumpless transfer)."""

    name: ClassVar[str] = "set_modes"
    auto_depth: bool | None = None
    auto_heading: bool | None = None

    def apply(self, f):
        from gcs.link import ModeLink

        if isinstance(f.link, ModeLink):
            if self.auto_depth and (why := f.link.depth_held_by_vehicle() or f.link.auto_refusal("depth")):
                raise CommandConflict(why)
            if self.auto_heading and (why := f.link.heading_held_by_vehicle() or f.link.auto_refusal("heading")):
                raise CommandConflict(why)
        f.core.set_modes(auto_depth=self.auto_depth, auto_heading=self.auto_heading)


@dataclass(frozen=True)
class SetGains(Command):
    """New gains for one axis or both; an axis left out keeps its gains. Merged on the loop, so
    two pilots changing different axes at once both get what they asked for."""

    name: ClassVar[str] = "set_gains"
    depth: AxisGains | None = None
    yaw: AxisGains | None = None

    def apply(self, f):
        g = f.core.gains
        f.core.set_gains(GainSet(depth=self.depth or g.depth, yaw=self.yaw or g.yaw))

    def args(self) -> dict:
        return {k: (None if v is None else v.to_json()) for k, v in
                (("depth", self.depth), ("yaw", self.yaw))}


@dataclass(frozen=True)
class ApplyPreset(Command):
    name: ClassVar[str] = "apply_preset"
    preset: str = ""

    def apply(self, f):
        f.core.set_gains(preset(self.preset))


@dataclass(frozen=True)
class SetSetpoint(Command):
    name: ClassVar[str] = "set_setpoint"
    depth_m: float | None = None
    yaw_deg: float | None = None

    def apply(self, f):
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
    depth_m: tuple | list | np.ndarray | None = None
    yaw_deg: tuple | list | np.ndarray | None = None

    def __post_init__(self):
        from gcs.control.reference import waypoint_array

        for name in ("depth_m", "yaw_deg"):
            pts = getattr(self, name)
            if pts is not None and not isinstance(pts, np.ndarray):
                object.__setattr__(self, name, waypoint_array(name, pts))

    def apply(self, f):
        f.core.set_trajectory(depth_m=self.depth_m, yaw_deg=self.yaw_deg)

    def args(self) -> dict:
        return {k: None if v is None else v.tolist() for k, v in (("depth_m", self.depth_m), ("yaw_deg", self.yaw_deg))}


@dataclass(frozen=True)
class CancelTrajectory(Command):
    name: ClassVar[str] = "cancel_trajectory"

    def apply(self, f):
        f.core.cancel_trajectory()


@dataclass(frozen=True)
class PilotInput(Command):
    """Manual axes in [-1, 1], fresh for the core's pilot timeout from when they are applied."""

    name: ClassVar[str] = "set_pilot_input"
    surge: float = 0.0
    sway: float = 0.0
    heave: float = 0.0
    yaw: float = 0.0

    def apply(self, f):
        f.core.set_pilot_input(f.clock.now(), surge=self.surge, sway=self.sway, heave=self.heave,
                               yaw=self.yaw)


@dataclass(frozen=True)
class SetDisturbance(Command):
    """The simulator's environment: extra buoyancy, damping per axis, current (simulator only)."""

    name: ClassVar[str] = "set_environment"
    buoyancy_n: float = 0.0
    damping_scale: dict = field(default_factory=dict)
    current_mps: tuple = (0.0, 0.0, 0.0)

    def environment(self) -> Environment:
        return Environment(buoyancy_n=self.buoyancy_n,
                           damping_scale={**dict.fromkeys(ENV_AXES, 1.0), **self.damping_scale},
                           current_mps=tuple(self.current_mps))

    def apply(self, f):
        if not f.link.simulated:
            raise CommandConflict("disturbances exist only on the simulator; this link is hardware")
        f.link.set_environment(self.environment())


@dataclass(frozen=True)
class Surface(Command):
    """Failsafe surfacing: the heave axis pushes up until disarmed (gcs.core.StationCore.surface)."""

    name: ClassVar[str] = "surface"

    def apply(self, f):
        f.core.surface()


@dataclass(frozen=True)
class Hold(Command):
    """Hold the present depth and/or heading: stop any trajectory and engage the auto mode."""

    name: ClassVar[str] = "hold"
    depth: bool = False
    heading: bool = False

    def apply(self, f):
        from gcs.link import ModeLink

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

    def apply(self, f):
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

    def apply(self, f):
        f.pilot_connected = self.connected


@dataclass(frozen=True)
class QueryStatus(Command):
    """The control side's status as of now, its loop timing as raw samples: the server
    computes the percentiles over any window itself (gcs.control_port), so a flood of status
    requests costs the tick no statistics, and it coalesces them to at most one in flight."""

    name: ClassVar[str] = "status"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    recorded: ClassVar[bool] = False

    def apply(self, f):
        f.status_queries += 1
        return f.status(raw=True)


@dataclass(frozen=True)
class Shutdown(Command):
    """Disarm, neutral thrust, and stop the control loop (the station is stopping)."""

    name: ClassVar[str] = "shutdown"
    needs_control: ClassVar[bool] = False
    in_replay: ClassVar[bool] = True
    recorded: ClassVar[bool] = False

    def apply(self, f):
        f.core.disarm()
        f.link.neutral()
        f.loop.stop()


# --- system identification (gcs/identify): the manoeuvre and the nominal model ---------------


@dataclass(frozen=True)
class StartIdentification(Command):
    """Fly the identification manoeuvre (gcs.identify.manoeuvre) around a working depth and
    heading (None: where the vehicle is), engaging the auto mode of each axis it excites. The
    recorded command is the dive's marker of the manoeuvre."""

    name: ClassVar[str] = "start_identification"
    axes: tuple = ("heave", "yaw")
    depth_m: float | None = None
    yaw_deg: float | None = None
    depth_amplitude_m: float = 0.2
    yaw_amplitude_deg: float = 30.0
    duration_s: float = 180.0
    seed: int = 0

    def apply(self, f):
        from gcs.identify.command import start_manoeuvre

        return start_manoeuvre(f, self)

    def args(self) -> dict:
        return {**asdict(self), "axes": list(self.axes)}


@dataclass(frozen=True)
class SetModel(Command):
    """The station's nominal model (feed-forward, buoyancy compensation, allocation): the
    vehicle file with an overlay of identified parameters laid over it (sim.overlay), or the
    vehicle file alone (``overlay=None``). The plant is never touched. Refused while a
    trajectory (or the identification manoeuvre) runs: its feed-forward would jump."""

    name: ClassVar[str] = "set_model"
    overlay: dict | None = None
    #: the overlay laid over the vehicle and the model state it gives, built where the command
    #: is made (:meth:`over`) so that the loop only swaps them in
    prepared: object | None = field(default=None, compare=False, repr=False)

    @classmethod
    def over(cls, vehicle, overlay: dict | None) -> SetModel:
        """The command for ``vehicle`` (the flight's), its model built here, off the loop;
        RangeError for an overlay that does not fit the vehicle."""
        from gcs.identify.command import prepare_model

        return cls(overlay=overlay, prepared=prepare_model(vehicle, overlay))

    def apply(self, f):
        from gcs.identify.command import set_model

        set_model(f, self.overlay, self.prepared)

    def args(self) -> dict:
        return {"overlay": self.overlay}
