"""What the identification commands do on the control loop (gcs.flight.commands.StartIdentification,
SetModel), and the model part of the flight's state.

Both run between ticks on the loop's thread, validate everything first and change nothing when
they refuse (RangeError naming the field: 422; Conflict: 409).
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.identify import manoeuvre as mv
from gcs.shared.errors import Conflict
from gcs.shared.units import fmt_heading
from sim.overlay import PARAMETERS, apply_overlay, nominal_values, values_of
from sim.simulator import DEFAULT_FLOOR_M, FLOOR_MARGIN_M  # the manoeuvre keeps above the floor as targets do


def axis_models(core) -> tuple[mv.AxisModel, mv.AxisModel]:
    """Heave and yaw of the core's nominal model, as the excitation needs them."""
    m = core.model
    amax = core.allocator.axis_max
    heave = mv.AxisModel(float(m.M[2, 2]), float(m.Dl[2]), float(m.B - m.W), float(amax[2]))
    yaw = mv.AxisModel(float(m.M[5, 5]), float(m.Dl[5]), 0.0, float(amax[5]))
    return heave, yaw


def depth_limit(max_depth_m: float, simulated: bool) -> float:
    """The deepest the manoeuvre may go: the station's depth limit, and on the simulator the
    pool's floor less a margin (a mission file is checked against the same)."""
    return min(max_depth_m, DEFAULT_FLOOR_M - FLOOR_MARGIN_M) if simulated else max_depth_m


def start_manoeuvre(f, c) -> dict:
    core = f.core
    if not core.armed:
        raise Conflict("the identification manoeuvre flies closed loop: arm first")
    if core.surfacing:
        raise Conflict("the vehicle is surfacing (failsafe): no manoeuvre until it is disarmed")
    heave, yaw = axis_models(core)
    limit = depth_limit(core.max_depth_m, f.link.simulated)
    # "where the vehicle is" is a measurement: at the surface its noise reads a little above it
    here_depth = min(max(core.last.depth_m, 0.0), limit) if core.last is not None else 0.0
    here_yaw = core.last.yaw_deg if core.last is not None else 0.0
    p = mv.plan(axes=c.axes, depth_m=here_depth if c.depth_m is None else c.depth_m,
                yaw_deg=here_yaw if c.yaw_deg is None else c.yaw_deg,
                depth_amplitude_m=c.depth_amplitude_m, yaw_amplitude_deg=c.yaw_amplitude_deg,
                duration_s=c.duration_s, seed=c.seed, heave=heave, yaw=yaw, depth_limit_m=limit)
    refs = mv.references(p, core.t, heave, yaw)
    core.set_modes(auto_depth=True if "depth_ref" in refs else None,
                   auto_heading=True if "yaw_ref" in refs else None)
    for attr, ref in refs.items():
        setattr(core, attr, ref)
    f.record_event("identification_started",
                   f"identification manoeuvre: {', '.join(p.axes)} around {p.depth_m:.2f} m and "
                   f"{fmt_heading(p.yaw_deg)}, "
                   f"±{p.depth_amplitude_m:g} m, ±{p.yaw_amplitude_deg:g}°, {p.duration_s:g} s (seed {p.seed})")
    return {"axes": list(p.axes), "depth_m": p.depth_m, "yaw_deg": p.yaw_deg, "duration_s": p.duration_s,
            "t0": core.t}


@dataclass(frozen=True)
class PreparedModel:
    """An overlay laid over a vehicle: the model vehicle, the feed-forward lead, and the state
    the station shows, built off the loop (gcs.flight.commands.SetModel.over)."""

    vehicle_name: str
    model: object
    lead_s: tuple[float, float]
    view: dict


def prepare_model(vehicle, overlay: dict | None) -> PreparedModel:
    """``vehicle`` with ``overlay`` as a nominal model. An identified thruster time constant
    also leads the feed-forward by that much (the vehicle file's is a guess, docs/paper.md §11,
    and is not acted on)."""
    if overlay is None:
        return PreparedModel(vehicle.name, vehicle, (0.0, 0.0), model_state(vehicle, None))
    vals = values_of(overlay)
    return PreparedModel(vehicle.name, apply_overlay(vehicle, overlay),
                         (vals.get(("heave", "time_constant"), 0.0), vals.get(("yaw", "time_constant"), 0.0)),
                         model_state(vehicle, overlay))


def set_model(f, overlay: dict | None, prepared: PreparedModel | None = None) -> None:
    core = f.core
    if core.trajectory_active():
        raise Conflict("the model cannot change while a trajectory runs (its feed-forward would jump): "
                              "wait for it to end or DELETE /api/v1/trajectory")
    if prepared is None or prepared.vehicle_name != f.vehicle.name:
        prepared = prepare_model(f.vehicle, overlay)  # made without the flight's vehicle at hand
    core.set_model(prepared.model, lead_s=prepared.lead_s)
    f.model_overlay = overlay
    f.model_view = prepared.view


def use_overlay(core, vehicle, overlay: dict | None) -> None:
    """Make ``vehicle`` with ``overlay`` the core's nominal model (at start-up)."""
    p = prepare_model(vehicle, overlay)
    core.set_model(p.model, lead_s=p.lead_s)


def model_state(vehicle, overlay: dict | None) -> dict:
    """The nominal model in use: per axis and parameter, the vehicle file's value, the value in
    use, and the overlay's interval and source."""
    base = nominal_values(vehicle)
    out = {"origin": "vehicle file" if overlay is None else "overlay",
           "vehicle": vehicle.name, "overlay": dict((overlay or {}).get("overlay") or {}),
           "parameters": {}}
    for (axis, name), (unit, symbol) in PARAMETERS.items():
        entry = ((overlay or {}).get(axis) or {}).get(name)
        used = base[(axis, name)] if entry is None else float(entry["value"] if isinstance(entry, dict) else entry)
        out["parameters"].setdefault(axis, {})[name] = {
            "unit": unit, "symbol": symbol, "file": base[(axis, name)], "value": used,
            "ci95": list(entry.get("ci95") or []) if isinstance(entry, dict) else [],
            "source": (entry.get("source", "overlay") if isinstance(entry, dict) else "overlay")
            if entry is not None else "vehicle file"}
    return out
