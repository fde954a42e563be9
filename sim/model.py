"""The 6-DOF vehicle model of eq 1-2 in matrix form (Fossen's convention, docs/paper.md §1).

    M nu' + C(nu) nu + D(nu) nu + g(eta) = tau,      eta' = J(eta) nu

These numpy functions are the model the controller compensates with (NLPD+ needs the matrices
M_eta, C_eta, D_eta, g_eta, not just their products with a velocity), and the reference against
which the simulator's fast vector kernel (:mod:`sim.dynamics`) is tested. The body origin is the
centre of gravity, as in the paper.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.vehicle import Vehicle, skew


def rotation(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """R_zyx = R_z(psi) R_y(theta) R_x(phi): body to NED (the paper's J_1)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def euler_rate_matrix(phi: float, theta: float) -> NDArray[np.float64]:
    """T(phi, theta): body rates (p, q, r) to Euler rates; singular at theta = +-90 deg."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def jacobian(eta: NDArray[np.float64]) -> NDArray[np.float64]:
    """J(eta) = diag(R, T) of eq 2."""
    J = np.zeros((6, 6))
    J[:3, :3] = rotation(eta[3], eta[4], eta[5])
    J[3:, 3:] = euler_rate_matrix(eta[3], eta[4])
    return J


def jacobian_dot(eta: NDArray[np.float64], nu: NDArray[np.float64]) -> NDArray[np.float64]:
    """dJ/dt along the motion: R' = R S(omega), T' = dT/dphi phi' + dT/dtheta theta'."""
    phi, theta = eta[3], eta[4]
    R = rotation(phi, theta, eta[5])
    T = euler_rate_matrix(phi, theta)
    dphi, dtheta, _ = T @ np.asarray(nu[3:])
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st, tt = math.cos(theta), math.sin(theta), math.tan(theta)
    dT_dphi = np.array([[0.0, cf * tt, -sf * tt], [0.0, -sf, -cf], [0.0, cf / ct, -sf / ct]])
    c2 = ct * ct
    dT_dtheta = np.array(
        [[0.0, sf / c2, cf / c2], [0.0, 0.0, 0.0], [0.0, sf * st / c2, cf * st / c2]]
    )
    Jd = np.zeros((6, 6))
    Jd[:3, :3] = R @ skew(nu[3:])
    Jd[3:, 3:] = dT_dphi * dphi + dT_dtheta * dtheta
    return Jd


class VehicleModel:
    """Constant model matrices of one vehicle, and the state-dependent ones as methods.

    ``coriolis=False`` gives the paper's low-speed simplification (C = 0); by default C(nu) is kept
    (docs/paper.md §13).
    """

    def __init__(self, vehicle: Vehicle, coriolis: bool = True):
        self.vehicle = vehicle
        self.coriolis = coriolis
        self.M = vehicle.mass_matrix()
        self.M_inv = np.linalg.inv(self.M)
        self.inertia = np.asarray(vehicle.inertia_kgm2)
        self.added = -np.asarray(vehicle.added_mass)  # positive added mass, diag of M_A
        self.Dl = np.asarray(vehicle.linear_damping)
        self.Dq = np.asarray(vehicle.quadratic_damping)
        self.W = vehicle.weight_n
        self.B = vehicle.buoyancy_n
        self.rg = np.asarray(vehicle.cg_m)
        self.rb = np.asarray(vehicle.cb_m)

    def coriolis_matrix(self, nu: ArrayLike) -> NDArray[np.float64]:
        """C(nu) = C_RB(nu) + C_A(nu), skew-symmetric parametrisations (Fossen 2011, 3.63, 6.43)."""
        C = np.zeros((6, 6))
        if not self.coriolis:
            return C
        nu = np.asarray(nu, dtype=float)
        m = self.vehicle.mass_kg
        v1, v2 = nu[:3], nu[3:]
        C[:3, 3:] = -m * skew(v1)
        C[3:, :3] = -m * skew(v1)
        C[3:, 3:] = -skew(self.inertia @ v2)
        a1 = self.added[:3] * v1
        a2 = self.added[3:] * v2
        C[:3, 3:] += -skew(a1)
        C[3:, :3] += -skew(a1)
        C[3:, 3:] += -skew(a2)
        return C

    def damping_matrix(self, nu: ArrayLike) -> NDArray[np.float64]:
        """D(nu) = diag(D_l) + diag(D_q |nu|) (eq 6-7 plus optional quadratic damping)."""
        return np.diag(self.Dl + self.Dq * np.abs(np.asarray(nu, dtype=float)))

    def restoring(self, eta: NDArray[np.float64], buoyancy_n: float | None = None) -> NDArray[np.float64]:
        """g(eta), Fossen 2011 eq 4.6; with B > W and tau = 0 the vehicle rises. This is the
        negative of the paper's eq 12 (docs/paper.md §1)."""
        W = self.W
        B = self.B if buoyancy_n is None else buoyancy_n
        phi, theta = eta[3], eta[4]
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        xg, yg, zg = self.rg
        xb, yb, zb = self.rb
        return np.array(
            [
                (W - B) * st,
                -(W - B) * ct * sf,
                -(W - B) * ct * cf,
                -(yg * W - yb * B) * ct * cf + (zg * W - zb * B) * ct * sf,
                (zg * W - zb * B) * st + (xg * W - xb * B) * ct * cf,
                -(xg * W - xb * B) * ct * sf - (yg * W - yb * B) * st,
            ]
        )

    def acceleration(self, eta: NDArray[np.float64], nu: ArrayLike, tau: ArrayLike) -> NDArray[np.float64]:
        """nu' from eq 1 with no disturbance: the reference for the simulator's kernel."""
        v = np.asarray(nu, dtype=float)
        rhs = (
            np.asarray(tau, dtype=float)
            - self.coriolis_matrix(v) @ v
            - self.damping_matrix(v) @ v
            - self.restoring(eta)
        )
        dnu: NDArray[np.float64] = self.M_inv @ rhs
        return dnu

    def earth_frame(
        self, eta: NDArray[np.float64], nu: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(M_eta, C_eta, D_eta, g_eta, J) of eq 57, the model NLPD+ compensates with."""
        J = jacobian(eta)
        Ji = np.linalg.inv(J)
        JiT = Ji.T
        Jd = jacobian_dot(eta, nu)
        M_eta = JiT @ self.M @ Ji
        C_eta = JiT @ (self.coriolis_matrix(nu) - self.M @ Ji @ Jd) @ Ji
        D_eta = JiT @ self.damping_matrix(nu) @ Ji
        g_eta = JiT @ self.restoring(eta)
        return M_eta, C_eta, D_eta, g_eta, J
