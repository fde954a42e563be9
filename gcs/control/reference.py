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
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True, slots=True)
class RefSample:
    pos: float
    vel: float
    acc: float


class Setpoint:
    def __init__(self, value: float):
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

    def __init__(self, waypoints, t0: float = 0.0, field: str = "waypoints"):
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
        self.points = pts
        self.t0 = float(t0)
        self._t = np.array([p[0] for p in pts])
        self._v = np.array([p[1] for p in pts])
        self._out = np.zeros(3)
        self._shown: tuple | None = None  # (conv, [[t, conv(v)], ...]) once shown

    @property
    def duration(self) -> float:
        return self.points[-1][0]

    def done(self, t: float) -> bool:
        return t - self.t0 >= self.points[-1][0]

    def shown(self, conv) -> list:
        """The waypoints as ``[[t, conv(value)], ...]`` for the flight's state, built once: the
        state is read several times a second and a manoeuvre can have thousands of waypoints."""
        cached = self._shown
        if cached is None or cached[0] is not conv:
            self._shown = cached = (conv, [[t, conv(v)] for t, v in self.points])
        return cached[1]

    def sample(self, t: float) -> RefSample:
        out = self._out
        minjerk_sample(self._t, self._v, len(self.points), t - self.t0, out)
        return RefSample(float(out[0]), float(out[1]), float(out[2]))


@njit(cache=True)
def minjerk_sample(ts, vs, n: int, tau: float, out):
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


def moves(segments, hold_until: float | None = None):
    """Waypoints from minimum-jerk moves ``[(t_start, t_end, v_from, v_to), ...]``."""
    pts: list[tuple[float, float]] = []
    for ts, te, va, vb in segments:
        if not pts or pts[-1][0] < ts:
            pts.append((ts, va))
        pts.append((te, vb))
    if hold_until is not None and hold_until > pts[-1][0]:
        pts.append((hold_until, pts[-1][1]))
    return pts
