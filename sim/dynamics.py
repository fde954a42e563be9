"""The plant's fast path: eq 1-2 in vector form, integrated by fixed-step RK4, compiled by numba.

The state of one vehicle is ``x = (eta[6], nu[6], f[6])``: NED position and ZYX Euler angles,
body velocities, and the six thrusters' actual forces (a first-order lag behind their
commands). The model is the one of :mod:`sim.model` written out component by component, so
that a step costs no allocation; ``tests/test_dynamics.py`` checks the two agree.

One kernel, :func:`rk4_steps`, integrates one vehicle. The batch path (:func:`rk4_steps_batch`)
calls the same kernel for each of N vehicles in a parallel loop, so the single and batch paths
are numerically identical by construction. Compilation is cached on disk (``cache=True``).

Parameters and environment are packed into flat float64 arrays (layouts below) so the kernel
can be shared by one vehicle and by a batch with a different vehicle in each row.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange
from numpy.typing import NDArray

from sim.jit import njit
from sim.vehicle import Vehicle

NX = 18  # state size

#: cos and sin of phi, theta, psi (euler_trig); the nine entries of R row by row (rotation_terms)
Trig = tuple[float, float, float, float, float, float]
Rotation = tuple[float, float, float, float, float, float, float, float, float]

# Layout of the parameter vector P.
P_MINV = 0  # 36: inverse of M = M_RB + M_A, row-major
P_MASS = 36
P_INERTIA = 37  # 9: rigid-body inertia tensor, row-major
P_ADDED = 46  # 6: positive added mass (diag of M_A)
P_DL = 52  # 6: linear damping
P_DQ = 58  # 6: quadratic damping
P_W = 64
P_B = 65
P_RB = 66  # 3: centre of buoyancy (the centre of gravity is the origin)
P_TMAT = 69  # 36: thruster configuration matrix, row-major (tau = T f)
P_TINV = 105  # 6: 1 / thruster time constant
P_BAND = 111  # waterline band, m
P_FLOOR = 112  # floor depth, m (inf: none)
P_FLOOR_K = 113
P_FLOOR_C = 114
P_CORIOLIS = 115  # 1.0 on, 0.0 off (the paper neglects C; docs/paper.md §13)
P_DIRECT = 116  # 1.0: input u is the body wrench tau itself (ideal actuators)
NP = 117

# Layout of the environment vector E (run-time perturbations).
E_EXTRA_B = 0  # extra buoyancy, N (the paper's floats, docs/paper.md §6), at the centre of buoyancy
E_DSCALE = 1  # 6: damping scale per axis (the paper's plastic sheet scales N_r, docs/paper.md §6)
E_CURRENT = 7  # 3: water current in NED, m/s
E_EXT = 10  # 6: external body wrench (w_e of eq 1), N and N m
NE = 16


def pack_params(
    vehicle: Vehicle,
    *,
    coriolis: bool = True,
    floor_depth_m: float = math.inf,
    direct_wrench: bool = False,
    floor_stiffness: float = 8000.0,
    floor_damping: float = 400.0,
) -> NDArray[np.float64]:
    """Flatten a vehicle into the kernel's parameter vector."""
    if any(c != 0.0 for c in vehicle.cg_m):
        raise ValueError(f"cg_m = {vehicle.cg_m}: the body origin must be the centre of gravity")
    P = np.zeros(NP)
    P[P_MINV : P_MINV + 36] = np.linalg.inv(vehicle.mass_matrix()).ravel()
    P[P_MASS] = vehicle.mass_kg
    P[P_INERTIA : P_INERTIA + 9] = np.asarray(vehicle.inertia_kgm2).ravel()
    P[P_ADDED : P_ADDED + 6] = -np.asarray(vehicle.added_mass)
    P[P_DL : P_DL + 6] = vehicle.linear_damping
    P[P_DQ : P_DQ + 6] = vehicle.quadratic_damping
    P[P_W] = vehicle.weight_n
    P[P_B] = vehicle.buoyancy_n
    P[P_RB : P_RB + 3] = vehicle.cb_m
    P[P_TMAT : P_TMAT + 36] = vehicle.thruster_matrix().ravel()
    P[P_TINV : P_TINV + 6] = [1.0 / t.time_constant_s for t in vehicle.thrusters]
    P[P_BAND] = vehicle.waterline_band_m
    P[P_FLOOR] = floor_depth_m
    P[P_FLOOR_K] = floor_stiffness
    P[P_FLOOR_C] = floor_damping
    P[P_CORIOLIS] = 1.0 if coriolis else 0.0
    P[P_DIRECT] = 1.0 if direct_wrench else 0.0
    return P


def default_environment() -> NDArray[np.float64]:
    E = np.zeros(NE)
    E[E_DSCALE : E_DSCALE + 6] = 1.0
    return E


@njit(cache=True)
def euler_trig(x: NDArray[np.float64]) -> Trig:
    """cos and sin of the Euler angles x[3:6] (phi, theta, psi), in that order."""
    return math.cos(x[3]), math.sin(x[3]), math.cos(x[4]), math.sin(x[4]), math.cos(x[5]), math.sin(x[5])


@njit(cache=True)
def rotation_terms(cf: float, sf: float, ct: float, st: float, cp: float, sp: float) -> Rotation:
    """R_zyx (body to NED, eq 2) from the cosines and sines of phi, theta, psi: its nine entries
    row by row. The plant here and the control law (gcs.control.kernels) both use it."""
    return (cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st,
            sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf,
            -st, ct * sf, ct * cf)


@njit(cache=True, fastmath=False)
def derivative(x: NDArray[np.float64], u: NDArray[np.float64], P: NDArray[np.float64], E: NDArray[np.float64],
               dx: NDArray[np.float64]) -> None:
    """dx/dt for one vehicle; u is the thrusters' commanded forces (or tau if P_DIRECT)."""
    cf, sf, ct, st, cp, sp = euler_trig(x)
    # R (body -> NED)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_terms(cf, sf, ct, st, cp, sp)
    u_ = x[6]
    v_ = x[7]
    w_ = x[8]
    p = x[9]
    q = x[10]
    r = x[11]
    # kinematics, eq 2
    dx[0] = r00 * u_ + r01 * v_ + r02 * w_
    dx[1] = r10 * u_ + r11 * v_ + r12 * w_
    dx[2] = r20 * u_ + r21 * v_ + r22 * w_
    dx[3] = p + (sf * q + cf * r) * st / ct
    dx[4] = cf * q - sf * r
    dx[5] = (sf * q + cf * r) / ct
    # velocity relative to the water (irrotational current given in NED)
    cn = E[E_CURRENT]
    ce = E[E_CURRENT + 1]
    cd = E[E_CURRENT + 2]
    ur = u_ - (r00 * cn + r10 * ce + r20 * cd)
    vr = v_ - (r01 * cn + r11 * ce + r21 * cd)
    wr = w_ - (r02 * cn + r12 * ce + r22 * cd)
    # actuator wrench: tau = T f (or u itself with ideal actuators)
    direct = P[P_DIRECT] != 0.0
    for i in range(6):
        if direct:
            dx[12 + i] = 0.0
        else:
            dx[12 + i] = (u[i] - x[12 + i]) * P[P_TINV + i]
    src = u if direct else x[12:18]
    t = P_TMAT
    if direct:
        t0, t1, t2, t3, t4, t5 = src[0], src[1], src[2], src[3], src[4], src[5]
    else:
        f0, f1, f2, f3, f4, f5 = src[0], src[1], src[2], src[3], src[4], src[5]
        t0 = P[t] * f0 + P[t + 1] * f1 + P[t + 2] * f2 + P[t + 3] * f3 + P[t + 4] * f4 + P[t + 5] * f5
        t += 6
        t1 = P[t] * f0 + P[t + 1] * f1 + P[t + 2] * f2 + P[t + 3] * f3 + P[t + 4] * f4 + P[t + 5] * f5
        t += 6
        t2 = P[t] * f0 + P[t + 1] * f1 + P[t + 2] * f2 + P[t + 3] * f3 + P[t + 4] * f4 + P[t + 5] * f5
        t += 6
        t3 = P[t] * f0 + P[t + 1] * f1 + P[t + 2] * f2 + P[t + 3] * f3 + P[t + 4] * f4 + P[t + 5] * f5
        t += 6
        t4 = P[t] * f0 + P[t + 1] * f1 + P[t + 2] * f2 + P[t + 3] * f3 + P[t + 4] * f4 + P[t + 5] * f5
        t += 6
        t5 = P[t] * f0 + P[t + 1] * f1 + P[t + 2] * f2 + P[t + 3] * f3 + P[t + 4] * f4 + P[t + 5] * f5
    # restoring, in Fossen's sign (the negative of the paper's eq 12, docs/paper.md §1), with
    # buoyancy lost linearly across the waterline band as the hull surfaces
    z = x[2]
    band = P[P_BAND]
    sub = 1.0
    if z < 0.0:
        sub = 1.0 + z / band
        if sub < 0.0:
            sub = 0.0
    W = P[P_W]
    B = (P[P_B] + E[E_EXTRA_B]) * sub
    xb = P[P_RB]
    yb = P[P_RB + 1]
    zb = P[P_RB + 2]
    g0 = (W - B) * st
    g1 = -(W - B) * ct * sf
    g2 = -(W - B) * ct * cf
    g3 = yb * B * ct * cf - zb * B * ct * sf
    g4 = -zb * B * st - xb * B * ct * cf
    g5 = xb * B * ct * sf + yb * B * st
    # the pool floor: a stiff spring-damper pushing up (NED -z) when the origin is below it
    fz = 0.0
    pen = z - P[P_FLOOR]
    if pen > 0.0:
        fz = -(P[P_FLOOR_K] * pen + P[P_FLOOR_C] * dx[2])
        if fz > 0.0:
            fz = 0.0
    # damping, eq 6-7 (+ quadratic), on the velocity relative to the water
    ds = E_DSCALE
    d0 = E[ds] * (P[P_DL] + P[P_DQ] * abs(ur)) * ur
    d1 = E[ds + 1] * (P[P_DL + 1] + P[P_DQ + 1] * abs(vr)) * vr
    d2 = E[ds + 2] * (P[P_DL + 2] + P[P_DQ + 2] * abs(wr)) * wr
    d3 = E[ds + 3] * (P[P_DL + 3] + P[P_DQ + 3] * abs(p)) * p
    d4 = E[ds + 4] * (P[P_DL + 4] + P[P_DQ + 4] * abs(q)) * q
    d5 = E[ds + 5] * (P[P_DL + 5] + P[P_DQ + 5] * abs(r)) * r
    # Coriolis and centripetal: C_RB(nu) nu + C_A(nu_r) nu_r, origin at the centre of gravity
    # (kept unless switched off, where the paper neglects it: docs/paper.md §13)
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    c3 = 0.0
    c4 = 0.0
    c5 = 0.0
    if P[P_CORIOLIS] != 0.0:
        m = P[P_MASS]
        I = P_INERTIA
        h0 = P[I] * p + P[I + 1] * q + P[I + 2] * r
        h1 = P[I + 3] * p + P[I + 4] * q + P[I + 5] * r
        h2 = P[I + 6] * p + P[I + 7] * q + P[I + 8] * r
        a0 = P[P_ADDED] * ur
        a1 = P[P_ADDED + 1] * vr
        a2 = P[P_ADDED + 2] * wr
        b0 = P[P_ADDED + 3] * p
        b1 = P[P_ADDED + 4] * q
        b2 = P[P_ADDED + 5] * r
        # m (omega x v) + omega x a
        c0 = m * (q * w_ - r * v_) + (q * a2 - r * a1)
        c1 = m * (r * u_ - p * w_) + (r * a0 - p * a2)
        c2 = m * (p * v_ - q * u_) + (p * a1 - q * a0)
        # omega x (I omega) + v_r x a + omega x b
        c3 = (q * h2 - r * h1) + (vr * a2 - wr * a1) + (q * b2 - r * b1)
        c4 = (r * h0 - p * h2) + (wr * a0 - ur * a2) + (r * b0 - p * b2)
        c5 = (p * h1 - q * h0) + (ur * a1 - vr * a0) + (p * b1 - q * b0)
    rhs0 = t0 + E[E_EXT] + r20 * fz - c0 - d0 - g0
    rhs1 = t1 + E[E_EXT + 1] + r21 * fz - c1 - d1 - g1
    rhs2 = t2 + E[E_EXT + 2] + r22 * fz - c2 - d2 - g2
    rhs3 = t3 + E[E_EXT + 3] - c3 - d3 - g3
    rhs4 = t4 + E[E_EXT + 4] - c4 - d4 - g4
    rhs5 = t5 + E[E_EXT + 5] - c5 - d5 - g5
    for i in range(6):
        k = P_MINV + 6 * i
        dx[6 + i] = (
            P[k] * rhs0
            + P[k + 1] * rhs1
            + P[k + 2] * rhs2
            + P[k + 3] * rhs3
            + P[k + 4] * rhs4
            + P[k + 5] * rhs5
        )


@njit(cache=True, fastmath=False)
def rk4_steps(x: NDArray[np.float64], u: NDArray[np.float64], P: NDArray[np.float64], E: NDArray[np.float64],
              dt: float, n: int) -> None:
    """Advance one vehicle's state in place by n RK4 steps of dt with u held (zero-order hold)."""
    k1 = np.empty(NX)
    k2 = np.empty(NX)
    k3 = np.empty(NX)
    k4 = np.empty(NX)
    xt = np.empty(NX)
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for _ in range(n):
        derivative(x, u, P, E, k1)
        for i in range(NX):
            xt[i] = x[i] + h2 * k1[i]
        derivative(xt, u, P, E, k2)
        for i in range(NX):
            xt[i] = x[i] + h2 * k2[i]
        derivative(xt, u, P, E, k3)
        for i in range(NX):
            xt[i] = x[i] + dt * k3[i]
        derivative(xt, u, P, E, k4)
        for i in range(NX):
            x[i] = x[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, parallel=True, fastmath=False)
def rk4_steps_batch(X: NDArray[np.float64], U: NDArray[np.float64], P: NDArray[np.float64], E: NDArray[np.float64],
                    dt: float, n: int) -> None:
    """The same kernel over N vehicles: X (N, 18), U (N, 6), P (N, NP), E (N, NE)."""
    for k in prange(X.shape[0]):
        rk4_steps(X[k], U[k], P[k], E[k], dt, n)


def warm_up() -> None:
    """Compile (or load from the cache) the kernels so the first control tick is not slow."""
    x = np.zeros(NX)
    P = np.zeros(NP)
    P[P_BAND] = 0.05
    P[P_FLOOR] = math.inf
    E = default_environment()
    rk4_steps(x, np.zeros(6), P, E, 0.001, 1)
    from sim.sensors import NREAD, NS, sense

    S = np.ones(NS)
    sense(x, np.zeros(7), S, np.zeros(NREAD))
    from sim.vehicle import commands_from_forces, forces_from_commands

    # the thruster map of the first tick: compiling it there was a 0.5 s loop stall at start-up
    lo, hi = -np.ones(6), np.ones(6)
    forces_from_commands(np.zeros(6), lo, hi)
    commands_from_forces(np.zeros(6), lo, hi)
