"""References for the closed-loop axes: set-points and minimum-jerk trajectories.

A reference supplies position, velocity and acceleration, because NLPD+ feeds the latter two
forward (eq 58). A trajectory passes through timed waypoints; each segment is the quintic
minimum-jerk move s(x) = 10x^3 - 15x^4 + 6x^5, which starts and ends at rest with zero
acceleration, so chaining segments gives a reference that is smooth up to acceleration. Before
its first waypoint and after its last, a trajectory holds the end value. The paper shows its
trajectories only as figures; the reproduction's own are in docs/paper.md §10.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.jit import njit

#: what :meth:`MinJerkTrajectory.shown` applies to the waypoints' values (``float``: nothing)
Convert = Callable[[NDArray[np.float64]], ArrayLike]


@dataclass(frozen=True, slots=True)
class RefSample:
    pos: float
    vel: float
    acc: float


class Setpoint:
    def __init__(self, value: float) -> None:
        self.value = float(value)

    def sample(self, t: float) -> RefSample:
        return RefSample(self.value, 0.0, 0.0)

    def done(self, t: float) -> bool:
        return True

    @property
    def duration(self) -> float:
        return 0.0


class MinJerkTrajectory:
    """Waypoints ``[(t, value), ...]`` with strictly increasing t, in the caller's time base."""

    def __init__(self, waypoints: Iterable[tuple[float, float]], t0: float = 0.0,
                 field: str = "waypoints") -> None:
        pts = [(float(t), float(v)) for t, v in waypoints]
        if len(pts) < 1:
            raise ValueError(f"{field} = [] needs at least one [t, value] pair")
        for i, (t, v) in enumerate(pts):
            if not (math.isfinite(t) and math.isfinite(v)):
                raise ValueError(f"{field}[{i}] = [{t}, {v}] must be finite numbers")
            if i and t <= pts[i - 1][0]:
                raise ValueError(
                    f"{field}[{i}].t = {t} must be greater than the previous time {pts[i - 1][0]}"
                )
        self._init(np.array([p[0] for p in pts], dtype=float), np.array([p[1] for p in pts], dtype=float), t0)

    def _init(self, t: NDArray[np.float64], v: NDArray[np.float64], t0: float) -> None:
        self._t, self._v = t, v
        self.t0 = float(t0)
        self._out = np.zeros(3)
        self._shown: tuple[Convert, NDArray[np.float64]] | None = None  # (conv, [[t, conv(v)], ...]) once shown

    @classmethod
    def from_arrays(cls, t: NDArray[np.float64], v: NDArray[np.float64], t0: float = 0.0) -> MinJerkTrajectory:
        """From waypoints already checked (:func:`waypoint_array`, in the server): no loop over
        them, so a trajectory of any legal size costs the control loop the same."""
        self = cls.__new__(cls)
        self._init(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(v, dtype=float), t0)
        return self

    @property
    def points(self) -> list[tuple[float, float]]:
        return list(zip(self._t.tolist(), self._v.tolist(), strict=True))

    @property
    def duration(self) -> float:
        return float(self._t[-1])

    def done(self, t: float) -> bool:
        return bool(t - self.t0 >= self._t[-1])

    def shown(self, conv: Convert) -> NDArray[np.float64]:
        """The waypoints as an (n, 2) array of ``[t, conv(value)]`` rows for the flight's state,
        built once: the state is read several times a second and crosses to the server with
        every reply and status, and a trajectory can have twenty thousand waypoints. An array
        crosses as one buffer; the server makes it a list where it answers (gcs.server.station).
        ``conv`` takes an array (float: as they are)."""
        cached = self._shown
        if cached is None or cached[0] is not conv:
            v = self._v if conv is float else conv(self._v)
            shown = np.column_stack([self._t, v])
            shown.setflags(write=False)
            self._shown = cached = (conv, shown)
        return cached[1]

    def sample(self, t: float) -> RefSample:
        out = self._out
        minjerk_sample(self._t, self._v, len(self._t), t - self.t0, out)
        return RefSample(float(out[0]), float(out[1]), float(out[2]))


#: what a trajectory's waypoints may hold, per axis: (lowest, highest, unit) of their values (the
#: depth is also held to the station's maximum depth where the loop takes it)
WAYPOINT_RANGES = {"depth_m": (0.0, 11_000.0, " m"), "yaw_deg": (-3600.0, 3600.0, " deg")}


def waypoint_array(field: str, pts: object, lo: float | None = None, hi: float | None = None,
                   unit: str | None = None) -> NDArray[np.float64]:
    """``[[t, value], ...]`` checked (pairs of finite numbers, t in [0, 86400] s, value in
    [lo, hi], times strictly increasing) into an (n, 2) array; a RangeError names the first
    element that is wrong, its value and what is allowed. Run where a trajectory is received
    (the server), never on the control loop: it is proportional to the trajectory's size."""
    from sim.errors import RangeError

    if lo is None:
        lo, hi, unit = WAYPOINT_RANGES[field]
    elif hi is None:
        raise TypeError("waypoint_array: hi is required with lo")
    if not isinstance(pts, (list, tuple)) or not pts:
        raise RangeError(field, pts, "a non-empty list of [t, value]",
                         f"{field} must be a non-empty list of [t, value]")
    out = np.empty((len(pts), 2))
    for i, row in enumerate(pts):
        if not isinstance(row, (list, tuple)) or len(row) != 2:
            raise RangeError(f"{field}[{i}]", row, "[t, value]", f"{field}[{i}] = {row!r} must be a pair [t, value]")
        for j, (x, a, b, u) in enumerate(((row[0], 0.0, 86_400.0, " s"), (row[1], lo, hi, unit))):
            name = f"{field}[{i}][{j}]"
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise RangeError(name, x, f"[{a}, {b}]{u}", f"{name} = {x} is not a finite number")
            if not a <= x <= b:
                raise RangeError(name, x, f"[{a}, {b}]{u}")
            out[i, j] = x
        if i and out[i, 0] <= out[i - 1, 0]:
            raise RangeError(field, pts, "strictly increasing times",
                             f"{field}[{i}].t = {out[i, 0]:g} must be greater than the previous time "
                             f"{out[i - 1, 0]:g}")
    return out


@njit(cache=True)
def minjerk_sample(ts: NDArray[np.float64], vs: NDArray[np.float64], n: int, tau: float,
                   out: NDArray[np.float64]) -> None:
    """Position, velocity and acceleration at ``tau`` (time since the start) of the minimum-jerk
    path through the first ``n`` waypoints ``(ts[i], vs[i])``, into ``out[0:3]``. Compiled: the
    station's references and the batch runs call this one definition."""
    if tau <= ts[0]:
        out[0], out[1], out[2] = vs[0], 0.0, 0.0
        return
    if tau >= ts[n - 1]:
        out[0], out[1], out[2] = vs[n - 1], 0.0, 0.0
        return
    # the segment: the first waypoint at or after tau (binary search: an identification
    # manoeuvre has thousands of waypoints)
    lo, hi = 1, n - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if tau <= ts[mid]:
            hi = mid
        else:
            lo = mid + 1
    i = lo
    ta = ts[i - 1]
    va = vs[i - 1]
    T = ts[i] - ta
    x = (tau - ta) / T
    dv = vs[i] - va
    s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x * x * (1.0 - x) * (1.0 - x)
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    out[0] = va + dv * s
    out[1] = dv * ds / T
    out[2] = dv * dds / (T * T)


def moves(segments: Iterable[tuple[float, float, float, float]], hold_until: float | None = None
          ) -> list[tuple[float, float]]:
    """Waypoints from minimum-jerk moves ``[(t_start, t_end, v_from, v_to), ...]``."""
    pts: list[tuple[float, float]] = []
    for ts, te, va, vb in segments:
        if not pts or pts[-1][0] < ts:
            pts.append((ts, va))
        pts.append((te, vb))
    if hold_until is not None and hold_until > pts[-1][0]:
        pts.append((hold_until, pts[-1][1]))
    return pts
