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

from sim.sensors import SensorSample

ATTITUDE_FIELDS = ("roll", "pitch", "yaw", "p", "q", "r")


class DepthRateFilter:
    def __init__(self, alpha: float = 0.5):
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha = {alpha} is outside the allowed range (0, 1]")
        self.alpha = alpha
        self.beta = alpha * alpha / (2.0 - alpha)
        self.z: float | None = None
        self.w = 0.0
        self.t = 0.0

    def reset(self) -> None:
        self.z = None
        self.w = 0.0

    def update(self, t: float, z_meas: float) -> tuple[float, float]:
        """Feed one depth reading at time t; return the filtered (depth, depth rate)."""
        if self.z is None:
            self.z, self.w, self.t = z_meas, 0.0, t
            return self.z, self.w
        dt = t - self.t
        if dt <= 0.0:
            return self.z, self.w
        self.t = t
        zp = self.z + self.w * dt
        r = z_meas - zp
        self.z = zp + self.alpha * r
        self.w = self.w + self.beta / dt * r
        return self.z, self.w


class HeldReadings:
    """A reading the vehicle could not make (NaN) is replaced by its last valid value.

    The controller then never sees NaN, whatever the sensor; the failsafes decide, from
    :attr:`depth_valid` and :attr:`attitude_valid` and how long they stay false, when a held
    value is too old to fly on. Before the first valid reading the held value is 0.
    """

    def __init__(self):
        self._held: dict[str, float] = {}
        self.depth_valid = False
        self.attitude_valid = False

    def fill(self, s: SensorSample) -> SensorSample:
        subst = {}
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


def yaw_rate(roll: float, pitch: float, q: float, r: float) -> float:
    """psi' = (sin(phi) q + cos(phi) r) / cos(theta), the last row of J(eta) nu."""
    return (math.sin(roll) * q + math.cos(roll) * r) / math.cos(pitch)

