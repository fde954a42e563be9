"""N closed-loop runs in one call: the station's control tick against the plant, compiled.

Each row has its own plant (a perturbed vehicle and environment), nominal model, gains,
reference, initial state and sensor-noise seed. The per-tick arithmetic is not written here: the
kernel strings together the very functions the station's tick calls (``sim.sensors.sense``,
``gcs.control.estimator.filter_update`` and ``yaw_rate``, ``gcs.control.reference.minjerk_sample``,
``gcs.control.kernels.tick_law``, ``allocate`` and ``integrate_axes``) and the plant's
``sim.dynamics.rk4_steps``, in the order of ``StationCore.tick`` and ``gcs reproduce``'s loop,
so a row reproduces that run to the last bit. Rows run in parallel over the cores (numba
``prange``); a row's arithmetic never depends on the others, so neither the batch size nor the
machine changes a result.

The run protocol is the reproduction's (``gcs.offline.paper.reproduce.run_case``): armed, one tick with
the auto modes off to start the depth filter at the first reading, then both auto modes on and
the scenario's trajectories from t = 0, ``n_ticks`` control ticks each followed by one control
period of the plant (zero-order hold, RK4 steps of at most 5 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from gcs.control.allocation import Allocator
from gcs.control.estimator import filter_gains, filter_update, yaw_rate
from gcs.control.gains import GainSet
from gcs.control.kernels import NA, NG, NQ, allocate, integrate_axes, pack_gains, tick_law
from gcs.control.laws import model_vector
from gcs.control.reference import minjerk_sample
from gcs.tuning.scenario import Scenario
from sim import dynamics as dyn
from sim.environment import Environment
from sim.model import VehicleModel
from sim.sensors import NREAD, NS, sense, sensor_vector
from sim.simulator import DEFAULT_FLOOR_M
from sim.vehicle import Vehicle, command_to_force

MAX_STEP_S = 0.005  # the simulator's default RK4 step bound

# Recorded channels, one row per tick (Y[k, i, :]).
Y_T, Y_Z, Y_ZREF, Y_YAW, Y_YAWREF, Y_EZ, Y_EYAW, Y_TAUZ, Y_TAUYAW, Y_SHORTZ, Y_SHORTYAW, Y_SAT = range(12)
NY = 12
SHORT_N = 1e-9  # the integral's test of a wrench the thrusters could not deliver


# nogil: a Dask worker's event loop (heartbeats, results) keeps running beside the batch
@njit(cache=True, parallel=True, nogil=True, fastmath=False)
def closed_loop_batch(P, E, X0, plo, phi, S, noise, Q, A, G, FAB, RT, RV, RN, max_depth,
                      period, n_ticks, dt_sub, n_sub, Y):
    """Row k: plant (P, E, X0, plo, phi), sensors (S, noise[k] of shape (n_ticks + 1, 7)),
    controller (Q, A, G, FAB = (alpha, beta)), references (RT, RV: (N, 2, K) waypoints of depth
    and yaw, RN their counts), depth limit. Fills Y (N, n_ticks, NY)."""
    for k in prange(P.shape[0]):
        x = X0[k].copy()
        F = np.zeros(4)
        integral = np.zeros(6)
        last_t = np.full(1, np.nan)
        rd = np.empty(NREAD)
        ref = np.empty(8)
        zr = np.empty(3)
        yr = np.empty(3)
        tau = np.zeros(6)
        err = np.empty(2)
        forces = np.empty(6)
        cmds = np.empty(6)
        applied = np.empty(6)
        sat = np.empty(6, dtype=np.bool_)
        u = np.empty(6)
        alpha = FAB[k, 0]
        beta = FAB[k, 1]
        t = 0.0
        # the start tick: auto modes off, the filter starts at the first reading, and the
        # integral's clock at t = 0 (tau = 0 is allocated but never sent)
        sense(x, noise[k, 0], S[k], rd)
        filter_update(F, alpha, beta, t, rd[1])
        last_t[0] = t
        for i in range(n_ticks):
            sense(x, noise[k, i + 1], S[k], rd)
            z, w_z = filter_update(F, alpha, beta, t, rd[1])
            psi_dot = yaw_rate(rd[2], rd[3], rd[6], rd[7])
            minjerk_sample(RT[k, 0], RV[k, 0], RN[k, 0], t, zr)
            if not 0.0 <= zr[0] <= max_depth[k]:
                zr[0] = min(max(zr[0], 0.0), max_depth[k])
                zr[1] = 0.0
                zr[2] = 0.0
            minjerk_sample(RT[k, 1], RV[k, 1], RN[k, 1], t, yr)
            for j in range(3):
                ref[j] = zr[j]
                ref[3 + j] = yr[j]
            ref[6], ref[7] = zr[1], yr[1]  # rate errors against the reference's own rates
            for j in range(6):
                tau[j] = 0.0
            tick_law(Q[k], G[k], z, w_z, rd[2], rd[3], rd[4], rd[5], rd[6], rd[7], psi_dot, ref,
                     True, True, integral, tau, err)
            any_sat = allocate(A[k], tau, forces, cmds, applied, sat)
            integrate_axes(integral, last_t, t, True, True, G[k], err[0], err[1], tau, applied)
            y = Y[k, i]
            y[Y_T] = t
            y[Y_Z] = z
            y[Y_ZREF] = zr[0]
            y[Y_YAW] = rd[4]
            y[Y_YAWREF] = yr[0]
            y[Y_EZ] = err[0]
            y[Y_EYAW] = err[1]
            y[Y_TAUZ] = applied[2]
            y[Y_TAUYAW] = applied[5]
            y[Y_SHORTZ] = 1.0 if abs(tau[2] - applied[2]) > SHORT_N else 0.0
            y[Y_SHORTYAW] = 1.0 if abs(tau[5] - applied[5]) > SHORT_N else 0.0
            y[Y_SAT] = 1.0 if any_sat else 0.0
            for j in range(6):
                u[j] = command_to_force(cmds[j], plo[k, j], phi[k, j])
            dyn.rk4_steps(x, u, P[k], E[k], dt_sub, n_sub)
            t += period


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run. ``plant`` is the true vehicle; ``nominal`` the controller's model."""

    plant: Vehicle
    nominal: Vehicle
    gains: GainSet
    seed: int
    environment: Environment | None = None  # None: the scenario's
    #: (depth waypoints [(t, m)], yaw waypoints [(t, rad)]); None: the scenario's. The run
    #: starts at rest on the first waypoint of each.
    reference: tuple | None = None
    noise: bool = True
    coriolis: bool = True
    floor_depth_m: float | None = DEFAULT_FLOOR_M
    depth_filter_alpha: float = 0.5


class _Packer:
    """Packs rows, reusing the packed form of a vehicle or gain set seen before in the batch."""

    def __init__(self):
        self.plants: dict = {}
        self.models: dict = {}
        self.gains: dict = {}

    def plant(self, r: RunSpec):
        key = (id(r.plant), r.coriolis, r.floor_depth_m)
        if key not in self.plants:
            floor = math.inf if r.floor_depth_m is None else r.floor_depth_m
            lo, hi = r.plant.thruster_limits()
            self.plants[key] = (dyn.pack_params(r.plant, coriolis=r.coriolis, floor_depth_m=floor), lo, hi)
        return self.plants[key]

    def model(self, r: RunSpec):
        key = (id(r.nominal), r.coriolis)
        if key not in self.models:
            alloc = Allocator(r.nominal)
            self.models[key] = (model_vector(VehicleModel(r.nominal, coriolis=r.coriolis)), alloc.vector,
                                r.nominal.max_depth_m)
        return self.models[key]

    def gain(self, g: GainSet):
        if id(g) not in self.gains:
            self.gains[id(g)] = pack_gains(g)
        return self.gains[id(g)]


def simulate(runs: list[RunSpec], scenario: Scenario) -> np.ndarray:
    """Fly every run for ``scenario``'s duration and rate, on its references and environment
    unless the run brings its own; returns Y (len(runs), scenario.n_ticks, NY)."""
    n = len(runs)
    period = 1.0 / scenario.rate_hz
    n_ticks = scenario.n_ticks
    n_sub = max(1, math.ceil(period / MAX_STEP_S - 1e-9))
    refs = [(scenario.depth, scenario.yaw) if r.reference is None else r.reference for r in runs]
    K = max(max(len(d), len(y)) for d, y in refs)
    P = np.empty((n, dyn.NP))
    E = np.empty((n, dyn.NE))
    X0 = np.zeros((n, dyn.NX))
    plo = np.empty((n, 6))
    phi = np.empty((n, 6))
    S = np.empty((n, NS))
    noise = np.zeros((n, n_ticks + 1, 7))
    Q = np.empty((n, NQ))
    A = np.empty((n, NA))
    G = np.empty((n, NG))
    FAB = np.empty((n, 2))
    RT = np.zeros((n, 2, K))
    RV = np.zeros((n, 2, K))
    RN = np.zeros((n, 2), dtype=np.int64)
    max_depth = np.empty(n)
    env_default = scenario.environment.pack()
    packer = _Packer()
    for k, r in enumerate(runs):
        P[k], plo[k], phi[k] = packer.plant(r)
        E[k] = env_default if r.environment is None else r.environment.pack()
        X0[k, 2] = refs[k][0][0][1]
        X0[k, 5] = refs[k][1][0][1]
        v = r.plant
        S[k] = sensor_vector(v.sensors, v.water_density_kgm3 * v.gravity_mps2, r.noise)
        if r.noise:
            noise[k] = np.random.default_rng(r.seed).standard_normal((n_ticks + 1, 7))
        Q[k], A[k], max_depth[k] = packer.model(r)
        G[k] = packer.gain(r.gains)
        FAB[k] = filter_gains(r.depth_filter_alpha)
        for a, pts in enumerate(refs[k]):
            RN[k, a] = len(pts)
            RT[k, a, : len(pts)] = [p[0] for p in pts]
            RV[k, a, : len(pts)] = [p[1] for p in pts]
    Y = np.empty((n, n_ticks, NY))
    closed_loop_batch(P, E, X0, plo, phi, S, noise, Q, A, G, FAB, RT, RV, RN, max_depth,
                      period, n_ticks, period / n_sub, n_sub, Y)
    return Y
