"""Settled: the depth and heading errors inside their tolerances for a time, continuously.

One definition for the mission step ``wait_settled`` (:mod:`gcs.mission.runner`) and the
client's :meth:`gcs.client.Station.wait_settled`, so a script and a mission mean the same thing.
Time is the samples' own (vehicle time), so it holds under ``--time-scale`` too.
"""

from __future__ import annotations

import math


class Settle:
    def __init__(self, depth_tol_m: float | None, yaw_tol_deg: float | None, for_s: float):
        self.depth_tol_m, self.yaw_tol_deg, self.for_s = depth_tol_m, yaw_tol_deg, for_s
        self.since: float | None = None

    def within(self, depth_err_m: float, yaw_err_deg: float) -> bool:
        ok = True
        if self.depth_tol_m is not None:
            ok &= math.isfinite(depth_err_m) and abs(depth_err_m) <= self.depth_tol_m
        if self.yaw_tol_deg is not None:
            ok &= math.isfinite(yaw_err_deg) and abs(yaw_err_deg) <= self.yaw_tol_deg
        return bool(ok)

    def feed(self, t: float, depth_err_m: float, yaw_err_deg: float) -> bool:
        """One sample; True once the errors have stayed within for ``for_s`` seconds."""
        if not self.within(depth_err_m, yaw_err_deg):
            self.since = None
            return False
        if self.since is None:
            self.since = t
        return t - self.since >= self.for_s

    def held_s(self, t: float) -> float:
        return 0.0 if self.since is None else t - self.since

    def reset(self) -> None:
        self.since = None
