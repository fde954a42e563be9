"""The station's settings as Foxglove parameters: the gains of both axes, the auto modes and the
set-points, each one a parameter a Foxglove client reads, follows and (as the pilot) sets.

Names are dotted paths of the REST bodies, so a parameter says where its REST twin is:

* ``gains.<axis>.<field>`` for axis ``depth`` or ``yaw`` and each field of ``PUT /api/v1/gains/{axis}``
  (``b_p``, ``d_p``, ``mu_p``, ``b_d``, ``d_d``, ``mu_d``, ``k_i``, ``i_limit``). An infinite
  linear region (``d_p``/``d_d`` null in REST) is the string ``"inf"``: a parameter cannot carry an
  infinite number, and 0 or a null would mean something else.
* ``modes.auto_depth``, ``modes.auto_heading``: booleans, ``PUT /api/v1/modes``.
* ``setpoint.depth_m``, ``setpoint.yaw_deg``: numbers, ``PUT /api/v1/setpoint``.

A set becomes the same command REST would send, checked by the same domain objects, so an
out-of-range value is refused with the same words, naming the parameter.
"""

from __future__ import annotations

import math
from typing import Any

from gcs.control.gains import AXES, AxisGains
from gcs.flight import commands as cmd
from sim.errors import RangeError

GAIN_FIELDS = ("b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d", "k_i", "i_limit")
#: The gain fields where null (REST) or "inf" (here) means an infinite linear region.
INFINITE_OK = ("d_p", "d_d")
MODES = ("auto_depth", "auto_heading")
SETPOINTS = ("depth_m", "yaw_deg")
NAMES = tuple([f"gains.{a}.{f}" for a in AXES for f in GAIN_FIELDS]
              + [f"modes.{m}" for m in MODES] + [f"setpoint.{s}" for s in SETPOINTS])
INF = "inf"


def values(state: dict, setpoint: dict) -> dict[str, Any]:
    """Every parameter's value from the station's control state and its set-points now."""
    out: dict[str, Any] = {}
    for axis in AXES:
        g = state["gains"][axis]
        for f in GAIN_FIELDS:
            v = g.get(f)
            out[f"gains.{axis}.{f}"] = INF if v is None and f in INFINITE_OK else float(v)
    for m in MODES:
        out[f"modes.{m}"] = bool(state["modes"][m])
    for s in SETPOINTS:
        v = setpoint.get(s)
        out[f"setpoint.{s}"] = float(v) if v is not None else None
    return out


def _number(name: str, value: Any, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RangeError(name, value, allowed, f"{name} = {value!r} is not a finite number; allowed: {allowed}")
    return float(value)


def commands_for(changes: dict[str, Any], state: dict) -> list[cmd.Command]:
    """The commands that set ``changes`` (name -> value), at most one per REST body: gains of one
    axis together, the modes together, the set-points together. RangeError names the first
    parameter that is unknown or of the wrong kind; the ranges are the domain objects' own
    (checked when the commands are built, as REST does)."""
    gains: dict[str, dict[str, Any]] = {}
    modes: dict[str, bool] = {}
    setpoint: dict[str, float] = {}
    for name, value in changes.items():
        if name not in NAMES:
            raise RangeError("name", name, "one of " + ", ".join(NAMES),
                             f"{name!r} is no parameter of the station; parameters: {', '.join(NAMES)}")
        group, key = name.split(".", 1)
        if group == "gains":
            axis, f = key.split(".")
            if f in INFINITE_OK and value in (INF, None):
                v = None
            else:
                v = _number(name, value, '> 0 or "inf"' if f in INFINITE_OK else "a number in the gain's range")
            gains.setdefault(axis, {})[f] = v
        elif group == "modes":
            if not isinstance(value, bool):
                raise RangeError(name, value, "true or false",
                                 f"{name} = {value!r} is no boolean; allowed: true, false")
            modes[key] = value
        else:
            setpoint[key] = _number(name, value, "a number")
    out: list[cmd.Command] = []
    for axis, given in gains.items():
        current = dict(state["gains"][axis])
        try:
            new = AxisGains.from_json({**current, **given})
        except RangeError as exc:  # name the parameter, not the bare field
            field = f"gains.{axis}.{exc.field}"
            raise RangeError(field, exc.value, exc.allowed, str(exc).replace(exc.field, field, 1)) from exc
        out.append(cmd.SetGains(**{axis: new}))
    if modes:
        out.append(cmd.SetModes(**modes))
    if setpoint:
        out.append(cmd.SetSetpoint(**setpoint))
    return out
