"""The control tick's law, allocation and integral action, compiled once for every caller.

``StationCore.tick`` (the live station, ``gcs reproduce``, the stepped-clock tests) and the
batch runs of :mod:`gcs.tuning.batch` (studies, tuning) call these same numba functions, so a
batch row flies exactly the arithmetic of the station: there is no second copy of the law.
Everything is packed into flat float64 vectors so one compiled function serves one vehicle and
a batch with a different nominal model or gain set in each row.

* :func:`nlpd_plus_kernel` is eq 58 as corrected (docs/paper.md §2) in 6 DOF. It uses the
  identity J^T M_eta = M J^-1 (and the same for C_eta, D_eta, g_eta, eq 57), so it never forms
  the earth-frame matrices:  tau = M J^-1 (eta_d'' - J' nu_d) + C(nu) nu_d + D(nu) nu_d + g(eta)
  - J^T [K_p(.) e + K_d(.) e' + extra],  with nu_d = J^-1 eta_d'.
* :func:`tick_law` is the station's use of it: gains on z and psi only, the other rows unused
  (docs/paper.md §15), the filtered depth rate and the gyro heading rate (§8), the yaw error
  wrapped (§7).
* :func:`allocate` is docs/paper.md §9; :func:`integrate_axes` the integral of §12.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gcs.control.gains import AxisGains, GainSet
from gcs.control.saturation import u_term
from sim.dynamics import euler_trig, rotation_terms
from sim.jit import njit
from sim.model import VehicleModel
from sim.sensors import wrap_pi

Z, YAW = 2, 5

# Layout of a nominal model vector (pack_model): what the law compensates with.
Q_M = 0  # 36: M = M_RB + M_A, row-major
Q_MASS = 36
Q_INERTIA = 37  # 9: rigid-body inertia tensor, row-major
Q_ADDED = 46  # 6: positive added mass
Q_DL = 52  # 6
Q_DQ = 58  # 6
Q_W = 64
Q_B = 65
Q_RG = 66  # 3
Q_RB = 69  # 3
Q_CORIOLIS = 72
NQ = 73

# Layout of an allocation vector (pack_allocation).
A_T = 0  # 36: configuration matrix T (tau = T f), row-major
A_TINV = 36  # 36: its (pseudo-)inverse
A_LO = 72  # 6: lowest force per thruster
A_HI = 78  # 6: highest
NA = 84

# Layout of a gain vector (pack_gains): depth then yaw, each b_p d_p mu_p b_d d_d mu_d k_i i_limit.
G_FIELDS = ("b_p", "d_p", "mu_p", "b_d", "d_d", "mu_d", "k_i", "i_limit")
NG_AXIS = len(G_FIELDS)
NG = 2 * NG_AXIS


def pack_model(model: VehicleModel) -> NDArray[np.float64]:
    Q = np.zeros(NQ)
    Q[Q_M : Q_M + 36] = model.M.ravel()
    Q[Q_MASS] = model.vehicle.mass_kg
    Q[Q_INERTIA : Q_INERTIA + 9] = model.inertia.ravel()
    Q[Q_ADDED : Q_ADDED + 6] = model.added
    Q[Q_DL : Q_DL + 6] = model.Dl
    Q[Q_DQ : Q_DQ + 6] = model.Dq
    Q[Q_W] = model.W
    Q[Q_B] = model.B
    Q[Q_RG : Q_RG + 3] = model.rg
    Q[Q_RB : Q_RB + 3] = model.rb
    Q[Q_CORIOLIS] = 1.0 if model.coriolis else 0.0
    return Q


def pack_allocation(T: NDArray[np.float64], T_inv: NDArray[np.float64], lo: NDArray[np.float64],
                    hi: NDArray[np.float64]) -> NDArray[np.float64]:
    A = np.zeros(NA)
    A[A_T : A_T + 36] = T.ravel()
    A[A_TINV : A_TINV + 36] = T_inv.ravel()
    A[A_LO : A_LO + 6] = lo
    A[A_HI : A_HI + 6] = hi
    return A


def axis_vector(g: AxisGains) -> list[float]:
    return [float(getattr(g, f)) for f in G_FIELDS]


def pack_gains(gains: GainSet, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    G = np.zeros(NG) if out is None else out
    G[:NG_AXIS] = axis_vector(gains.depth)
    G[NG_AXIS:] = axis_vector(gains.yaw)
    return G


@njit(cache=True)
def nlpd_plus_kernel(Q: NDArray[np.float64], eta: NDArray[np.float64], nu: NDArray[np.float64],
                     eta_d: NDArray[np.float64], eta_d_dot: NDArray[np.float64], eta_d_ddot: NDArray[np.float64],
                     e_dot: NDArray[np.float64], G6: NDArray[np.float64], has: NDArray[np.bool_],
                     extra: NDArray[np.float64], tau: NDArray[np.float64]) -> None:
    """Eq 58 (corrected) in 6 DOF; ``G6[j]`` the (b_p, d_p, mu_p, b_d, d_d, mu_d) of DOF j where
    ``has[j]``; ``extra`` is subtracted with the feedback. Writes the body wrench into ``tau``."""
    cf, sf, ct, st, cp, sp = euler_trig(eta)
    tt = st / ct
    rt = rotation_terms(cf, sf, ct, st, cp, sp)
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = rt[3 * i + j]
    Te = np.empty((3, 3))  # Euler-rate matrix T(phi, theta)
    Te[0, 0] = 1.0
    Te[0, 1] = sf * tt
    Te[0, 2] = cf * tt
    Te[1, 0] = 0.0
    Te[1, 1] = cf
    Te[1, 2] = -sf
    Te[2, 0] = 0.0
    Te[2, 1] = sf / ct
    Te[2, 2] = cf / ct
    Ti = np.empty((3, 3))  # its inverse
    Ti[0, 0] = 1.0
    Ti[0, 1] = 0.0
    Ti[0, 2] = -st
    Ti[1, 0] = 0.0
    Ti[1, 1] = cf
    Ti[1, 2] = sf * ct
    Ti[2, 0] = 0.0
    Ti[2, 1] = -sf
    Ti[2, 2] = cf * ct
    # feedback K_p(.) e + K_d(.) e' + extra, e wrapped on the angles (docs/paper.md §7)
    fb = np.empty(6)
    for j in range(6):
        fb[j] = extra[j]
        if has[j]:
            e = eta[j] - eta_d[j]
            if j >= 3:
                e = wrap_pi(e)
            fb[j] += u_term(e, G6[j, 0], G6[j, 1], G6[j, 2]) + u_term(e_dot[j], G6[j, 3], G6[j, 4], G6[j, 5])
    # nu_d = J^-1 eta_d'
    nd = np.empty(6)
    for i in range(3):
        nd[i] = R[0, i] * eta_d_dot[0] + R[1, i] * eta_d_dot[1] + R[2, i] * eta_d_dot[2]
        nd[3 + i] = Ti[i, 0] * eta_d_dot[3] + Ti[i, 1] * eta_d_dot[4] + Ti[i, 2] * eta_d_dot[5]
    # J' nu_d: R S(omega) (R^T v1) = R (omega x nd1), and (dT/dphi phi' + dT/dtheta theta') nd2
    p = nu[3]
    q = nu[4]
    r = nu[5]
    w0 = q * nd[2] - r * nd[1]
    w1 = r * nd[0] - p * nd[2]
    w2 = p * nd[1] - q * nd[0]
    jd = np.empty(6)
    for i in range(3):
        jd[i] = R[i, 0] * w0 + R[i, 1] * w1 + R[i, 2] * w2
    dphi = Te[0, 0] * p + Te[0, 1] * q + Te[0, 2] * r
    dth = Te[1, 1] * q + Te[1, 2] * r
    c2 = ct * ct
    jd[3] = (cf * tt * dphi + sf / c2 * dth) * nd[4] + (-sf * tt * dphi + cf / c2 * dth) * nd[5]
    jd[4] = -sf * dphi * nd[4] - cf * dphi * nd[5]
    jd[5] = (cf / ct * dphi + sf * st / c2 * dth) * nd[4] + (-sf / ct * dphi + cf * st / c2 * dth) * nd[5]
    # body acceleration wanted: a_b = J^-1 (eta_d'' - J' nu_d)
    ab = np.empty(6)
    x0 = eta_d_ddot[0] - jd[0]
    x1 = eta_d_ddot[1] - jd[1]
    x2 = eta_d_ddot[2] - jd[2]
    x3 = eta_d_ddot[3] - jd[3]
    x4 = eta_d_ddot[4] - jd[4]
    x5 = eta_d_ddot[5] - jd[5]
    for i in range(3):
        ab[i] = R[0, i] * x0 + R[1, i] * x1 + R[2, i] * x2
        ab[3 + i] = Ti[i, 0] * x3 + Ti[i, 1] * x4 + Ti[i, 2] * x5
    # C(nu) nu_d (Fossen's skew-symmetric form, origin at the centre of gravity; docs/paper.md §13)
    cn = np.zeros(6)
    if Q[Q_CORIOLIS] != 0.0:
        m = Q[Q_MASS]
        I = Q_INERTIA
        k0 = m * nu[0] + Q[Q_ADDED] * nu[0]
        k1 = m * nu[1] + Q[Q_ADDED + 1] * nu[1]
        k2 = m * nu[2] + Q[Q_ADDED + 2] * nu[2]
        h0 = Q[I] * p + Q[I + 1] * q + Q[I + 2] * r + Q[Q_ADDED + 3] * p
        h1 = Q[I + 3] * p + Q[I + 4] * q + Q[I + 5] * r + Q[Q_ADDED + 4] * q
        h2 = Q[I + 6] * p + Q[I + 7] * q + Q[I + 8] * r + Q[Q_ADDED + 5] * r
        # -(k x y2) on top; -(k x y1) - (h x y2) below, with k = m v1 + a1, h = I v2 + a2
        cn[0] = -(k1 * nd[5] - k2 * nd[4])
        cn[1] = -(k2 * nd[3] - k0 * nd[5])
        cn[2] = -(k0 * nd[4] - k1 * nd[3])
        cn[3] = -(k1 * nd[2] - k2 * nd[1]) - (h1 * nd[5] - h2 * nd[4])
        cn[4] = -(k2 * nd[0] - k0 * nd[2]) - (h2 * nd[3] - h0 * nd[5])
        cn[5] = -(k0 * nd[1] - k1 * nd[0]) - (h0 * nd[4] - h1 * nd[3])
    # g(eta), Fossen's sign (docs/paper.md §1)
    W = Q[Q_W]
    B = Q[Q_B]
    xg = Q[Q_RG]
    yg = Q[Q_RG + 1]
    zg = Q[Q_RG + 2]
    xb = Q[Q_RB]
    yb = Q[Q_RB + 1]
    zb = Q[Q_RB + 2]
    g = np.empty(6)
    g[0] = (W - B) * st
    g[1] = -(W - B) * ct * sf
    g[2] = -(W - B) * ct * cf
    g[3] = -(yg * W - yb * B) * ct * cf + (zg * W - zb * B) * ct * sf
    g[4] = (zg * W - zb * B) * st + (xg * W - xb * B) * ct * cf
    g[5] = -(xg * W - xb * B) * ct * sf - (yg * W - yb * B) * st
    # J^T fb
    jf = np.empty(6)
    for i in range(3):
        jf[i] = R[0, i] * fb[0] + R[1, i] * fb[1] + R[2, i] * fb[2]
        jf[3 + i] = Te[0, i] * fb[3] + Te[1, i] * fb[4] + Te[2, i] * fb[5]
    for i in range(6):
        acc = 0.0
        for k in range(6):
            acc += Q[Q_M + 6 * i + k] * ab[k]
        d = (Q[Q_DL + i] + Q[Q_DQ + i] * abs(nu[i])) * nd[i]
        tau[i] = acc + cn[i] + d + g[i] - jf[i]


@njit(cache=True)
def tick_law(Q: NDArray[np.float64], G: NDArray[np.float64], z: float, w_z: float, roll: float, pitch: float,
             yaw: float, p: float, q: float, r: float, psi_dot: float, ref: NDArray[np.float64], auto_z: bool,
             auto_yaw: bool, integral: NDArray[np.float64], tau: NDArray[np.float64], err: NDArray[np.float64]) -> None:
    """The station's law for one tick. ``ref`` = (z_d, z_d', z_d'', psi_d, psi_d', psi_d'',
    z_r', psi_r'): the feed-forward's reference, then the rates the rate errors are taken
    against (the same rates unless the feed-forward looks ahead, gcs.flight.core.StationCore.set_model);
    with ``auto_z`` / ``auto_yaw`` the heave / yaw entries of ``tau`` are overwritten by the
    law's (the others are left as given: the pilot's). ``err`` gets (e_z, e_psi wrapped)."""
    err[0] = z - ref[0]
    err[1] = wrap_pi(yaw - ref[3])
    if not (auto_z or auto_yaw):
        return
    eta = np.empty(6)
    eta[0] = 0.0
    eta[1] = 0.0
    eta[2] = z
    eta[3] = roll
    eta[4] = pitch
    eta[5] = yaw
    nu = np.empty(6)
    nu[0] = 0.0
    nu[1] = 0.0
    nu[2] = w_z / (math.cos(pitch) * math.cos(roll))
    nu[3] = p
    nu[4] = q
    nu[5] = r
    eta_d = eta.copy()
    vd = np.zeros(6)
    ad = np.zeros(6)
    ed = np.zeros(6)
    has = np.zeros(6, dtype=np.bool_)
    G6 = np.zeros((6, 6))
    for a in range(2):
        if not (auto_z if a == 0 else auto_yaw):
            continue
        j = Z if a == 0 else YAW
        has[j] = True
        eta_d[j] = ref[3 * a]
        vd[j] = ref[3 * a + 1]
        ad[j] = ref[3 * a + 2]
        ed[j] = (w_z if a == 0 else psi_dot) - ref[6 + a]
        for k in range(6):
            G6[j, k] = G[a * NG_AXIS + k]
    law = np.empty(6)
    nlpd_plus_kernel(Q, eta, nu, eta_d, vd, ad, ed, G6, has, integral, law)
    if auto_z:
        tau[Z] = law[Z]
    if auto_yaw:
        tau[YAW] = law[YAW]


@njit(cache=True)
def allocate(A: NDArray[np.float64], tau: NDArray[np.float64], forces: NDArray[np.float64],
             commands: NDArray[np.float64], applied: NDArray[np.float64], sat: NDArray[np.bool_]) -> bool:
    """f = T^-1 tau, each thruster clipped to its limits, commands f / limit, and the wrench
    actually applied T f (docs/paper.md §9). Returns whether any thruster saturated."""
    any_sat = False
    for i in range(6):
        f = 0.0
        for k in range(6):
            f += A[A_TINV + 6 * i + k] * tau[k]
        lo = A[A_LO + i]
        hi = A[A_HI + i]
        s = f < lo or f > hi
        sat[i] = s
        any_sat = any_sat or s
        f = min(max(f, lo), hi)
        forces[i] = f
        commands[i] = f / hi if f >= 0.0 else f / -lo
    for i in range(6):
        a = 0.0
        for k in range(6):
            a += A[A_T + 6 * i + k] * forces[k]
        applied[i] = a
    return any_sat


@njit(cache=True)
def integrate_axes(integral: NDArray[np.float64], last_t: NDArray[np.float64], t: float, on_z: bool, on_yaw: bool,
                   G: NDArray[np.float64], e_z: float, e_yaw: float, wanted: NDArray[np.float64],
                   applied: NDArray[np.float64]) -> None:
    """Integral action (docs/paper.md §12) after one tick at time t: I += k_i e dt, clamped to
    i_limit, and only unwinding along an axis whose wrench the thrusters could not deliver.
    ``last_t[0]`` is the time of the previous call (NaN before the first)."""
    dt = 0.0 if math.isnan(last_t[0]) else t - last_t[0]
    last_t[0] = t
    if dt <= 0.0:
        return
    for a in range(2):
        j = Z if a == 0 else YAW
        on = on_z if a == 0 else on_yaw
        e = e_z if a == 0 else e_yaw
        k_i = G[a * NG_AXIS + 6]
        lim = G[a * NG_AXIS + 7]
        if not on or k_i <= 0.0:
            integral[j] = 0.0
            continue
        short = abs(wanted[j] - applied[j]) > 1e-9
        step = k_i * e * dt
        if short and step * integral[j] > 0.0:
            continue
        integral[j] = min(lim, max(-lim, integral[j] + step))
