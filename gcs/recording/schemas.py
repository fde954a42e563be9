"""The channels of a dive file and their JSON schemas.

Every channel is JSON messages (``message_encoding = "json"``) described by a JSON Schema
(``schema encoding = "jsonschema"``), the combination Foxglove opens and plots without a plugin.
The telemetry schema is generated from :data:`gcs.shared.telemetry.FIELDS` and the dataclass's types,
so a field added there is recorded, described and exported without touching this package.

Foxglove's JSON Schema reader accepts one ``type`` per property (no ``["number", "null"]``) and
needs ``properties`` on every object, so the schemas keep to that. A float that is not finite
(NaN from a sensor glitch, an infinite linear region of a gain) cannot be written as JSON and is
stored as ``null``; the numbers where that can happen carry the annotation ``"nullable": true``
(ignored by Foxglove and by standard validators, honoured by the station's own checks).
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing

import numpy as np

from gcs.shared.telemetry import FIELDS, TelemetrySample
from sim.environment import AXES

TELEMETRY = "/telemetry"
COMMANDS = "/commands"
GAINS = "/gains"
DISTURBANCE = "/disturbance"
EVENTS = "/events"
ALARMS = "/alarms"
MISSION = "/mission"
MODEL = "/model"

#: MCAP metadata record names.
META_DIVE = "dive"
META_SUMMARY = "summary"
META_RECOVERY = "recovery"

NUMBER = {"type": "number", "nullable": True}


def _field_schema(f: dataclasses.Field, hint) -> dict:
    origin = typing.get_origin(hint)
    if hint is bool:
        return {"type": "boolean"}
    if hint is int:
        return {"type": "integer"}
    if hint is float:
        return dict(NUMBER)
    if origin is tuple:
        n = len(f.default)
        return {"type": "array", "items": dict(NUMBER), "minItems": n, "maxItems": n}
    raise TypeError(f"telemetry field {f.name}: no JSON type for {hint!r}")


def array_fields() -> dict[str, int]:
    """Telemetry fields holding a fixed-length array (thrust_n: one per thruster), with their
    length, taken from the dataclass default."""
    return {f.name: len(f.default) for f in dataclasses.fields(TelemetrySample)
            if isinstance(f.default, tuple)}


def telemetry_schema() -> dict:
    hints = typing.get_type_hints(TelemetrySample)
    props = {}
    for f in dataclasses.fields(TelemetrySample):
        unit, desc = FIELDS[f.name]
        props[f.name] = _field_schema(f, hints[f.name]) | {
            "description": f"{desc} [{unit}]" if unit else desc}
    return {
        "title": "l2rov.Telemetry",
        "description": "One control tick of the station (gcs/shared/telemetry.py)",
        "type": "object",
        "properties": props,
        "required": list(FIELDS),
    }


_AXIS_GAINS = {
    "type": "object",
    "properties": {
        "b_p": {"type": "number", "description": "proportional saturation level"},
        "d_p": {"type": "number", "nullable": True, "description": "linear region of P (null: infinite)"},
        "mu_p": {"type": "number"},
        "b_d": {"type": "number", "description": "derivative saturation level"},
        "d_d": {"type": "number", "nullable": True, "description": "linear region of D (null: infinite)"},
        "mu_d": {"type": "number"},
        "k_i": {"type": "number", "description": "integral gain"},
        "i_limit": {"type": "number", "description": "clamp of the integral term"},
    },
}

#: Free-form arguments: no declared properties (Foxglove still needs the key).
_FREE_OBJECT = {"type": "object", "properties": {}}

SCHEMAS: dict[str, dict] = {
    TELEMETRY: telemetry_schema(),
    COMMANDS: {
        "title": "l2rov.Command",
        "description": "A command the station accepted (from the API, the websocket or the station itself)",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
            "command": {"type": "string"},
            "args": _FREE_OBJECT,
            "source": {"type": "string", "description": "api | websocket | failsafe | station | mission"},
        },
        "required": ["t", "command", "args"],
    },
    GAINS: {
        "title": "l2rov.Gains",
        "description": "Gains in effect from this time on (at the dive's start and after each change)",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
            "source": {"type": "string", "description": "dive start | command"},
            "depth": _AXIS_GAINS,
            "yaw": _AXIS_GAINS,
        },
        "required": ["t", "source", "depth", "yaw"],
    },
    DISTURBANCE: {
        "title": "l2rov.Disturbance",
        "description": "Simulated environment in effect from this time on",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
            "source": {"type": "string", "description": "dive start | command"},
            "buoyancy_n": {"type": "number", "description": "extra upward force [N]"},
            "damping_scale": {"type": "object", "properties": {a: {"type": "number"} for a in AXES}},
            "current_mps": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
        },
        "required": ["t", "source", "buoyancy_n", "damping_scale", "current_mps"],
    },
    EVENTS: {
        "title": "l2rov.Event",
        "description": "Something the station did or noticed (failsafes, recorder notes)",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
            "kind": {"type": "string", "description": "the event's code"},
            "severity": {"type": "string"},
            "message": {"type": "string"},
            "data": _FREE_OBJECT,
        },
        "required": ["t", "kind", "message"],
    },
    ALARMS: {
        "title": "l2rov.Alarm",
        "description": "An alarm raised or cleared",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
            "event": {"type": "string", "enum": ["raised", "cleared"]},
            "code": {"type": "string"},
            "severity": {"type": "string"},
            "message": {"type": "string"},
        },
        "required": ["t", "event", "code", "severity", "message"],
    },
    MISSION: {
        "title": "l2rov.Mission",
        "description": "A mission the station flew: its start (with the whole file), each step, pauses, "
                       "and how it ended (gcs/mission)",
        "type": "object",
        "properties": {
            "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
            "mission_id": {"type": "string"},
            "name": {"type": "string"},
            "event": {"type": "string", "description": "started | step_started | step_done | paused | resumed "
                                                       "| completed | aborted | preempted | timed_out | failed"},
            "step": {"type": "integer", "nullable": True, "description": "step index from 0 (null: none yet)"},
            "step_type": {"type": "string", "nullable": True},
            "state": {"type": "string"},
            "message": {"type": "string"},
            "mission": _FREE_OBJECT,
            "args": _FREE_OBJECT,
            "result": _FREE_OBJECT,
        },
        "required": ["t", "mission_id", "name", "event", "message"],
    },
}

_MODEL_PARAMETER = {"type": "object", "properties": {
    "unit": {"type": "string"}, "symbol": {"type": "string"},
    "file": {"type": "number", "nullable": True, "description": "the vehicle file's value"},
    "value": {"type": "number", "nullable": True, "description": "the value the controller uses"},
    "ci95": {"type": "array", "items": {"type": "number"}, "description": "95 % interval (identified only)"},
    "source": {"type": "string"}}}
SCHEMAS[MODEL] = {
    "title": "l2rov.Model",
    "description": "The controller's nominal model from this time on (at the dive's start and after each change)",
    "type": "object",
    "properties": {
        "t": {"type": "number", "description": "vehicle time of the last tick [s]"},
        "source": {"type": "string", "description": "dive start | command"},
        "origin": {"type": "string", "description": "vehicle file | overlay"},
        "vehicle": {"type": "string"},
        "overlay": _FREE_OBJECT,
        "parameters": {"type": "object", "properties": {
            axis: {"type": "object", "properties": {p: _MODEL_PARAMETER for p in params}}
            for axis, params in (("heave", ("inertia", "linear_damping", "quadratic_damping", "net_buoyancy",
                                            "time_constant")),
                                 ("yaw", ("inertia", "linear_damping", "quadratic_damping", "time_constant")))}},
    },
    "required": ["t", "source", "origin", "parameters"],
}

TOPICS = tuple(SCHEMAS)


def _finite_or_none(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_finite_or_none(x) for x in v]
    if isinstance(v, dict):
        return {k: _finite_or_none(x) for k, x in v.items()}
    return v


def encode(obj: dict) -> bytes:
    """Compact JSON; a non-finite float becomes null (JSON has no NaN)."""
    try:
        return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite_or_none(obj), separators=(",", ":")).encode()


def jsonable(v):
    """Command arguments as JSON values: objects with ``to_json``/``to_dict`` and dataclasses are
    expanded, tuples become lists, anything else unknown becomes its repr."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):  # a trajectory's waypoints
        return jsonable(v.tolist())
    for name in ("to_json", "to_dict"):
        fn = getattr(v, name, None)
        if callable(fn):
            return jsonable(fn())
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return jsonable(dataclasses.asdict(v))
    return repr(v)


def meta_encode(d: dict) -> dict[str, str]:
    """MCAP metadata holds strings: strings are kept as they are (readable in Foxglove's
    metadata panel), every other value is JSON."""
    return {k: v if isinstance(v, str) else encode(v).decode() for k, v in d.items()}


def meta_decode(d: dict[str, str]) -> dict:
    """The inverse of :func:`meta_encode`, for the keys this station writes."""
    out = {}
    for k, v in d.items():
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v
    return out
