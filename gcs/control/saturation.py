"""The variable-parameter saturation term of eq 36 and the equivalent gains of eq 38-39.

    u(h; b, d, mu) = b |h|^mu sign(h)        if |h| > d
                   = b d^(mu - 1) h          if |h| <= d

The two branches meet at |h| = d (both give b d^mu sign(h)), u is odd, mu = 1 gives the linear
law b h whatever d is, and mu = 0 a hard saturation at b. ``d = inf`` is the paper's notation for
the linear case: the whole line is the linear region, and the slope b d^(mu - 1) is read as b
(Table 3's gains with mu = 1; docs/paper.md §14).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.jit import njit


def _linear_slope(b: ArrayLike, d: ArrayLike, mu: ArrayLike) -> NDArray[np.float64]:
    """b d^(mu-1): the slope inside the linear region; b when d is infinite (the linear law)."""
    d = np.asarray(d, dtype=float)
    finite = np.isfinite(d)
    safe_d = np.where(finite, d, 1.0)
    return np.where(finite, b * np.power(safe_d, np.asarray(mu, dtype=float) - 1.0), b)


@njit(cache=True)
def u_term(h: float, b: float, d: float, mu: float) -> float:
    """u(h; b, d, mu) of eq 36 for one value: the definition the control law (compiled, in
    :mod:`gcs.control.kernels`) and :func:`nl_term` both use."""
    a = abs(h)
    # float(): a float to a float power is typed Any (a negative base could give a complex)
    if a > d:
        return float(b * a**mu * (1.0 if h > 0.0 else -1.0))
    if math.isinf(d):
        return b * h
    return float(b * d ** (mu - 1.0) * h)


@njit(cache=True)
def _u_each(h: NDArray[np.float64], b: NDArray[np.float64], d: NDArray[np.float64], mu: NDArray[np.float64],
            out: NDArray[np.float64]) -> None:
    for i in range(h.size):
        out[i] = u_term(h[i], b[i], d[i], mu[i])


def nl_term(h: ArrayLike, b: ArrayLike, d: ArrayLike, mu: ArrayLike) -> float | NDArray[np.float64]:
    """u(h; b, d, mu) of eq 36, elementwise over numpy arrays (scalars give a float)."""
    arrs = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (h, b, d, mu)))
    flat = [np.array(a, dtype=float).ravel() for a in arrs]  # copies: broadcast views are read-only
    out = np.empty_like(flat[0])
    _u_each(flat[0], flat[1], flat[2], flat[3], out)
    return float(out[0]) if arrs[0].ndim == 0 else out.reshape(arrs[0].shape)


def nl_gain(h: ArrayLike, b: ArrayLike, d: ArrayLike, mu: ArrayLike) -> float | NDArray[np.float64]:
    """The equivalent gain k(h) = u(h)/h of eq 38-39 (k_p with the error, k_d with its rate)."""
    h = np.asarray(h, dtype=float)
    outside = np.abs(h) > d
    abs_h = np.where(outside, np.abs(h), 1.0)
    out = np.where(outside, b * np.power(abs_h, np.asarray(mu) - 1.0), _linear_slope(b, d, mu))
    return float(out) if out.ndim == 0 else out


kp_gain = nl_gain
kd_gain = nl_gain


def nl_potential(e: ArrayLike, b: float | NDArray[np.float64], d: float | NDArray[np.float64],
                 mu: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """P(e) = integral_0^e u(xi) d xi: the potential-energy term of the Lyapunov function (48)."""
    e = np.asarray(e, dtype=float)
    a = np.abs(e)
    k = _linear_slope(b, d, mu)
    inside = 0.5 * k * a * a
    if np.all(np.isinf(d)):
        out = inside
    else:
        dd = np.where(np.isfinite(d), d, 0.0)
        outside = 0.5 * k * dd * dd + b * (np.power(a, mu + 1.0) - np.power(dd, mu + 1.0)) / (
            mu + 1.0
        )
        out = np.where(a > d, outside, inside)
    return float(out) if np.ndim(out) == 0 else out

