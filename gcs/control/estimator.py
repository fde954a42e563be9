"""State estimation for the closed-loop axes (docs/paper.md §8), the same for sim and hardware.

L2ROV measures no vertical velocity, so the depth rate comes from the pressure depth through an
alpha-beta filter (the steady-state Kalman filter of a constant-velocity model): it predicts
with the last rate, corrects by a fixed fraction of the innovation, and so differentiates
without the noise gain of a raw finite difference (at 20 Hz and 2 mm of noise a raw difference
has about 6 cm/s of noise). Benedict-Bordner's beta = alpha^2 / (2 - alpha) gives the least
lag for its noise. The heading rate needs no filter: psi' is the gyro's body rates mapped by
J(eta), exact up to gyro noise.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim.jit import njit
from sim.sensors import SensorSample

ATTITUDE_FIELDS = ("roll", "pitch", "yaw", "p", "q", "r")


# Layout of a depth filter's state (DepthRateFilter.state): filtered depth, rate, time of the
# last reading, 1.0 once started.
F_Z, F_W, F_T, F_ON = range(4)
NF = 4


@njit(cache=True)
def filter_update(F: NDArray[np.float64], alpha: float, beta: float, t: float, z_meas: float) -> tuple[float, float]:
    """Feed one depth reading at time t to the filter state F; return (depth, depth rate).
    Compiled: the station's tick and the batch runs call this one definition."""
    if F[F_ON] == 0.0:
        F[F_Z] = z_meas
        F[F_W] = 0.0
        F[F_T] = t
        F[F_ON] = 1.0
        return F[F_Z], F[F_W]
    dt = t - F[F_T]
    if dt <= 0.0:
        return F[F_Z], F[F_W]
    F[F_T] = t
    zp = F[F_Z] + F[F_W] * dt
    r = z_meas - zp
    F[F_Z] = zp + alpha * r
    F[F_W] = F[F_W] + beta / dt * r
    return F[F_Z], F[F_W]


def filter_gains(alpha: float) -> tuple[float, float]:
    """(alpha, beta) with Benedict-Bordner's beta = alpha^2 / (2 - alpha)."""
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"alpha = {alpha} is outside the allowed range (0, 1]")
    return alpha, alpha * alpha / (2.0 - alpha)


class DepthRateFilter:
    def __init__(self, alpha: float = 0.5) -> None:
        self.alpha, self.beta = filter_gains(alpha)
        self.state = np.zeros(NF)

    @property
    def z(self) -> float | None:
        return float(self.state[F_Z]) if self.state[F_ON] else None

    @property
    def w(self) -> float:
        return float(self.state[F_W])

    @property
    def t(self) -> float:
        return float(self.state[F_T])

    def reset(self) -> None:
        """Start again from the next reading (after a gap in the sensor stream)."""
        self.state[:] = 0.0

    def update(self, t: float, z_meas: float) -> tuple[float, float]:
        """Feed one depth reading at time t; return the filtered (depth, depth rate)."""
        return filter_update(self.state, self.alpha, self.beta, t, z_meas)


class HeldReadings:
    """A reading the vehicle could not make (NaN) is replaced by its last valid value.

    The controller then never sees NaN, whatever the sensor; the failsafes decide, from
    :attr:`depth_valid` and :attr:`attitude_valid` and how long they stay false, when a held
    value is too old to fly on. Before the first valid reading the held value is 0.
    """

    def __init__(self) -> None:
        self._held: dict[str, float] = {}
        self.depth_valid = False
        self.attitude_valid = False

    def fill(self, s: SensorSample) -> SensorSample:
        subst: dict[str, Any] = {}  # float fields only; Any: replace() also takes the bool ones
        self.depth_valid = math.isfinite(s.depth_m)
        if self.depth_valid:
            self._held["depth_m"] = s.depth_m
        else:
            subst["depth_m"] = self._held.get("depth_m", 0.0)
        self.attitude_valid = True
        for name in ATTITUDE_FIELDS:
            x = getattr(s, name)
            if math.isfinite(x):
                self._held[name] = x
            else:
                self.attitude_valid = False
                subst[name] = self._held.get(name, 0.0)
        return dataclasses.replace(s, **subst) if subst else s


@njit(cache=True)
def yaw_rate(roll: float, pitch: float, q: float, r: float) -> float:
    """psi' = (sin(phi) q + cos(phi) r) / cos(theta), the last row of J(eta) nu (compiled, one
    definition for the tick and the batch)."""
    return (math.sin(roll) * q + math.cos(roll) * r) / math.cos(pitch)

