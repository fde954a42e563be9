"""The identification manoeuvre: a closed-loop excitation of heave and yaw around a working point.

Least squares can only estimate what the data excite. Inertia shows in accelerations, damping in
velocities (linear and quadratic damping need a range of speeds to be told apart), buoyancy in
the mean force, and the thrusters' lag in how fast the commanded force changes. The reference
flown here has two parts, per axis:

* **pseudo-random moves** (a multi-level PRBS smoothed into minimum-jerk segments): the level
  switches at random times between random depths/headings within ± the amplitude, mostly
  to the other side of the working point, with random holds. They give large speeds and the
  low-frequency content. Each move lasts at least as long as the nominal model says the
  thrusters need to fly it with a margin (:func:`min_move_duration`), so NLPD+'s feed-forward
  stays inside the thrusters' range;
* **a multi-sine** of small amplitude (six frequencies from 0.2 to 1.5 Hz, Schroeder phases for
  a low crest factor), scaled so that each component asks for about the same force: the high
  frequency content that inertia and thruster lag need, at a few millimetres of depth.

The sum is tapered in and out over :data:`TAPER_S`, so it starts and ends on the working point at
rest. It is a :class:`gcs.control.reference.MinJerkTrajectory` (its waypoints are the moves), so
the station treats it as the trajectory it is: shown with its progress, cancelled by
``DELETE /api/v1/trajectory`` or a hold, and it blocks a model change while it runs. The deepest
point it can reach is checked against the depth limit before anything changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcs.control.reference import MinJerkTrajectory, RefSample, moves
from sim.errors import RangeError

AXES = ("heave", "yaw")
TAPER_S = 3.0
#: Fraction of an axis's maximum force that the moves' feed-forward may ask for (nominal model)
MOVE_BUDGET = 0.4
#: Force (fraction of the axis maximum) that each multi-sine component asks for
SINE_FORCE = 0.035
SINE_HZ = (0.2, 0.33, 0.5, 0.75, 1.0, 1.5)
#: Closest the manoeuvre comes to the surface, m (buoyancy changes as the hull breaks the water)
SURFACE_MARGIN_M = 0.1
DURATION_RANGE_S = (20.0, 7200.0)
DEPTH_AMPLITUDE_RANGE_M = (0.02, 5.0)
YAW_AMPLITUDE_RANGE_DEG = (2.0, 90.0)
MIN_JERK_PEAK_ACC = 10.0 / math.sqrt(3.0)  # max |s''| of 10x^3 - 15x^4 + 6x^5
MIN_JERK_PEAK_VEL = 1.875


@dataclass(frozen=True)
class AxisModel:
    """What the excitation needs of one axis of the nominal model: inertia, damping, the steady
    force it must hold (buoyancy) and the largest force the thrusters give on that axis."""

    inertia: float
    damping: float
    bias: float
    force_max: float


def min_move_duration(delta: float, ax: AxisModel, budget: float = MOVE_BUDGET) -> float:
    """Shortest minimum-jerk move of ``delta`` whose peak feed-forward (inertia times the peak
    acceleration plus damping times the peak speed, a bound since they peak apart) stays within
    ``budget`` of the axis's force, after the steady bias: budget T^2 - D 1.875 d T - M 5.77 d = 0."""
    room = budget * ax.force_max - abs(ax.bias)
    if room <= 0.0:
        raise RangeError("amplitude", delta, "a vehicle whose thrusters can hold its buoyancy",
                         "the thrusters cannot hold this vehicle's buoyancy with room to excite it")
    b = ax.damping * MIN_JERK_PEAK_VEL * abs(delta)
    c = ax.inertia * MIN_JERK_PEAK_ACC * abs(delta)
    return (b + math.sqrt(b * b + 4.0 * room * c)) / (2.0 * room)


def random_moves(rng: np.random.Generator, centre: float, amplitude: float, duration: float,
                 ax: AxisModel) -> list[tuple[float, float]]:
    """Waypoints of the pseudo-random moves: levels in centre +- amplitude, switching side with
    probability 0.8, each move at least :func:`min_move_duration` long, holds of 0-1.5 s."""
    segs = []
    t, level, side = TAPER_S, centre, 1.0
    end = duration - TAPER_S
    while True:
        if rng.random() < 0.8:
            side = -side
        target = centre + side * amplitude * rng.uniform(0.25, 1.0)
        T = max(min_move_duration(target - level, ax), rng.uniform(0.8, 2.5))
        if t + T + 0.5 + min_move_duration(centre - target, ax) > end:
            break
        segs.append((t, t + T, level, target))
        level = target
        t += T + rng.uniform(0.0, 1.5)
    if not segs:
        return [(0.0, centre), (duration, centre)]
    if level != centre:  # back on the working point before the taper ends
        T = min_move_duration(centre - level, ax)
        start = max(segs[-1][1], min(t, end - T))
        segs.append((start, start + T, level, centre))
    return moves(segs, hold_until=duration)


class ExcitationReference(MinJerkTrajectory):
    """Pseudo-random minimum-jerk moves plus a tapered multi-sine, with exact rate and
    acceleration (NLPD+ feeds both forward)."""

    def __init__(self, waypoints, t0: float, amps, freqs_hz, phases, field: str):
        super().__init__(waypoints, t0=t0, field=field)
        self.amps = np.asarray(amps, dtype=float)
        self.w = 2.0 * math.pi * np.asarray(freqs_hz, dtype=float)
        self.phases = np.asarray(phases, dtype=float)

    def _envelope(self, tau: float) -> tuple[float, float, float]:
        """Smooth 0 -> 1 -> 0 over the first and last TAPER_S (minimum-jerk ramps)."""
        D = self.duration
        for x0, sign in ((tau / TAPER_S, 1.0), ((D - tau) / TAPER_S, -1.0)):
            if x0 < 1.0:
                x = max(0.0, x0)
                s = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
                ds = 30.0 * x * x * (1.0 - x) * (1.0 - x) / TAPER_S * sign
                dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (TAPER_S * TAPER_S)
                return s, ds, dds
        return 1.0, 0.0, 0.0

    def sample(self, t: float) -> RefSample:
        base = super().sample(t)
        tau = t - self.t0
        if tau <= 0.0 or tau >= self.duration:
            return base
        arg = self.w * tau + self.phases
        s = float(self.amps @ np.sin(arg))
        ds = float(self.amps @ (self.w * np.cos(arg)))
        dds = float(-(self.amps @ (self.w * self.w * np.sin(arg))))
        e, de, dde = self._envelope(tau)
        return RefSample(base.pos + e * s, base.vel + de * s + e * ds,
                         base.acc + dde * s + 2.0 * de * ds + e * dds)


def sine_amplitudes(ax: AxisModel, freqs_hz=SINE_HZ, force: float = SINE_FORCE) -> np.ndarray:
    """Amplitude of each component for the same force: force / |-M w^2 + j D w|."""
    w = 2.0 * math.pi * np.asarray(freqs_hz)
    return force * ax.force_max / (w * np.sqrt((ax.inertia * w) ** 2 + ax.damping ** 2))


def schroeder_phases(n: int) -> np.ndarray:
    k = np.arange(1, n + 1)
    return -math.pi * k * (k - 1) / n


@dataclass(frozen=True)
class ManoeuvrePlan:
    """Everything the manoeuvre will fly, decided before anything changes."""

    axes: tuple[str, ...]
    depth_m: float
    yaw_deg: float
    depth_amplitude_m: float
    yaw_amplitude_deg: float
    duration_s: float
    seed: int
    depth_waypoints: list | None
    yaw_waypoints: list | None


def _number(field: str, v, lo: float, hi: float, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise RangeError(field, v, f"[{lo:g}, {hi:g}] {unit}".rstrip())
    return float(v)


def plan(*, axes, depth_m: float, yaw_deg: float, depth_amplitude_m: float, yaw_amplitude_deg: float,
         duration_s: float, seed: int, depth_limit_m: float, heave: AxisModel, yaw: AxisModel) -> ManoeuvrePlan:
    """Check every argument against its range (the depth range against ``depth_limit_m``) and
    draw the moves. Raises RangeError naming the field."""
    axes = tuple(axes)
    if not axes or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
        raise RangeError("axes", list(axes), "a non-empty subset of heave, yaw",
                         f"axes = {list(axes)!r}: choose heave, yaw or both")
    dur = _number("duration_s", duration_s, *DURATION_RANGE_S, "s")
    amp = _number("depth_amplitude_m", depth_amplitude_m, *DEPTH_AMPLITUDE_RANGE_M, "m")
    yamp = _number("yaw_amplitude_deg", yaw_amplitude_deg, *YAW_AMPLITUDE_RANGE_DEG, "deg")
    yc = _number("yaw_deg", yaw_deg, -360.0, 360.0, "deg")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise RangeError("seed", seed, f"[0, {2**31 - 1}]")
    dc = _number("depth_m", depth_m, 0.0, depth_limit_m, "m")
    if "heave" in axes:
        # the multi-sine adds at most the sum of its amplitudes on top of the moves
        reach = amp + float(sine_amplitudes(heave).sum())
        lo, hi = SURFACE_MARGIN_M + reach, depth_limit_m - reach
        if not lo <= dc <= hi:
            raise RangeError("depth_m", dc, f"[{lo:.3g}, {hi:.3g}] m",
                             f"depth_m = {dc:g} m with depth_amplitude_m = {amp:g} m would leave "
                             f"[{SURFACE_MARGIN_M:g}, {depth_limit_m:g}] m (surface margin, depth limit): "
                             f"the working depth must be within [{lo:.3g}, {hi:.3g}] m, or the amplitude smaller")
    rng = np.random.default_rng(seed)
    dwp = random_moves(rng, dc, amp, dur, heave) if "heave" in axes else None
    ywp = None
    if "yaw" in axes:
        ywp = [(t, math.degrees(v)) for t, v in random_moves(rng, math.radians(yc), math.radians(yamp), dur, yaw)]
    return ManoeuvrePlan(axes, dc, yc, amp, yamp, dur, seed, dwp, ywp)


def references(p: ManoeuvrePlan, t0: float, heave: AxisModel, yaw: AxisModel) -> dict:
    """The core's references of a plan, starting at vehicle time ``t0`` (radians for yaw)."""
    out = {}
    n = len(SINE_HZ)
    if p.depth_waypoints is not None:
        out["depth_ref"] = ExcitationReference(p.depth_waypoints, t0, sine_amplitudes(heave), SINE_HZ,
                                               schroeder_phases(n), "depth_m")
    if p.yaw_waypoints is not None:
        out["yaw_ref"] = ExcitationReference([(t, math.radians(v)) for t, v in p.yaw_waypoints], t0,
                                             sine_amplitudes(yaw), SINE_HZ, schroeder_phases(n) + 1.0, "yaw_deg")
    return out
