"""Vehicle-file overlays: identified parameters laid over a vehicle file.

An overlay (``gcs identify --out FILE``) names the vehicle file it changes and, per axis, the
parameters it identified, each with its value, unit, 95 % interval and source:

    [overlay]
    base = "l2rov"
    source = "dive-20261216-110203.mcap"

    [heave.inertia]
    value = 66.9
    ci95 = [66.1, 67.7]
    unit = "kg"
    source = "identified"

The values are what the vehicle's equations of motion contain per axis, so that a reader can
compare them with the file: heave inertia m - Z_w' (kg), linear damping Z_w (N s/m), quadratic
damping Z_|w|w (N s^2/m^2), net buoyancy B - W (N) and the thrusters' first-order time constant
(s); yaw inertia I_z - N_r' (kg m^2), N_r (N m s/rad), N_|r|r (N m s^2/rad^2), time constant.
:func:`apply_overlay` turns them back into the vehicle file's own fields (added mass, damping
vectors, net buoyancy, each thruster acting on that axis) and checks them as the file loader
does. The station uses the result as its nominal model; the simulator's plant never sees it.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from sim.errors import RangeError
from sim.vehicle import Vehicle

HEAVE, YAW = 2, 5
FORMAT = 1

#: (axis, parameter) -> (unit, what it is). The one list of what an overlay may hold.
PARAMETERS: dict[tuple[str, str], tuple[str, str]] = {
    ("heave", "inertia"): ("kg", "m - Z_w'"),
    ("heave", "linear_damping"): ("N s/m", "Z_w"),
    ("heave", "quadratic_damping"): ("N s^2/m^2", "Z_|w|w"),
    ("heave", "net_buoyancy"): ("N", "B - W"),
    ("heave", "time_constant"): ("s", "thruster lag"),
    ("yaw", "inertia"): ("kg m^2", "I_z - N_r'"),
    ("yaw", "linear_damping"): ("N m s/rad", "N_r"),
    ("yaw", "quadratic_damping"): ("N m s^2/rad^2", "N_|r|r"),
    ("yaw", "time_constant"): ("s", "thruster lag"),
}
#: Physical ranges a value must be in to be flown on (the same spirit as the file loader's).
_RANGES = {"inertia": (0.0, 1e4), "linear_damping": (0.0, 1e4), "quadratic_damping": (0.0, 1e5),
           "net_buoyancy": (-1e3, 1e3), "time_constant": (1e-4, 2.0)}


def axis_thrusters(vehicle: Vehicle, axis: str) -> list[int]:
    """The thrusters that act on an axis (non-zero row of the configuration matrix)."""
    row = vehicle.thruster_matrix()[HEAVE if axis == "heave" else YAW]
    return [i for i, v in enumerate(row) if abs(v) > 1e-9]


def nominal_values(vehicle: Vehicle) -> dict[tuple[str, str], float]:
    """The vehicle file's values of every overlay parameter."""
    M = vehicle.mass_matrix()
    out = {}
    for axis, j in (("heave", HEAVE), ("yaw", YAW)):
        out[(axis, "inertia")] = float(M[j, j])
        out[(axis, "linear_damping")] = vehicle.linear_damping[j]
        out[(axis, "quadratic_damping")] = vehicle.quadratic_damping[j]
        ths = axis_thrusters(vehicle, axis)
        out[(axis, "time_constant")] = float(np.mean([vehicle.thrusters[i].time_constant_s for i in ths])) \
            if ths else math.nan
    out[("heave", "net_buoyancy")] = vehicle.net_buoyancy_n
    return out


def values_of(overlay: object) -> dict[tuple[str, str], float]:
    """(axis, parameter) -> value of an overlay, checked: RangeError names the field."""
    if not isinstance(overlay, dict):
        raise RangeError("overlay", overlay, "an object", "overlay must be an object of axis tables")
    out = {}
    for axis in ("heave", "yaw"):
        table = overlay.get(axis) or {}
        if not isinstance(table, dict):
            raise RangeError(axis, table, "a table of parameters", f"{axis} must be a table of parameters")
        for name, entry in table.items():
            if (axis, name) not in PARAMETERS:
                allowed = ", ".join(p for a, p in PARAMETERS if a == axis)
                raise RangeError(f"{axis}.{name}", entry, allowed,
                                 f"{axis}.{name} is not an overlay parameter; allowed: {allowed}")
            v = entry.get("value") if isinstance(entry, dict) else entry
            lo, hi = _RANGES[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise RangeError(f"{axis}.{name}.value", v, f"[{lo:g}, {hi:g}] {PARAMETERS[(axis, name)][0]}")
            out[(axis, name)] = float(v)
    unknown = sorted(set(overlay) - {"overlay", "heave", "yaw"})
    if unknown:
        raise RangeError(unknown[0], overlay[unknown[0]], "overlay, heave, yaw",
                         f"{unknown[0]} is not a section of a vehicle overlay; allowed: overlay, heave, yaw")
    return out


def apply_overlay(vehicle: Vehicle, overlay: object) -> Vehicle:
    """The vehicle with the overlay's values in place of its own."""
    head = overlay.get("overlay") if isinstance(overlay, dict) else None
    if head is not None and not isinstance(head, dict):
        raise RangeError("overlay", head, "a table (base, source, ...)", "overlay must be a table (base, source, ...)")
    base = (head or {}).get("base")
    if base is not None and base != vehicle.name:
        raise RangeError("overlay.base", base, vehicle.name,
                         f"overlay.base = {base!r}: this overlay was identified on {base!r}, "
                         f"not on the station's vehicle {vehicle.name!r}")
    vals = values_of(overlay)
    added = list(vehicle.added_mass)
    lin = list(vehicle.linear_damping)
    quad = list(vehicle.quadratic_damping)
    thrusters = list(vehicle.thrusters)
    changes = {}
    rigid = vehicle.rigid_body_mass_matrix()
    for axis, j in (("heave", HEAVE), ("yaw", YAW)):
        if (axis, "inertia") in vals:
            a = -(vals[(axis, "inertia")] - rigid[j, j])
            if a > 0.0:
                raise RangeError(f"{axis}.inertia.value", vals[(axis, "inertia")], f"> {rigid[j, j]:g} (rigid body)",
                                 f"{axis}.inertia = {vals[(axis, 'inertia')]:g} is less than the rigid body's "
                                 f"{rigid[j, j]:g}: added mass cannot be negative")
            added[j] = a
        lin[j] = vals.get((axis, "linear_damping"), lin[j])
        quad[j] = vals.get((axis, "quadratic_damping"), quad[j])
        if (axis, "time_constant") in vals:
            for i in axis_thrusters(vehicle, axis):
                thrusters[i] = replace(thrusters[i], time_constant_s=vals[(axis, "time_constant")])
    if ("heave", "net_buoyancy") in vals:
        changes["net_buoyancy_n"] = vals[("heave", "net_buoyancy")]
    return vehicle.with_changes(added_mass=tuple(added), linear_damping=tuple(lin), quadratic_damping=tuple(quad),
                                thrusters=tuple(thrusters), **changes)


def load_overlay(path: str | Path) -> dict[str, Any]:
    """Read an overlay file (TOML); ValueError says what is wrong with it."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ValueError(f"model = {str(path)!r}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"model = {str(path)!r} is not TOML: {exc}") from None
    return data


def _toml_value(v: object) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def dump_overlay(overlay: dict[str, Any], header: str = "") -> str:
    """The TOML text of an overlay (its own small shape: a header table, then one table per
    parameter of plain values and lists)."""
    lines = [f"# {h}" for h in header.splitlines()]
    info = overlay.get("overlay", {})
    lines.append("[overlay]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in info.items()]
    for axis in ("heave", "yaw"):
        for name, entry in (overlay.get(axis) or {}).items():
            lines.append("")
            lines.append(f"[{axis}.{name}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"
