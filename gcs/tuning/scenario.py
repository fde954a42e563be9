"""Scenarios for batch runs: what the vehicle is asked to do, under which disturbance, how long.

A scenario is a reference per closed-loop axis (timed waypoints joined by minimum-jerk moves,
:mod:`gcs.control.reference`), an environment (:class:`sim.environment.Environment`: extra
buoyancy, damping scale, current), a duration and a control rate. The vehicle starts at rest on
the first waypoint of each axis, as in the paper's reproduction (docs/paper.md §10). The three
built-in scenarios are the reproduction's own (``gcs.offline.paper.reproduce``), so a study of
``paper1`` flies exactly what ``gcs reproduce`` flies.

A scenario file (TOML or JSON) has::

    name = "descent"
    duration_s = 20.0                # (0, 600]
    rate_hz = 20.0                   # the station's range, [10, 100]
    depth_m = [[0, 0.3], [5, 0.8]]   # waypoints [t s, depth m]; or depth_moves = [[t0, t1, from, to], ...]
    yaw_deg = [[0, 0], [4, 45]]      # waypoints [t s, deg];   or yaw_moves = [[t0, t1, from, to], ...]
    [environment]                    # optional, as the disturbance API takes it
    buoyancy_n = 2.0
    damping_scale = { yaw = 1.5 }
    current_mps = [0.0, 0.0, 0.0]
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from gcs.control.reference import MinJerkTrajectory, moves
from gcs.flight.loop import RATE_RANGE_HZ
from gcs.shared.units import deg
from sim.environment import Environment
from sim.errors import RangeError

BUILTIN = ("paper1", "paper2", "paper2-literal")
MAX_DURATION_S = 600.0
MAX_WAYPOINTS = 64


@dataclass(frozen=True)
class Scenario:
    """One scenario. Yaw waypoints are in radians here (degrees only in files and JSON)."""

    name: str
    depth: tuple[tuple[float, float], ...]
    yaw: tuple[tuple[float, float], ...]
    environment: Environment = field(default_factory=Environment)
    duration_s: float = 30.0
    rate_hz: float = 20.0

    @property
    def n_ticks(self) -> int:
        """Control ticks of one run, both ends included (601 for 30 s at 20 Hz)."""
        return int(round(self.duration_s * self.rate_hz)) + 1

    def to_json(self) -> dict:
        return {"name": self.name, "duration_s": self.duration_s, "rate_hz": self.rate_hz,
                "depth_m": [list(p) for p in self.depth],
                "yaw_deg": [[t, math.degrees(v)] for t, v in self.yaw],
                "environment": self.environment.to_dict()}


def _paper(name: str) -> Scenario:
    from gcs.offline.paper import reproduce as rp

    env = {"paper1": "scenario1", "paper2": "scenario2", "paper2-literal": "scenario2_literal"}[name]
    return Scenario(
        name=name,
        depth=tuple(moves(rp.DEPTH_MOVES, rp.DURATION_S)),
        yaw=tuple((t, deg(v)) for t, v in moves(rp.YAW_MOVES, rp.DURATION_S)),
        environment=rp.SCENARIOS[env],
        duration_s=rp.DURATION_S,
        rate_hz=rp.RATE_HZ,
    )


def _number(field_: str, v, lo: float, hi: float, unit: str, *, open_lo: bool = False) -> float:
    allowed = f"{'(' if open_lo else '['}{lo:g}, {hi:g}] {unit}".rstrip()
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise RangeError(field_, v, allowed, f"{field_} = {v!r} is not a finite number in {allowed}")
    if v < lo or v > hi or (open_lo and v == lo):
        raise RangeError(field_, v, allowed)
    return float(v)


def _waypoints(field_: str, data: dict, key: str, max_value: float, to_rad: bool):
    """Waypoints from ``key`` ([[t, v], ...]) or ``key_moves`` ([[t0, t1, from, to], ...])."""
    base = key.split("_")[0]
    if f"{base}_moves" in data:
        rows = data[f"{base}_moves"]
        if not isinstance(rows, list) or not rows or not all(isinstance(r, list) and len(r) == 4 for r in rows):
            raise RangeError(f"{base}_moves", rows, "a non-empty list of [t_start, t_end, from, to]",
                             f"{base}_moves must be a non-empty list of [t_start, t_end, from, to]")
        pts = moves([tuple(r) for r in rows])
        field_ = f"{base}_moves"
    else:
        pts = data.get(key)
        if not isinstance(pts, list) or not pts or not all(isinstance(r, list) and len(r) == 2 for r in pts):
            raise RangeError(key, pts, "a non-empty list of [t, value]",
                             f"{key} = {pts!r} must be a non-empty list of [t s, value]")
    if len(pts) > MAX_WAYPOINTS:
        raise RangeError(field_, len(pts), f"at most {MAX_WAYPOINTS} waypoints")
    out = []
    for i, (t, v) in enumerate(pts):
        t = _number(f"{field_}[{i}].t", t, 0.0, MAX_DURATION_S, "s")
        if to_rad:
            v = deg(_number(f"{field_}[{i}].value", v, -3600.0, 3600.0, "deg"))
        else:
            v = _number(f"{field_}[{i}].value", v, 0.0, max_value, "m")
        out.append((t, v))
    try:
        MinJerkTrajectory(out, field=field_)
    except ValueError as exc:
        raise RangeError(field_, pts, "strictly increasing times", str(exc)) from None
    return tuple(out)


def scenario_from_dict(data: dict, *, max_depth_m: float = 100.0, name: str = "custom") -> Scenario:
    """A validated :class:`Scenario` from a file's or a request's content."""
    if not isinstance(data, dict):
        raise RangeError("scenario", data, "a table with depth_m, yaw_deg, duration_s",
                         f"scenario = {data!r} must be a table (depth_m, yaw_deg, duration_s, ...)")
    known = {"name", "duration_s", "rate_hz", "depth_m", "yaw_deg", "depth_moves", "yaw_moves", "environment"}
    for k in data:
        if k not in known:
            raise RangeError(f"scenario.{k}", data[k], ", ".join(sorted(known)),
                             f"scenario.{k}: unknown field; allowed: {', '.join(sorted(known))}")
    duration = _number("duration_s", data.get("duration_s", 30.0), 0.0, MAX_DURATION_S, "s", open_lo=True)
    rate = _number("rate_hz", data.get("rate_hz", 20.0), *RATE_RANGE_HZ, "Hz")
    env = data.get("environment", {})
    if not isinstance(env, dict):
        raise RangeError("environment", env, "a table (buoyancy_n, damping_scale, current_mps)")
    try:
        environment = Environment(
            buoyancy_n=float(env.get("buoyancy_n", 0.0)),
            damping_scale=dict(env.get("damping_scale", {})),
            current_mps=tuple(env.get("current_mps", (0.0, 0.0, 0.0))),
        )
    except RangeError as exc:
        raise RangeError(f"environment.{exc.field}", exc.value, exc.allowed, f"environment.{exc}") from None
    return Scenario(
        name=str(data.get("name", name)),
        depth=_waypoints("depth_m", data, "depth_m", max_depth_m, False),
        yaw=_waypoints("yaw_deg", data, "yaw_deg", 0.0, True),
        environment=environment,
        duration_s=duration,
        rate_hz=rate,
    )


def load_scenario(ref, *, max_depth_m: float = 100.0) -> Scenario:
    """A built-in name (``paper1``, ``paper2``, ``paper2-literal``), a dict, or a file path."""
    if isinstance(ref, Scenario):
        return ref
    if isinstance(ref, dict):
        return scenario_from_dict(ref, max_depth_m=max_depth_m)
    if isinstance(ref, str) and ref in BUILTIN:
        return _paper(ref)
    path = Path(str(ref))
    if not path.is_file():
        raise RangeError("scenario", ref, f"{', '.join(BUILTIN)} or a scenario file (.toml, .json)",
                         f"scenario = {ref!r} is neither a built-in ({', '.join(BUILTIN)}) nor a file")
    text = path.read_text()
    data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    return scenario_from_dict(data, max_depth_m=max_depth_m, name=path.stem)
