"""Evaluation criteria of the paper: RMSE, INT (eq 67) and ISTSE.

INT is reported twice (docs/paper.md §5): the paper's figures fit the sum of |tau| over the
20 Hz samples between t1 = 2 s and t2 = 30 s, not the time integral; both are given, labelled.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray


def window(t: ArrayLike, t1: float, t2: float) -> NDArray[np.bool_]:
    t = np.asarray(t, dtype=float)
    eps = 1e-9
    return (t >= t1 - eps) & (t <= t2 + eps)


def _out(x: Any) -> float | NDArray[np.float64]:
    """A float for a 0-d result, else the array."""
    return float(x) if np.ndim(x) == 0 else cast(NDArray[np.float64], x)


def rmse(err: ArrayLike, axis: int = -1) -> float | NDArray[np.float64]:
    """Root mean square along ``axis`` (the time axis: one value per run for a batch)."""
    e = np.asarray(err, dtype=float)
    return _out(np.sqrt(np.mean(e * e, axis=axis)))


def int_samples(t: ArrayLike, tau: ArrayLike, t1: float = 2.0, t2: float = 30.0, axis: int = -1
                ) -> float | NDArray[np.float64]:
    """Sum of |tau| over the samples with t1 <= t <= t2 (the paper's INT)."""
    m = window(t, t1, t2)
    return _out(np.sum(np.abs(np.compress(m, np.asarray(tau, dtype=float), axis=axis)), axis=axis))


def int_time(t: ArrayLike, tau: ArrayLike, t1: float = 2.0, t2: float = 30.0, axis: int = -1
             ) -> float | NDArray[np.float64]:
    """Trapezoidal time integral of |tau| over [t1, t2] (eq 67 taken literally)."""
    m = window(t, t1, t2)
    tau = np.compress(m, np.asarray(tau, dtype=float), axis=axis)
    return _out(np.trapezoid(np.abs(tau), np.asarray(t)[m], axis=axis))


def istse(t: ArrayLike, err: ArrayLike, axis: int = -1) -> float | NDArray[np.float64]:
    """Integral of t^2 e(t)^2 dt, the criterion used to tune Case 1 (Visioli 2001)."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float)
    return _out(np.trapezoid(t * t * e * e, t, axis=axis))
