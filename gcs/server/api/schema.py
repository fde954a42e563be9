"""``GET /api/v1/schema``: the station's definitions as data, for the dashboard and for scripts.

One document says what the API accepts and what the station publishes, built from the Python
definitions themselves, so a client never keeps its own copy of them:

* ``gains``: per axis (depth, yaw), every field of :class:`gcs.control.gains.AxisGains` with the
  range the station enforces (JSON Schema keywords ``minimum``, ``exclusiveMinimum``,
  ``maximum``, ``exclusiveMaximum``; ``"type": ["number", "null"]`` where null means infinity),
  the station's own wording of that range (``allowed``, as in its 422 messages), its unit,
  description and default; and the presets (:data:`gcs.control.gains.PRESETS`) as
  ``GET /api/v1/gains/presets`` gives them.
* ``trajectory``: the axes of ``POST /api/v1/trajectory`` with their units, and the paper's
  reference (the moves of ``gcs reproduce``) as waypoint rows ``[[t_s, value], ...]`` ready to be
  posted.
* ``telemetry``: every field of :mod:`gcs.shared.telemetry` in CSV column order, with unit, JSON type
  and description.
* ``control_rate_hz``: the range and default of the control rate (``gcs run --rate``).

The ranges are read from the validator rather than restated: each gain field is given a value
the station refuses, and the range it names in its refusal is parsed (and the test suite checks
the parsed range against the validator at its boundaries).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re

from fastapi import APIRouter, FastAPI

from gcs.control.gains import PAPER_CASE2, PRESETS, AxisGains, GainError
from gcs.control.reference import moves
from gcs.flight.loop import RATE_RANGE_HZ
from gcs.recording.schemas import telemetry_schema
from gcs.server.api.bodies import GainsIn, TrajectoryIn
from gcs.server.config import StationConfig
from gcs.shared.telemetry import FIELDS as TELEMETRY_FIELDS

SCHEMA_VERSION = 1

#: The closed-loop axes and the telemetry fields of what their laws act on: the error (P term),
#: its rate (D term) and the applied force or moment. The gains work in SI units and radians
#: (gcs.shared.units), so a telemetry unit in degrees is read in radians here.
AXIS_QUANTITIES = {
    "depth": {"error": "depth_err_m", "rate": "depth_rate_mps", "output": "tau_heave_n"},
    "yaw": {"error": "yaw_err_deg", "rate": "yaw_rate_dps", "output": "tau_yaw_nm"},
}

#: Values tried, in order, until the validator refuses one for a field (its refusal names the
#: allowed range).
_PROBES = (-1.0, math.nan, -math.inf, math.inf, 2.0)
_INTERVAL = re.compile(r"^\s*([\[(])\s*([^,\s]+)\s*,\s*([^\])\s]+)\s*([\])])")


def _si(unit: str) -> str:
    return unit.replace("deg", "rad")


def _telemetry_unit(name: str) -> str:
    return TELEMETRY_FIELDS[name][0]


def _allowed(name: str) -> str:
    """The range the gain validator names when it refuses a value of ``name``."""
    base = PAPER_CASE2.depth
    for probe in _PROBES:
        try:
            dataclasses.replace(base, **{name: probe})
        except GainError as exc:
            if exc.field == name:
                return exc.allowed
    raise RuntimeError(f"gain field {name}: the validator refuses none of {_PROBES}")


def _range_keywords(name: str, allowed: str, nullable: bool) -> dict:
    """JSON Schema keywords for an interval such as ``(0, inf]`` or ``[0, 1]``."""
    m = _INTERVAL.match(allowed)
    if not m:
        raise RuntimeError(f"gain field {name}: cannot read the range {allowed!r}")
    left, lo, hi, right = m.group(1), float(m.group(2)), float(m.group(3)), m.group(4)
    out: dict = {}
    if math.isfinite(lo):
        out["minimum" if left == "[" else "exclusiveMinimum"] = lo
    if math.isfinite(hi):
        out["maximum" if right == "]" else "exclusiveMaximum"] = hi
    infinite_allowed = (math.isinf(hi) and right == "]") or "null for inf" in allowed
    if infinite_allowed != nullable:
        raise RuntimeError(f"gain field {name}: range {allowed!r} but the API "
                           f"{'accepts' if nullable else 'refuses'} null")
    return out


def _nullable(json_schema: dict) -> bool:
    return any(s.get("type") == "null" for s in json_schema.get("anyOf", ()))


def _gain_units(q: dict[str, str]) -> dict[str, str]:
    e, r, u = q["error"], q["rate"], q["output"]
    return {"b_p": f"{u}/{e}^mu", "d_p": e, "mu_p": "", "b_d": f"{u}/({r})^mu", "d_d": r, "mu_d": "",
            "k_i": f"{u}/({e}*s)", "i_limit": u}


def _term(name: str) -> str:
    return {"p": "p", "d": "d"}.get(name.rsplit("_", 1)[-1], "i")


def gain_fields() -> dict[str, dict]:
    """Per gain field (in :class:`AxisGains` order): the range keywords, ``allowed``, ``nullable``,
    description and default, as ``PUT /api/v1/gains/{axis}`` validates them. Unit-free."""
    body = GainsIn.model_json_schema()["properties"]
    out = {}
    for f in dataclasses.fields(AxisGains):
        model_field = GainsIn.model_fields[f.name]
        nullable = _nullable(body[f.name])
        allowed = _allowed(f.name)
        spec = {"type": ["number", "null"] if nullable else "number",
                **_range_keywords(f.name, allowed, nullable),
                "allowed": allowed}
        if nullable:
            spec["null_means"] = "infinity"
        spec["description"] = model_field.description
        spec["required"] = model_field.is_required()
        if not model_field.is_required():
            spec["default"] = model_field.default
        out[f.name] = spec
    return out


def _axis(name: str, fields: dict[str, dict]) -> dict:
    q = {k: _si(_telemetry_unit(v)) for k, v in AXIS_QUANTITIES[name].items()}
    units = _gain_units(q)
    return {
        "units": q,
        "terms": {"p": {"h": "error", "h_unit": q["error"], "u_unit": q["output"]},
                  "d": {"h": "error rate", "h_unit": q["rate"], "u_unit": q["output"]}},
        "fields": {f: {**spec, "term": _term(f), "unit": units[f]} for f, spec in fields.items()},
    }


def paper_reference() -> dict[str, list[list[float]]]:
    """The references of ``gcs reproduce`` as ``POST /api/v1/trajectory`` waypoint rows."""
    from gcs.offline.paper import reproduce as rp  # on first use: it pulls in the simulator

    return {"depth_m": [[t, v] for t, v in moves(rp.DEPTH_MOVES, rp.DURATION_S)],
            "yaw_deg": [[t, v] for t, v in moves(rp.YAW_MOVES, rp.DURATION_S)]}


def _telemetry() -> dict[str, dict]:
    props = telemetry_schema()["properties"]
    out = {}
    for name, (unit, desc) in TELEMETRY_FIELDS.items():
        p = props[name]
        row = {"unit": unit, "type": p["type"], "description": desc}
        if p["type"] == "array":
            row["length"] = p["maxItems"]
        out[name] = row
    return out


def _field_default(cls, name: str):
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


def schema_document() -> dict:
    """The whole document served at ``GET /api/v1/schema`` (JSON-able; no station state)."""
    fields = gain_fields()
    traj = TrajectoryIn.model_fields
    lo, hi = RATE_RANGE_HZ
    return {
        "schema_version": SCHEMA_VERSION,
        "gains": {
            "fields": list(fields),
            "axes": {axis: _axis(axis, fields) for axis in AXIS_QUANTITIES},
            "presets": {name: g.to_json() for name, g in PRESETS.items()},
        },
        "trajectory": {
            "time_unit": "s",
            "axes": {name: {"unit": _telemetry_unit(name), "description": f.description}
                     for name, f in traj.items()},
            "paper_reference": paper_reference(),
        },
        "telemetry": {"fields": _telemetry()},
        "control_rate_hz": {"minimum": lo, "maximum": hi,
                            "default": _field_default(StationConfig, "rate_hz")},
    }


@functools.cache
def _cached() -> dict:
    return schema_document()


def router(station=None) -> APIRouter:
    r = APIRouter(prefix="/api/v1", tags=["schema"])

    @r.get("/schema")
    def get_schema() -> dict:
        """Gain fields with ranges and units, presets, the paper's reference trajectory,
        telemetry fields with units, the control rate range."""
        return _cached()

    return r


def install(app: FastAPI, station) -> None:
    """Add ``GET /api/v1/schema`` (authenticated like every route under /api/ but the health
    check)."""
    app.include_router(router(station))
