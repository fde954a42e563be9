"""A dive's summary, built from its messages as they are written (or read back).

The recorder feeds every message of a dive to a :class:`SummaryBuilder`, and so does recovery
when it rebuilds a truncated file, so a dive has one summary whatever way its file was closed.
The result is stored in the file itself (MCAP metadata ``summary``), which makes the dive list
cheap: it reads a few hundred bytes per file instead of every telemetry message.

The control criteria are those of :mod:`gcs.control.metrics`, taken over the samples during
which the axis's automatic mode was on: RMSE of the error, and the paper's INT (the sum of
|tau| over those samples) next to its literal time integral.
"""

from __future__ import annotations

import math
from array import array
from collections import Counter

import numpy as np

from gcs.control import metrics
from gcs.recording import schemas

#: Bumped when the summary's content changes; an older stored summary is recomputed.
SUMMARY_VERSION = 2
#: Resolution of the depth profile kept in the summary (the profile endpoint decimates it).
PROFILE_POINTS = 1000
#: A dive is *short* (armed at the surface for a moment: a slip of the finger, a check of the
#: arm button) when it lasted less than this and never went deeper than SHORT_MAX_DEPTH_M. The
#: dive log folds such dives away and the Model tab does not offer them; their files stay.
SHORT_MAX_S = 10.0
SHORT_MAX_DEPTH_M = 0.1


def _num(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def _since(x, t0: float | None) -> float | None:
    """Seconds from the dive's first sample (None when either is unknown)."""
    if x is None or t0 is None or not math.isfinite(x):
        return None
    return max(0.0, x - t0)


def _runs(mask: np.ndarray):
    """Slices of the consecutive True stretches of a boolean array."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        yield slice(int(start), int(stop))


def is_short(summary: dict) -> bool:
    """Whether a dive's summary is that of a short dive (:data:`SHORT_MAX_S`, :data:`SHORT_MAX_DEPTH_M`).
    A summary that does not say how long the dive lasted is not short: what is unknown is shown.
    No depth at all (no sample read) counts as never deeper."""
    duration = summary.get("duration_s")
    depth = summary.get("max_depth_m")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not math.isfinite(duration):
        return False
    if depth is not None and (isinstance(depth, bool) or not isinstance(depth, (int, float))):
        return False
    return duration < SHORT_MAX_S and (depth is None or depth <= SHORT_MAX_DEPTH_M)


def bucket_profile(time_s, depth_mean, depth_max, points: int) -> dict:
    """At most ``points`` time buckets: mean and max depth in each (empty buckets left out)."""
    time_s = np.asarray(time_s, dtype=float)
    depth_mean = np.asarray(depth_mean, dtype=float)
    depth_max = np.asarray(depth_max, dtype=float)
    ok = np.isfinite(depth_mean) & np.isfinite(depth_max) & np.isfinite(time_s)
    time_s, depth_mean, depth_max = time_s[ok], depth_mean[ok], depth_max[ok]
    n = time_s.size
    if n <= points:
        return {"time_s": time_s.tolist(), "depth_m": depth_mean.tolist(), "max_depth_m": depth_max.tolist()}
    span = max(time_s[-1] - time_s[0], 1e-12)
    k = np.minimum(((time_s - time_s[0]) / span * points).astype(np.int64), points - 1)
    counts = np.bincount(k, minlength=points)
    t_sum = np.bincount(k, weights=time_s, minlength=points)
    d_sum = np.bincount(k, weights=depth_mean, minlength=points)
    d_max = np.full(points, -np.inf)
    np.maximum.at(d_max, k, depth_max)
    keep = counts > 0
    return {
        "time_s": (t_sum[keep] / counts[keep]).tolist(),
        "depth_m": (d_sum[keep] / counts[keep]).tolist(),
        "max_depth_m": d_max[keep].tolist(),
    }


class SummaryBuilder:
    """Accumulates what the summary needs: a few telemetry columns and the alarm history."""

    def __init__(self):
        self.t = array("d")
        self.depth = array("d")
        self.depth_err = array("d")
        self.yaw_err = array("d")
        self.tau_heave = array("d")
        self.tau_yaw = array("d")
        self.auto_depth = array("b")
        self.auto_heading = array("b")
        self.counts: Counter[str] = Counter()
        self.alarms: list[dict] = []
        self._open_alarms: dict[str, dict] = {}
        #: the missions flown in the dive (gcs/mission): id, name, start, outcome
        self.missions: list[dict] = []

    _COLUMNS = ("t", "depth", "depth_err", "yaw_err", "tau_heave", "tau_yaw", "auto_depth", "auto_heading")

    def snapshot(self) -> SummaryBuilder:
        """A copy, safe to summarise while another thread keeps adding to this one."""
        snap = SummaryBuilder()
        cols = {name: getattr(self, name)[:] for name in self._COLUMNS}
        n = min(len(c) for c in cols.values())
        for name, c in cols.items():
            del c[n:]
            setattr(snap, name, c)
        snap.counts = self.counts.copy()
        snap.alarms = [dict(a) for a in list(self.alarms)]
        snap.missions = [dict(m) for m in list(self.missions)]
        return snap

    def add(self, topic: str, msg: dict) -> None:
        self.counts[topic] += 1
        if topic == schemas.TELEMETRY:
            self.t.append(_num(msg.get("t")))
            self.depth.append(_num(msg.get("depth_m")))
            self.depth_err.append(_num(msg.get("depth_err_m")))
            self.yaw_err.append(_num(msg.get("yaw_err_deg")))
            self.tau_heave.append(_num(msg.get("tau_heave_n")))
            self.tau_yaw.append(_num(msg.get("tau_yaw_nm")))
            self.auto_depth.append(bool(msg.get("auto_depth")))
            self.auto_heading.append(bool(msg.get("auto_heading")))
        elif topic == schemas.ALARMS:
            code = str(msg.get("code"))
            if msg.get("event") == "raised":
                if code in self._open_alarms:  # re-raised with a new message: keep the first
                    return
                a = {"code": code, "severity": msg.get("severity"), "message": msg.get("message"),
                     "raised_t": _num(msg.get("t")), "cleared_t": None}
                self._open_alarms[code] = a
                self.alarms.append(a)
            elif msg.get("event") == "cleared" and code in self._open_alarms:
                self._open_alarms.pop(code)["cleared_t"] = _num(msg.get("t"))
        elif topic == schemas.MISSION:
            self._mission(msg)

    def _mission(self, msg: dict) -> None:
        event, mid = msg.get("event"), msg.get("mission_id")
        if event == "started":
            self.missions.append({"id": mid, "name": msg.get("name"), "started_t": _num(msg.get("t")),
                                  "outcome": None, "reason": None, "ended_t": None})
        elif event in ("completed", "aborted", "preempted", "timed_out", "failed"):
            for m in self.missions:
                if m["id"] == mid:
                    m.update(outcome=event, reason=msg.get("message"), ended_t=_num(msg.get("t")))

    def result(self) -> dict:
        t = np.frombuffer(self.t, dtype=float) if len(self.t) else np.zeros(0)
        n = t.size
        t0 = float(t[0]) if n else None
        depth = np.frombuffer(self.depth, dtype=float) if n else np.zeros(0)
        finite = depth[np.isfinite(depth)]
        out = {
            "version": SUMMARY_VERSION,
            "samples": n,
            "t_start": t0,
            "t_end": float(t[-1]) if n else None,
            "duration_s": float(t[-1] - t[0]) if n else 0.0,
            "max_depth_m": float(finite.max()) if finite.size else None,
            "mean_depth_m": float(finite.mean()) if finite.size else None,
            "rmse": {},
            "int": {},
            "auto_samples": {},
            "alarms": [self._relative(a, t0) for a in self.alarms],
            "missions": [self._mission_relative(m, t0) for m in self.missions],
            "messages": dict(self.counts),
        }
        axes = (
            ("depth", "depth_m", self.auto_depth, self.depth_err, self.tau_heave),
            ("yaw", "yaw_deg", self.auto_heading, self.yaw_err, self.tau_yaw),
        )
        for axis, err_name, auto, err, tau in axes:
            mask = np.frombuffer(auto, dtype=np.int8).astype(bool) if n else np.zeros(0, bool)
            e = np.frombuffer(err, dtype=float) if n else np.zeros(0)
            u = np.frombuffer(tau, dtype=float) if n else np.zeros(0)
            mask &= np.isfinite(e) & np.isfinite(u)
            out["auto_samples"][axis] = int(mask.sum())
            if not mask.any():
                out["rmse"][err_name] = None
                out["int"][axis] = None
                continue
            out["rmse"][err_name] = metrics.rmse(e[mask])
            tm, um = t[mask], u[mask]
            int_time = sum(metrics.int_time(t[r], u[r], t[r][0], t[r][-1]) for r in _runs(mask))
            out["int"][axis] = {"samples": metrics.int_samples(tm, um, tm[0], tm[-1]), "time": float(int_time)}
        out["profile"] = bucket_profile(t - (t0 or 0.0), depth, depth, PROFILE_POINTS) if n else \
            {"time_s": [], "depth_m": [], "max_depth_m": []}
        return out

    @staticmethod
    def _mission_relative(m: dict, t0: float | None) -> dict:
        return {"id": m["id"], "name": m["name"], "outcome": m["outcome"], "reason": m["reason"],
                "started_s": _since(m["started_t"], t0), "ended_s": _since(m["ended_t"], t0)}

    @staticmethod
    def _relative(a: dict, t0: float | None) -> dict:
        return {"code": a["code"], "severity": a["severity"], "message": a["message"],
                "raised_s": _since(a["raised_t"], t0), "cleared_s": _since(a["cleared_t"], t0)}
