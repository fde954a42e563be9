"""Vehicle parameters, loaded from one data file per vehicle.

A vehicle file (``sim/vehicles/<name>.toml``) is the single source of a vehicle's parameters:
the simulator reads it as its true plant, the station reads the same file for the nominal model
in its feed-forward and buoyancy compensation, for thruster allocation and for the 3D view.
Everything here is SI, with Fossen's sign conventions (added-mass derivatives negative, damping
given as the positive diagonal of D).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.jit import njit

VEHICLE_DIR = Path(__file__).parent / "vehicles"


@dataclass(frozen=True)
class Thruster:
    """One thruster: where it pushes, along which body axis, and how hard it can."""

    name: str
    position_m: tuple[float, float, float]
    direction: tuple[float, float, float]
    max_forward_n: float
    max_reverse_n: float
    time_constant_s: float



@dataclass(frozen=True)
class Sensors:
    """Sensor rates and noise levels of the vehicle's depth and attitude sensors."""

    rate_hz: float
    depth_noise_m: float
    pressure_resolution_pa: float
    attitude_noise_deg: float
    gyro_noise_dps: float


@dataclass(frozen=True)
class ArduSubFrame:
    """How an ArduSub autopilot knows this vehicle (the ``[ardusub]`` table of its file): the
    ``FRAME_CONFIG`` value whose motor layout matches the thrusters listed, and which thruster
    is ArduSub's motor 1, 2, ... (``motors``, thruster names in motor order)."""

    frame_config: int
    motors: tuple[str, ...]
    firmware: str = ""


@dataclass(frozen=True)
class Vehicle:
    """All parameters of one vehicle. Build with :func:`load_vehicle`."""

    name: str
    description: str
    mass_kg: float
    inertia_kgm2: tuple[tuple[float, float, float], ...]
    added_mass: tuple[float, ...]
    linear_damping: tuple[float, ...]
    quadratic_damping: tuple[float, ...]
    net_buoyancy_n: float
    gravity_mps2: float
    water_density_kgm3: float
    cg_m: tuple[float, float, float]
    cb_m: tuple[float, float, float]
    hull_size_m: tuple[float, float, float]
    max_depth_m: float
    waterline_band_m: float
    sensors: Sensors
    thrusters: tuple[Thruster, ...]
    #: set for a vehicle flown through an ArduSub autopilot (``--link mavlink:...``)
    ardusub: ArduSubFrame | None = None

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_mps2

    @property
    def buoyancy_n(self) -> float:
        return self.weight_n + self.net_buoyancy_n

    def rigid_body_mass_matrix(self) -> NDArray[np.float64]:
        """M_RB about the body origin (Fossen 2011, eq 3.44), with r_g the centre of gravity."""
        m = self.mass_kg
        rg = np.asarray(self.cg_m)
        s = skew(rg)
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * s
        M[3:, :3] = m * s
        M[3:, 3:] = np.asarray(self.inertia_kgm2) - m * s @ s
        return M

    def added_mass_matrix(self) -> NDArray[np.float64]:
        """M_A = -diag(X_u', Y_v', Z_w', K_p', M_q', N_r'), positive definite."""
        return -np.diag(self.added_mass)

    def mass_matrix(self) -> NDArray[np.float64]:
        """M = M_RB + M_A (eq 3); the paper's eq 4 keeps only its diagonal (docs/paper.md §13)."""
        return self.rigid_body_mass_matrix() + self.added_mass_matrix()

    def thruster_matrix(self) -> NDArray[np.float64]:
        """The 6 x n configuration matrix T with tau = T f: column i is (F_i, r_i x F_i), with the
        signs that eq 15 leaves out (docs/paper.md §9)."""
        cols = []
        for th in self.thrusters:
            d = np.asarray(th.direction, dtype=float)
            d = d / np.linalg.norm(d)
            r = np.asarray(th.position_m, dtype=float)
            cols.append(np.concatenate([d, np.cross(r, d)]))
        return np.array(cols).T

    def thruster_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lowest, highest) force of each thruster, N."""
        lo = np.array([-t.max_reverse_n for t in self.thrusters])
        hi = np.array([t.max_forward_n for t in self.thrusters])
        return lo, hi

    def with_changes(self, **changes: Any) -> Vehicle:
        """A copy with some parameters changed (Monte-Carlo runs, perturbed plants)."""
        return replace(self, **changes)


@njit(cache=True)
def command_to_force(c: float, lo: float, hi: float) -> float:
    """The thrusters' map from a normalised command in [-1, 1] to steady thrust: linear on each
    side (the BTD150's near-linear force/voltage curve of the paper's Figure 6; docs/paper.md
    §11), up to ``hi`` forward and down to ``lo`` in reverse (``Vehicle.thruster_limits``)."""
    c = min(max(c, -1.0), 1.0)
    return c * hi if c >= 0.0 else -c * lo


@njit(cache=True)
def force_to_command(f: float, lo: float, hi: float) -> float:
    """The inverse of :func:`command_to_force`, for a force already within the limits."""
    return f / hi if f >= 0.0 else f / -lo


@njit(cache=True)
def _map(x: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], inverse: bool,
         out: NDArray[np.float64]) -> None:
    for i in range(x.size):
        out[i] = force_to_command(x[i], lo[i], hi[i]) if inverse else command_to_force(x[i], lo[i], hi[i])


def _elementwise(x: ArrayLike, lo: ArrayLike, hi: ArrayLike, inverse: bool) -> NDArray[np.float64]:
    xs, los, his = (np.array(a, dtype=float).ravel()
                    for a in np.broadcast_arrays(np.asarray(x, dtype=float), lo, hi))
    out = np.empty_like(xs)
    _map(xs, los, his, inverse, out)
    return out


def forces_from_commands(commands: ArrayLike, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`command_to_force` over (6,) or (N, 6) arrays; the simulator, the batch and the
    station all use this one map."""
    shape = np.broadcast_shapes(np.shape(commands), np.shape(lo))
    return _elementwise(commands, lo, hi, False).reshape(shape)


def commands_from_forces(forces: ArrayLike, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`force_to_command` over arrays."""
    shape = np.broadcast_shapes(np.shape(forces), np.shape(lo))
    return _elementwise(forces, lo, hi, True).reshape(shape)


def skew(a: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """S(a) with S(a) b = a x b (the one definition; sim.model uses it too)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def available_vehicles() -> list[str]:
    return sorted(p.stem for p in VEHICLE_DIR.glob("*.toml"))


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load a vehicle by preset name (``l2rov``, ``bluerov2``) or from a TOML file path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = VEHICLE_DIR / f"{name_or_path}.toml"
    if not path.exists():
        raise ValueError(
            f"vehicle = {str(name_or_path)!r} is not known; available: {', '.join(available_vehicles())}"
        )
    with path.open("rb") as f:
        data = tomllib.load(f)
    return _from_dict(data, str(path))


def _vec(data: dict[str, Any], key: str, n: int, where: str) -> tuple[float, ...]:
    v = data[key]
    if len(v) != n or not all(math.isfinite(float(x)) for x in v):
        raise ValueError(f"{where}: {key} = {v!r} must be {n} finite numbers")
    return tuple(float(x) for x in v)


def _vec3(data: dict[str, Any], key: str, where: str) -> tuple[float, float, float]:
    x, y, z = _vec(data, key, 3, where)
    return x, y, z


def _ardusub(t: dict[str, Any] | None, thrusters: tuple[Thruster, ...], where: str) -> ArduSubFrame | None:
    if t is None:
        return None
    names = [th.name for th in thrusters]
    motors = tuple(t["motors"])
    if sorted(motors) != sorted(names):
        raise ValueError(f"{where}: ardusub.motors = {list(motors)!r} must name each thruster once: {names}")
    return ArduSubFrame(frame_config=int(t["frame_config"]), motors=motors, firmware=str(t.get("firmware", "")))


def _from_dict(d: dict[str, Any], where: str) -> Vehicle:
    thrusters = tuple(
        Thruster(
            name=t["name"],
            position_m=_vec3(t, "position_m", where),
            direction=_vec3(t, "direction", where),
            max_forward_n=float(t["max_forward_n"]),
            max_reverse_n=float(t["max_reverse_n"]),
            time_constant_s=float(t["time_constant_s"]),
        )
        for t in d["thrusters"]
    )
    inertia = tuple(_vec3({"row": row}, "row", where) for row in d["inertia_kgm2"])
    v = Vehicle(
        name=d["name"],
        description=d.get("description", ""),
        mass_kg=float(d["mass_kg"]),
        inertia_kgm2=inertia,
        added_mass=_vec(d, "added_mass", 6, where),
        linear_damping=_vec(d, "linear_damping", 6, where),
        quadratic_damping=_vec(d, "quadratic_damping", 6, where),
        net_buoyancy_n=float(d["net_buoyancy_n"]),
        gravity_mps2=float(d["gravity_mps2"]),
        water_density_kgm3=float(d["water_density_kgm3"]),
        cg_m=_vec3(d, "cg_m", where),
        cb_m=_vec3(d, "cb_m", where),
        hull_size_m=_vec3(d, "hull_size_m", where),
        max_depth_m=float(d["max_depth_m"]),
        waterline_band_m=float(d["waterline_band_m"]),
        sensors=Sensors(**{k: float(x) for k, x in d["sensors"].items()}),
        thrusters=thrusters,
        ardusub=_ardusub(d.get("ardusub"), thrusters, where),
    )
    if len(thrusters) != 6:
        raise ValueError(f"{where}: {len(thrusters)} thrusters; this station drives exactly 6")
    if v.mass_kg <= 0 or any(a > 0 for a in v.added_mass):
        raise ValueError(f"{where}: mass must be > 0 and added-mass derivatives <= 0")
    return v
