"""The paper's control laws in their 6-DOF matrix form.

NLPD with gravity/buoyancy compensation (eq 40), set-point regulation:

    tau = g(eta) - J^T(eta) [K_p(.) e + K_d(.) e']

NLPD+ (eq 58 with its sign corrected, docs/paper.md §2: the law for which the closed loop (61)
holds):

    tau = J^T(eta) [M_eta eta_d'' + C_eta eta_d' + D_eta eta_d' + g_eta - K_p(.) e - K_d(.) e']

with e = eta - eta_d. K_p(.) e is computed as the vector of saturation terms u(e_j) (eq 37),
never as a gain times an error, so no division by a vanishing error happens. Axes without gains
(``None``) have no feedback and no reference (their e and eta_d' are zero; docs/paper.md §15).
g(eta) is Fossen's restoring vector, the negative of the paper's eq 12 (docs/paper.md §1).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gcs.control.gains import AxisGains
from gcs.control.kernels import axis_vector, nlpd_plus_kernel, pack_model
from gcs.control.saturation import nl_term
from sim.model import VehicleModel, jacobian
from sim.sensors import wrap_pi


def tracking_error(eta: ArrayLike, eta_d: ArrayLike) -> NDArray[np.float64]:
    """e = eta - eta_d with the angle errors wrapped to (-pi, pi], the short way round
    (docs/paper.md §7)."""
    e: NDArray[np.float64] = np.asarray(eta, dtype=float) - np.asarray(eta_d, dtype=float)
    for j in (3, 4, 5):
        e[j] = wrap_pi(e[j])
    return e


def feedback(e: NDArray[np.float64], e_dot: NDArray[np.float64],
             gains: Sequence[AxisGains | None]) -> NDArray[np.float64]:
    """K_p(.) e + K_d(.) e' as the sum of saturation terms, per DOF (zero where no gains)."""
    out = np.zeros(6)
    for j, g in enumerate(gains):
        if g is not None:
            out[j] = nl_term(e[j], g.b_p, g.d_p, g.mu_p) + nl_term(e_dot[j], g.b_d, g.d_d, g.mu_d)
    return out


def nlpd(model: VehicleModel, eta: NDArray[np.float64], e: NDArray[np.float64], e_dot: NDArray[np.float64],
         gains: Sequence[AxisGains | None]) -> NDArray[np.float64]:
    """Eq 40: set-point regulation with gravity and buoyancy compensation."""
    return model.restoring(eta) - jacobian(eta).T @ feedback(e, e_dot, gains)


def model_vector(model: VehicleModel) -> NDArray[np.float64]:
    """The model packed for the compiled law, once per model."""
    Q: NDArray[np.float64] | None = getattr(model, "_law_vector", None)
    if Q is None:
        Q = model._law_vector = pack_model(model)  # type: ignore[attr-defined]  # a cache kept on the model
    return Q


def nlpd_plus(
    model: VehicleModel, eta: ArrayLike, nu: ArrayLike, eta_d: ArrayLike, eta_d_dot: ArrayLike,
    eta_d_ddot: ArrayLike, e_dot: ArrayLike, gains: Sequence[AxisGains | None], extra: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Eq 58 as corrected (docs/paper.md §2): tracking with model feed-forward. ``extra`` is an
    earth-frame term subtracted with the feedback (the integral action, docs/paper.md §12).
    Returns the body wrench tau. The arithmetic is the compiled
    :func:`gcs.control.kernels.nlpd_plus_kernel`, which the station's tick and the batch runs use."""
    G6 = np.zeros((6, 6))
    has = np.zeros(6, dtype=bool)
    for j, g in enumerate(gains):
        if g is not None:
            has[j] = True
            G6[j] = axis_vector(g)[:6]
    def f(v: ArrayLike) -> NDArray[np.float64]:
        return np.ascontiguousarray(v, dtype=float)

    tau = np.empty(6)
    nlpd_plus_kernel(model_vector(model), f(eta), f(nu), f(eta_d), f(eta_d_dot), f(eta_d_ddot), f(e_dot),
                     G6, has, np.zeros(6) if extra is None else f(extra), tau)
    return tau
