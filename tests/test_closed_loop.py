"""The closed loop: regulation, Theorem 1's Lyapunov function, steady error under buoyancy."""

import math

import numpy as np
import pytest

from gcs.control import AxisGains, GainSet, nl_potential, nlpd
from gcs.control.gains import PAPER_CASE1, PAPER_CASE2
from gcs.flight.core import StationCore
from sim.environment import Environment
from sim.model import VehicleModel, jacobian
from sim.simulator import Simulator


def fly(vehicle, gains, *, seconds, depth0=0.2, yaw0=0.0, setpoint=None, env=None, noise=False):
    sim = Simulator(vehicle, noise=noise, initial_depth_m=depth0, initial_yaw=math.radians(yaw0))
    if env:
        sim.set_environment(env)
    core = StationCore(vehicle, gains)
    core.tick(sim.sense(), now=0.0)
    core.arm()
    core.set_modes(auto_depth=True, auto_heading=True)
    if setpoint:
        core.set_setpoint(**setpoint)
    log = []
    fly.integrals = []
    for _ in range(int(seconds * 20)):
        s = sim.sense()
        cmd, tel = core.tick(s, now=s.t)
        log.append(tel)
        fly.integrals.append(core.integral[2])
        sim.step(cmd, 0.05)
    fly.core = core
    return sim, log


@pytest.mark.parametrize("gains", [PAPER_CASE1, PAPER_CASE2], ids=["case1", "case2"])
def test_setpoint_regulation_converges(l2rov, gains):
    sim, log = fly(l2rov, gains, seconds=20, setpoint={"depth_m": 0.6, "yaw_deg": 45.0})
    assert sim.eta[2] == pytest.approx(0.6, abs=2e-3)
    assert math.degrees(sim.eta[5]) == pytest.approx(45.0, abs=0.05)
    assert log[-1].depth_err_m == pytest.approx(sim.eta[2] - 0.6, abs=1e-3)


def test_yaw_takes_the_short_way_round(l2rov):
    sim, log = fly(l2rov, PAPER_CASE2, seconds=10, depth0=0.5, yaw0=10.0,
                   setpoint={"yaw_deg": 350.0})
    yaws = np.array([s.yaw_deg for s in log])
    assert np.all(np.abs(yaws) < 12.0)  # through 0, never through 180
    assert yaws[-1] == pytest.approx(-10.0, abs=0.1)


@pytest.mark.slow
def test_lyapunov_function_of_eq_48_does_not_increase(l2rov):
    # Theorem 1 in 6 DOF: NLPD with compensation, ideal actuators, the law evaluated every
    # 0.5 ms on the true state, Coriolis on. V = 1/2 nu^T M nu + sum_j int_0^e_j u_pj.
    model = VehicleModel(l2rov)
    sim = Simulator(l2rov, noise=False, floor_depth_m=None, initial_depth_m=0.4,
                    direct_wrench=True, max_step=0.0005)
    sim.x[:6] = [0.3, -0.2, 0.4, 0.1, -0.05, 0.8]
    eta_d = np.array([0.0, 0.0, 0.7, 0.0, 0.0, 0.0])
    lin = [AxisGains(20, 0.05, 0.1, 13, 0.25, 0.2)] * 3
    rot = [AxisGains(4, 0.0998, 0.09, 5, 0.2499, 0.2)] * 3
    gains = lin + rot
    M = l2rov.mass_matrix()

    def V():
        e = sim.eta - eta_d
        pot = sum(nl_potential(e[j], g.b_p, g.d_p, g.mu_p) for j, g in enumerate(gains))
        return 0.5 * sim.nu @ M @ sim.nu + pot

    values = [V()]
    for _ in range(16000):  # 8 s
        eta = sim.eta.copy()
        e = eta - eta_d
        tau = nlpd(model, eta, e, jacobian(eta) @ sim.nu, gains)
        sim.step_wrench(tau, 0.0005)
        values.append(V())
    v = np.array(values)
    assert np.max(np.diff(v)) <= 1e-7 * v[0]
    assert v[-1] < 0.05 * v[0]


@pytest.mark.parametrize(
    "gains,extra,expected",
    [
        (PAPER_CASE1, 5.0, -5.0 / 70.0),                       # linear: e = -delta / b_p
        (PAPER_CASE2, 5.0, -5.0 / (20.0 * 0.05 ** -0.9)),      # inside |e| <= d: slope b d^(mu-1)
        (PAPER_CASE2, 16.0, -((16.0 / 20.0) ** 10)),           # outside: 20 |e|^0.1 = 16
    ],
    ids=["case1", "case2-linear-region", "case2-saturated-region"],
)
def test_steady_depth_error_under_buoyancy_solves_up_e_equals_delta(l2rov, gains, extra, expected):
    sim, log = fly(l2rov, gains, seconds=60, depth0=0.5, setpoint={"depth_m": 0.5},
                   env=Environment(buoyancy_n=extra))
    assert sim.eta[2] - 0.5 == pytest.approx(expected, abs=2e-4)


def test_integral_action_removes_the_steady_error(l2rov):
    d = PAPER_CASE1.depth
    with_i = GainSet(depth=AxisGains(d.b_p, d.d_p, d.mu_p, d.b_d, d.d_d, d.mu_d, k_i=40.0,
                                     i_limit=30.0), yaw=PAPER_CASE1.yaw)
    sim, _ = fly(l2rov, with_i, seconds=60, depth0=0.5, setpoint={"depth_m": 0.5},
                 env=Environment(buoyancy_n=7.7))
    assert sim.eta[2] == pytest.approx(0.5, abs=1e-3)


def test_integral_is_clamped_when_the_thrusters_cannot_hold(l2rov):
    d = PAPER_CASE1.depth
    g = GainSet(depth=AxisGains(d.b_p, d.d_p, d.mu_p, d.b_d, d.d_d, d.mu_d, k_i=200.0,
                                i_limit=60.0), yaw=PAPER_CASE1.yaw)
    # 80 N of extra buoyancy is more than the three vertical thrusters' 64.8 N
    sim, log = fly(l2rov, g, seconds=30, depth0=0.5, setpoint={"depth_m": 0.5},
                   env=Environment(buoyancy_n=80.0))
    assert log[-1].saturated
    # Conditional integration freezes the integral once the heave demand exceeds the 64.8 N
    # the three vertical thrusters give, short of its clamp, instead of winding up to -60 N.
    hist = np.array(fly.integrals)
    assert np.all(hist[-200:] == hist[-1])  # frozen over the last 10 s
    assert -60.0 < hist[-1] < -(64.8 - 9.0 - 70.0 * abs(log[-1].depth_err_m))
