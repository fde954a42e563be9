"""Evaluation criteria of the paper: RMSE, INT (eq 67) and ISTSE.

INT is reported twice (docs/paper.md §5): the paper's figures fit the sum of |tau| over the
20 Hz samples between t1 = 2 s and t2 = 30 s, not the time integral; both are given, labelled.
"""

from __future__ import annotations

import numpy as np


def window(t, t1: float, t2: float) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    eps = 1e-9
    return (t >= t1 - eps) & (t <= t2 + eps)


def rmse(err) -> float:
    e = np.asarray(err, dtype=float)
    return float(np.sqrt(np.mean(e * e)))


def int_samples(t, tau, t1: float = 2.0, t2: float = 30.0) -> float:
    """Sum of |tau| over the samples with t1 <= t <= t2 (the paper's INT)."""
    m = window(t, t1, t2)
    return float(np.sum(np.abs(np.asarray(tau, dtype=float)[m])))


def int_time(t, tau, t1: float = 2.0, t2: float = 30.0) -> float:
    """Trapezoidal time integral of |tau| over [t1, t2] (eq 67 taken literally)."""
    m = window(t, t1, t2)
    return float(np.trapezoid(np.abs(np.asarray(tau, dtype=float)[m]), np.asarray(t)[m]))


def istse(t, err) -> float:
    """Integral of t^2 e(t)^2 dt, the criterion used to tune Case 1."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float)
    return float(np.trapezoid(t * t * e * e, t))
