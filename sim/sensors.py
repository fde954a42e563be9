"""What the vehicle's sensors report: pressure depth and the IMU, with noise and quantisation.

The sample has the same fields whichever side produced it (the simulator here, a vehicle board
over the serial link), so the station's estimator cannot tell the two apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.vehicle import Sensors

ATMOSPHERE_PA = 101_325.0


@dataclass(frozen=True, slots=True)
class SensorSample:
    """One reading of the vehicle's sensors. Angles in rad, rates in rad/s, SI elsewhere."""

    t: float
    pressure_pa: float
    depth_m: float
    roll: float
    pitch: float
    yaw: float
    p: float
    q: float
    r: float
    water_temp_c: float = 20.0
    battery_v: float = 48.0
    leak: bool = False
    internal_pressure_pa: float = ATMOSPHERE_PA
    internal_temp_c: float = 25.0


def wrap_pi(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


class SensorModel:
    """Turns the true state into a noisy, quantised :class:`SensorSample`.

    Depth comes from a pressure reading quantised at the sensor's resolution (the MS5803-14BA
    resolves 0.2 mbar, about 2 mm of water), as the real board reports it; the noise levels are
    defaults, not from the paper (docs/paper.md §11). ``noise=False`` gives
    exact readings for tests of the closed loop's mathematics. All randomness comes from one
    seeded generator, so a run repeats exactly.
    """

    def __init__(self, spec: Sensors, *, rho: float, g: float, seed: int = 0, noise: bool = True):
        self.spec = spec
        self.rho_g = rho * g
        self.noise = noise
        self.rng = np.random.default_rng(seed)

    def read(self, t: float, x: np.ndarray) -> SensorSample:
        s = self.spec
        z, phi, theta, psi = float(x[2]), float(x[3]), float(x[4]), float(x[5])
        p, q, r = float(x[9]), float(x[10]), float(x[11])
        pressure = ATMOSPHERE_PA + self.rho_g * max(z, 0.0)
        if self.noise:
            n = self.rng.standard_normal(7)
            pressure += n[0] * s.depth_noise_m * self.rho_g
            res = s.pressure_resolution_pa
            pressure = round(pressure / res) * res
            att = math.radians(s.attitude_noise_deg)
            gyro = math.radians(s.gyro_noise_dps)
            phi += n[1] * att
            theta += n[2] * att
            psi += n[3] * att
            p += n[4] * gyro
            q += n[5] * gyro
            r += n[6] * gyro
        depth = (pressure - ATMOSPHERE_PA) / self.rho_g
        return SensorSample(
            t=t,
            pressure_pa=pressure,
            depth_m=depth,
            roll=wrap_pi(phi),
            pitch=theta,
            yaw=wrap_pi(psi),
            p=p,
            q=q,
            r=r,
        )
