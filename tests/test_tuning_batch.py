"""The closed-loop batch simulator: a row is the station's tick against the simulator, exactly.

A batch row must reproduce the `gcs reproduce` trajectory of the same case and seed (to 1e-9;
it is in fact the same arithmetic), rows must not depend on each other, and the compiled law
must equal the paper's eq 58 in its earth-frame matrix form.
"""

import dataclasses
import math

import numpy as np
import pytest

import gcs.flight.core
from gcs.control import PAPER_CASE1, PAPER_CASE2
from gcs.control.gains import AxisGains, GainSet
from gcs.control.kernels import pack_gains
from gcs.control.laws import nlpd_plus, tracking_error
from gcs.offline.paper.reproduce import SCENARIOS, run_case
from gcs.tuning import batch as b
from gcs.tuning.scenario import load_scenario
from sim.environment import Environment
from sim.model import VehicleModel

CASES = [("scenario1", "case1", PAPER_CASE1), ("scenario1", "case2", PAPER_CASE2),
         ("scenario2", "case1", PAPER_CASE1), ("scenario2", "case2", PAPER_CASE2)]


def test_a_batch_row_reproduces_gcs_reproduce(l2rov):
    scenario = load_scenario("paper1")  # the references; each row carries its own environment
    runs = [b.RunSpec(l2rov, l2rov, g, seed=1, environment=SCENARIOS[s]) for s, _, g in CASES]
    Y = b.simulate(runs, scenario)
    assert Y.shape == (4, 601, b.NY)
    for k, (s, _, g) in enumerate(CASES):
        ref = run_case(g, SCENARIOS[s], seed=1)
        y = Y[k]
        for got, want in ((y[:, b.Y_T], ref.t), (y[:, b.Y_Z], ref.z), (y[:, b.Y_ZREF], ref.z_ref),
                          (y[:, b.Y_EZ], ref.e_z), (np.degrees(y[:, b.Y_YAW]), ref.yaw_deg),
                          (np.degrees(y[:, b.Y_EYAW]), ref.e_yaw_deg), (y[:, b.Y_TAUZ], ref.tau_z),
                          (y[:, b.Y_TAUYAW], ref.tau_yaw)):
            assert np.max(np.abs(got - want)) <= 1e-9
    # scenario 2's buoyancy really reached the plant: Case 1 settles 7.7 N / 70 N/m = 11 cm high
    assert np.mean(Y[2, -40:, b.Y_EZ]) == pytest.approx(-0.11, abs=0.005)


def test_rows_do_not_depend_on_each_other(l2rov):
    """Each row alone and in a mixed batch (other gains, plant, environment, seed) is the same
    to the bit: the batch size or its company never changes a result."""
    s = load_scenario("paper2")
    heavier = l2rov.with_changes(linear_damping=tuple(1.2 * d for d in l2rov.linear_damping))
    runs = [b.RunSpec(l2rov, l2rov, PAPER_CASE2, seed=3),
            b.RunSpec(heavier, l2rov, PAPER_CASE1, seed=4, environment=Environment(buoyancy_n=2.0)),
            b.RunSpec(l2rov, l2rov, PAPER_CASE1, seed=5, noise=False)]
    together = b.simulate(runs, s)
    for k, r in enumerate(runs):
        assert np.array_equal(b.simulate([r], s)[0], together[k])
    assert not np.array_equal(together[0], together[1])
    # the noiseless row: no 2 mm noise on the readings, so the filtered depth moves smoothly
    assert np.all(np.abs(np.diff(together[2, :50, b.Y_Z])) < 0.01)


def test_each_row_flies_its_own_reference(l2rov):
    """A row's own reference (and start on it) equals that reference given as the scenario."""
    s = load_scenario("paper1")
    own = (((0.0, 0.5), (3.0, 0.9)), ((0.0, 1.0), (2.0, -1.0)))
    mixed = b.simulate([b.RunSpec(l2rov, l2rov, PAPER_CASE2, seed=2),
                        b.RunSpec(l2rov, l2rov, PAPER_CASE2, seed=2, reference=own)], s)
    alone = b.simulate([b.RunSpec(l2rov, l2rov, PAPER_CASE2, seed=2)],
                       dataclasses.replace(s, depth=own[0], yaw=own[1]))
    assert np.array_equal(mixed[1], alone[0])
    assert mixed[1, 0, b.Y_ZREF] == 0.5 and mixed[1, -1, b.Y_ZREF] == 0.9
    assert mixed[1, -1, b.Y_YAWREF] == pytest.approx(-1.0)
    assert mixed[0, -1, b.Y_ZREF] == 0.7  # the other row keeps the scenario's


def test_the_station_tick_calls_the_compiled_law(l2rov, monkeypatch):
    """One definition: StationCore.tick runs the kernel the batch runs (counted per tick)."""
    calls = []
    real = gcs.flight.core.tick_law

    def counting(*a):
        calls.append(a[1].copy())
        return real(*a)

    monkeypatch.setattr(gcs.flight.core, "tick_law", counting)
    run_case(PAPER_CASE2, SCENARIOS["scenario1"], duration_s=1.0)
    assert len(calls) == 1 + 21  # the start tick, then 1 s at 20 Hz with both ends
    assert np.array_equal(calls[-1], pack_gains(PAPER_CASE2))


def _eq58_matrix_form(model, eta, nu, eta_d, v, a, e_dot, gains, extra):
    """tau = J^T [M_eta a + (C_eta + D_eta) v + g_eta - K_p(.)e - K_d(.)e' - extra] (eq 57-58)."""
    from gcs.control.laws import feedback

    M_eta, C_eta, D_eta, g_eta, J = model.earth_frame(eta, nu)
    fb = feedback(tracking_error(eta, eta_d), e_dot, gains) + extra
    return J.T @ (M_eta @ a + (C_eta + D_eta) @ v + g_eta - fb)


@pytest.mark.parametrize("coriolis", [True, False])
def test_compiled_law_equals_eq_58_in_matrix_form(l2rov, coriolis):
    """At a general attitude and velocity, with references on every axis and quadratic damping
    and an off-centre centre of gravity's worth of restoring terms, the kernel's identity
    J^T M_eta = M J^-1 gives eq 58's wrench to 1e-9."""
    v = l2rov.with_changes(quadratic_damping=(5.0, 6.0, 7.0, 0.1, 0.2, 0.3), cb_m=(0.01, -0.02, -0.03))
    model = VehicleModel(v, coriolis=coriolis)
    eta = np.array([0.3, -0.2, 0.7, 0.15, -0.1, 2.5])
    nu = np.array([0.2, -0.1, 0.05, 0.1, -0.2, 0.3])
    eta_d = np.array([0.25, -0.1, 0.6, 0.1, 0.0, -3.0])
    vd = np.array([0.1, 0.05, -0.2, 0.02, -0.03, 0.5])
    ad = np.array([0.01, -0.02, 0.3, 0.05, 0.01, -0.2])
    e_dot = nu * 0.5 - vd
    g = AxisGains(b_p=20.0, d_p=0.05, mu_p=0.1, b_d=13.0, d_d=0.25, mu_d=0.2)
    gains = [g, None, g, dataclasses.replace(g, b_p=3.0), None, PAPER_CASE2.yaw]
    extra = np.array([0.0, 0.0, 1.5, 0.0, 0.0, -0.2])
    want = _eq58_matrix_form(model, eta, nu, eta_d, vd, ad, e_dot, gains, extra)
    got = nlpd_plus(model, eta, nu, eta_d, vd, ad, e_dot, gains, extra=extra)
    assert np.max(np.abs(got - want)) <= 1e-9
    # the yaw error went the short way: 2.5 - (-3.0) = 5.5 rad wraps to 5.5 - 2 pi
    assert tracking_error(eta, eta_d)[5] == pytest.approx(5.5 - 2 * math.pi)


def test_integral_action_in_the_batch_removes_the_steady_error(l2rov):
    """The batch runs the integral of docs/paper.md §12: with k_i on depth, scenario 2's 7.7 N
    leaves no steady error (Case 1 alone leaves 11 cm)."""
    gi = GainSet(depth=dataclasses.replace(PAPER_CASE1.depth, k_i=40.0, i_limit=30.0), yaw=PAPER_CASE1.yaw)
    s = dataclasses.replace(load_scenario("paper2"), duration_s=60.0)
    Y = b.simulate([b.RunSpec(l2rov, l2rov, gi, seed=1), b.RunSpec(l2rov, l2rov, PAPER_CASE1, seed=1)], s)
    assert abs(np.mean(Y[0, -100:, b.Y_EZ])) < 0.002
    assert np.mean(Y[1, -40:, b.Y_EZ]) == pytest.approx(-0.11, abs=0.005)
