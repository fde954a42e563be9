"""Allocation, references, metrics and the laws' algebra, against hand-worked numbers."""

import math

import numpy as np
import pytest

from gcs.control import Allocator, MinJerkTrajectory, metrics, nlpd, nlpd_plus, tracking_error
from gcs.control.gains import PAPER_CASE2
from gcs.control.reference import moves
from sim.model import VehicleModel, jacobian


def test_allocation_is_exact_when_nothing_saturates(l2rov):
    alloc = Allocator(l2rov)
    rng = np.random.default_rng(0)
    for _ in range(50):
        tau = rng.uniform(-1, 1, 6) * np.array([10, 5, 10, 1, 1, 1])
        a = alloc.allocate(tau)
        assert not a.saturated.any()
        assert np.allclose(a.tau_applied, tau, atol=1e-12)
        assert np.all(np.abs(a.commands) <= 1.0)


def test_allocation_reports_the_wrench_actually_applied(l2rov):
    alloc = Allocator(l2rov)
    # 100 N of heave needs 33 N per vertical thruster; each gives only 21.6 N
    a = alloc.allocate([0, 0, 100.0, 0, 0, 0])
    assert a.saturated[:3].all()
    assert np.allclose(a.forces[:3], 21.6)
    assert a.tau_applied[2] == pytest.approx(3 * 21.6)
    assert np.allclose(a.commands[:3], 1.0)
    # L2ROV heave: all three vertical thrusters -> 64.8 N; yaw: T4/T5 at 0.2 m -> 8.64 N m
    assert alloc.axis_max[2] == pytest.approx(64.8)
    assert alloc.axis_max[5] == pytest.approx(2 * 21.6 * 0.2)


def test_yaw_error_takes_the_short_way():
    e = tracking_error([0, 0, 0, 0, 0, math.radians(10)], [0, 0, 0, 0, 0, math.radians(350)])
    assert math.degrees(e[5]) == pytest.approx(20.0)
    e = tracking_error([0, 0, 0, 0, 0, math.radians(-170)], [0, 0, 0, 0, 0, math.radians(170)])
    assert math.degrees(e[5]) == pytest.approx(20.0)


def test_nlpd_plus_reduces_to_nlpd_for_a_constant_reference(l2rov):
    model = VehicleModel(l2rov)
    eta = np.array([0.1, -0.2, 0.5, 0.05, -0.03, 1.0])
    nu = np.array([0.1, 0.05, -0.02, 0.01, 0.02, 0.1])
    eta_d = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.8])
    gains = [PAPER_CASE2.depth] * 3 + [PAPER_CASE2.yaw] * 3
    e = tracking_error(eta, eta_d)
    e_dot = jacobian(eta) @ nu
    a = nlpd_plus(model, eta, nu, eta_d, np.zeros(6), np.zeros(6), e_dot, gains)
    b = nlpd(model, eta, e, e_dot, gains)
    assert np.allclose(a, b, atol=1e-12)
    # eq 40 at rest on target is pure buoyancy compensation: tau_z = +f_b (push down 9 N)
    at_rest = nlpd(model, np.zeros(6), np.zeros(6), np.zeros(6), gains)
    assert np.allclose(at_rest, [0, 0, 9.0, 0, 0, 0])


def test_min_jerk_hand_values():
    tr = MinJerkTrajectory([(0.0, 0.2), (4.0, 0.6)])
    mid = tr.sample(2.0)
    assert mid.pos == pytest.approx(0.4)
    assert mid.vel == pytest.approx(0.4 * 1.875 / 4.0)  # s'(1/2) = 30/16
    assert mid.acc == pytest.approx(0.0, abs=1e-12)
    q = tr.sample(1.0)  # s(1/4) = 10/64 - 15/256 + 6/1024 = 0.103515625
    assert q.pos == pytest.approx(0.2 + 0.4 * 0.103515625)
    assert q.acc == pytest.approx(0.4 * 60 * 0.25 * 0.75 * 0.5 / 16.0)
    assert tr.sample(-1).pos == 0.2 and tr.sample(10).pos == 0.6 and tr.sample(10).vel == 0.0


def test_trajectory_waypoints_must_increase():
    with pytest.raises(ValueError, match=r"depth\[2\]\.t = 1\.0 must be greater"):
        MinJerkTrajectory([(0, 0.2), (2, 0.3), (1, 0.4)], field="depth")


def test_moves_build_the_published_reference():
    pts = moves([(0.0, 5.0, 0.2, 0.6), (12.0, 17.0, 0.6, 0.4)], hold_until=30.0)
    assert pts == [(0.0, 0.2), (5.0, 0.6), (12.0, 0.6), (17.0, 0.4), (30.0, 0.4)]


def test_int_criteria():
    t = np.arange(0, 30.0001, 0.05)
    tau = np.full_like(t, -9.0)
    # 2.0 s to 30.0 s inclusive at 20 Hz is 561 samples
    assert metrics.int_samples(t, tau) == pytest.approx(561 * 9.0)
    assert metrics.int_time(t, tau) == pytest.approx(28 * 9.0)
    assert metrics.rmse([3.0, -4.0]) == pytest.approx(math.sqrt(12.5))
    assert metrics.istse([0.0, 1.0, 2.0], [1.0, 1.0, 1.0]) == pytest.approx(0.5 * (0 + 1) + 0.5 * (1 + 4))


def test_bluerov2_preset_loads_and_allocates_what_it_can_actuate():
    from sim.vehicle import available_vehicles, load_vehicle

    assert {"l2rov", "bluerov2"} <= set(available_vehicles())
    v = load_vehicle("bluerov2")
    assert v.mass_kg == 13.5 and v.quadratic_damping[0] == 141.0
    alloc = Allocator(v)
    # four vectored horizontal thrusters and two vertical ones: pitch cannot be actuated, so the
    # pseudo-inverse gives the nearest wrench; one without pitch is met exactly
    assert np.linalg.matrix_rank(alloc.T) == 5
    tau = np.array([10.0, -5.0, 8.0, 0.5, 0.0, 1.0])
    assert np.allclose(alloc.allocate(tau).tau_applied, tau, atol=1e-9)
    assert alloc.axis_max[4] == 0.0


def test_unknown_vehicle_names_the_choices():
    from sim.vehicle import load_vehicle

    with pytest.raises(ValueError, match="available: bluerov2, l2rov"):
        load_vehicle("nautilus")
