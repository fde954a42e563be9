"""What the vehicle's sensors report: pressure depth and the IMU, with noise and quantisation.

The sample has the same fields whichever side produced it (the simulator here, a vehicle board
over the serial link), so the station's estimator cannot tell the two apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.jit import njit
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


@njit(cache=True)
def wrap_pi(a: float) -> float:
    """Wrap an angle to (-pi, pi]. Compiled, so the station's tick and the batch runs
    (gcs.tuning.batch) call this one definition."""
    w: float = np.fmod(a + math.pi, 2.0 * math.pi)  # exact, like math.fmod (which numba lacks)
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
        self.vector = sensor_vector(spec, self.rho_g, noise)
        self._out = np.zeros(NREAD)

    def read(self, t: float, x: NDArray[np.float64]) -> SensorSample:
        n = self.rng.standard_normal(7) if self.noise else _NO_NOISE
        out = self._out
        sense(x, n, self.vector, out)
        return SensorSample(
            t=t,
            pressure_pa=float(out[0]),
            depth_m=float(out[1]),
            roll=float(out[2]),
            pitch=float(out[3]),
            yaw=float(out[4]),
            p=float(out[5]),
            q=float(out[6]),
            r=float(out[7]),
        )


_NO_NOISE = np.zeros(7)
# Layout of a sensor vector (SensorModel.vector): what `sense` needs of the spec.
S_RHO_G, S_DEPTH_NOISE, S_RESOLUTION, S_ATTITUDE_RAD, S_GYRO_RAD, S_NOISE = range(6)
NS = 6
NREAD = 8  # pressure, depth, roll, pitch, yaw, p, q, r


def sensor_vector(spec: Sensors, rho_g: float, noise: bool) -> NDArray[np.float64]:
    S = np.zeros(NS)
    S[S_RHO_G] = rho_g
    S[S_DEPTH_NOISE] = spec.depth_noise_m
    S[S_RESOLUTION] = spec.pressure_resolution_pa
    S[S_ATTITUDE_RAD] = math.radians(spec.attitude_noise_deg)
    S[S_GYRO_RAD] = math.radians(spec.gyro_noise_dps)
    S[S_NOISE] = 1.0 if noise else 0.0
    return S


@njit(cache=True)
def sense(x: NDArray[np.float64], n: NDArray[np.float64], S: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """One reading of the true state ``x`` with the seven standard normal draws ``n`` (depth,
    roll, pitch, yaw, p, q, r): the arithmetic of every simulated sensor sample, compiled, for
    :meth:`SensorModel.read` and the batch runs alike. ``out`` gets (pressure, depth, roll,
    pitch, yaw, p, q, r)."""
    rho_g = S[S_RHO_G]
    z = x[2]
    phi = x[3]
    theta = x[4]
    psi = x[5]
    p = x[9]
    q = x[10]
    r = x[11]
    pressure = ATMOSPHERE_PA + rho_g * max(z, 0.0)
    if S[S_NOISE] != 0.0:
        pressure += n[0] * S[S_DEPTH_NOISE] * rho_g
        res = S[S_RESOLUTION]
        pressure = round(pressure / res) * res
        att = S[S_ATTITUDE_RAD]
        gyro = S[S_GYRO_RAD]
        phi += n[1] * att
        theta += n[2] * att
        psi += n[3] * att
        p += n[4] * gyro
        q += n[5] * gyro
        r += n[6] * gyro
    out[0] = pressure
    out[1] = (pressure - ATMOSPHERE_PA) / rho_g
    out[2] = wrap_pi(phi)
    out[3] = theta
    out[4] = wrap_pi(psi)
    out[5] = p
    out[6] = q
    out[7] = r
