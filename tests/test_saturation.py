"""eq 36-39 against values worked out by hand."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.control import kp_gain, nl_potential, nl_term

finite = st.floats(min_value=-50, max_value=50, allow_nan=False)
pos = st.floats(min_value=1e-3, max_value=100)
mus = st.floats(min_value=0.0, max_value=1.0)


def test_hand_values_outside_linear_region():
    # Case 2 depth: b = 20, d = 0.05, mu = 0.1; h = 0.1 > d: 20 * 0.1^0.1 = 20 * e^(-0.230259)
    assert nl_term(0.1, 20.0, 0.05, 0.1) == pytest.approx(15.886566, rel=1e-6)
    assert nl_term(-0.1, 20.0, 0.05, 0.1) == pytest.approx(-15.886566, rel=1e-6)


def test_hand_values_inside_linear_region():
    # |h| = 0.02 <= d: b d^(mu-1) h = 20 * 0.05^-0.9 * 0.02 = 20 * 20^0.9 * 0.02 = 20 * 14.82269 * 0.02
    assert nl_term(0.02, 20.0, 0.05, 0.1) == pytest.approx(5.929076, rel=1e-6)


def test_infinite_d_is_the_linear_law():
    assert nl_term(0.3, 70.0, math.inf, 1.0) == pytest.approx(21.0)
    assert nl_term(-2.0, 11.0, math.inf, 1.0) == pytest.approx(-22.0)


def test_mu_zero_is_a_hard_saturation():
    assert nl_term(5.0, 3.0, 1.0, 0.0) == pytest.approx(3.0)
    assert nl_term(0.5, 3.0, 1.0, 0.0) == pytest.approx(1.5)
    assert nl_term(-40.0, 3.0, 1.0, 0.0) == pytest.approx(-3.0)


@given(b=pos, d=pos, mu=mus)
def test_continuous_at_d(b, d, mu):
    eps = d * 1e-9
    inside = nl_term(d - eps, b, d, mu)
    outside = nl_term(d + eps, b, d, mu)
    at = b * d**mu
    assert inside == pytest.approx(at, rel=1e-6)
    assert outside == pytest.approx(at, rel=1e-6)


@given(h=finite, b=pos, d=pos, mu=mus)
def test_odd(h, b, d, mu):
    assert nl_term(-h, b, d, mu) == -nl_term(h, b, d, mu)


@given(h=finite, b=pos, d=pos)
def test_linear_when_mu_is_one(h, b, d):
    assert nl_term(h, b, d, 1.0) == pytest.approx(b * h, rel=1e-9, abs=1e-12)


@given(b=pos, d=pos, mu=st.floats(min_value=0.0, max_value=0.95))
def test_bounded_growth_when_mu_below_one(b, d, mu):
    h = np.array([2.0, 10.0, 100.0, 1e4]) * d
    u = nl_term(h, b, d, mu)
    assert np.all(np.diff(u) >= 0)  # monotone
    assert np.all(u <= b * h**mu * (1 + 1e-12))  # never more than b |h|^mu
    ratio = u / h  # the equivalent gain falls as the error grows
    assert np.all(np.diff(ratio) < 0)


def test_vectorised_shape_and_gain_identity():
    h = np.linspace(-1, 1, 11).reshape(11, 1)
    u = nl_term(h, 4.0, 0.1, 0.09)
    assert u.shape == (11, 1)
    nz = h != 0
    assert np.allclose(kp_gain(h, 4.0, 0.1, 0.09)[nz] * h[nz], u[nz])


def test_potential_is_the_integral_of_u():
    b, d, mu = 20.0, 0.05, 0.1
    # inside: 0.5 * b d^(mu-1) e^2
    assert nl_potential(0.03, b, d, mu) == pytest.approx(0.5 * 20 * 0.05**-0.9 * 0.03**2)
    # numerically integrate u from 0 to 0.3 and compare with the closed form
    x = np.linspace(0, 0.3, 300001)
    numeric = np.trapezoid(nl_term(x, b, d, mu), x)
    assert nl_potential(0.3, b, d, mu) == pytest.approx(numeric, rel=1e-6)
    assert nl_potential(-0.3, b, d, mu) == nl_potential(0.3, b, d, mu)
    assert nl_potential(0.3, 70.0, math.inf, 1.0) == pytest.approx(0.5 * 70 * 0.09)
