"""Commands as messages: one small typed command per action, applied by the control loop.

The API handlers, the websocket and the failsafes never change the controller's state
themselves. They build one of the commands below and hand it to the control side
(:meth:`gcs.flight.flight.Flight.submit`, through :mod:`gcs.server.control_port`), which applies it at one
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
raises :class:`gcs.flight.core.CommandError` (422) or :class:`gcs.shared.errors.Conflict` (409) to refuse.

Every command class registers itself by its name when it is defined (:data:`REGISTRY`), and
this package imports every module that defines one, with what their ``apply`` needs: a process
that has imported ``gcs.flight.commands`` can unpickle and apply any command without importing
anything more (the control process does so before its first tick).

- :mod:`gcs.flight.commands.base`: the command's shape and the registry;
- :mod:`gcs.flight.commands.flight`: arming, modes, gains, set-points, trajectories, pilot input,
  failsafe actions, the control lease, status;
- :mod:`gcs.flight.commands.identify`: the identification manoeuvre and the nominal model;
- :mod:`gcs.flight.commands.vehicle`: what a MAVLink vehicle does on its own, and its modes.
"""

from __future__ import annotations

from gcs.flight.commands.base import REGISTRY, Command
from gcs.flight.commands.flight import (
    ApplyPreset,
    Arm,
    CancelTrajectory,
    Disarm,
    Hold,
    PilotInput,
    PilotPresence,
    QueryStatus,
    Rehold,
    ReleaseControl,
    SetDisturbance,
    SetGains,
    SetModes,
    SetSetpoint,
    SetTrajectory,
    Shutdown,
    Surface,
    TakeControl,
)
from gcs.flight.commands.identify import SetModel, StartIdentification
from gcs.flight.commands.vehicle import VEHICLE_FACTS, SetVehicleAuthority, SetVehicleMode, VehicleDisarmed

__all__ = [
    "REGISTRY", "VEHICLE_FACTS", "ApplyPreset", "Arm", "CancelTrajectory", "Command", "Disarm", "Hold",
    "PilotInput", "PilotPresence", "QueryStatus", "Rehold", "ReleaseControl", "SetDisturbance", "SetGains",
    "SetModel", "SetModes", "SetSetpoint", "SetTrajectory", "SetVehicleAuthority", "SetVehicleMode", "Shutdown",
    "StartIdentification", "Surface", "TakeControl", "VehicleDisarmed",
]
