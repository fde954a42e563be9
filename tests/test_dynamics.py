"""The simulator against closed forms of eq 1-2."""

import math

import numpy as np
import pytest

from sim import dynamics as dyn
from sim.batch import BatchSimulator
from sim.environment import Environment
from sim.model import VehicleModel
from sim.simulator import Simulator


def neutral(v, **kw):
    return v.with_changes(net_buoyancy_n=0.0, **kw)


def test_terminal_heave_velocity_is_f_over_Zw(l2rov):
    # The paper's identification of Z_w: neutral buoyancy, a known heave force f, w_lim = f / Z_w.
    sim = Simulator(neutral(l2rov), noise=False, floor_depth_m=None, initial_depth_m=5.0,
                    direct_wrench=True)
    f = 8.0
    for _ in range(400):
        sim.step_wrench([0, 0, f, 0, 0, 0], 0.05)
    assert sim.nu[2] == pytest.approx(f / 80.0, rel=1e-6)


def test_free_decay_time_constants(l2rov):
    # Diagonal inertia so the axes decouple: w(t) = w0 exp(-Z_w t / (m - Z_wdot)),
    # r(t) = r0 exp(-N_r t / (I_zz - N_rdot)).
    v = neutral(l2rov, inertia_kgm2=((0.35, 0, 0), (0, 0.69, 0), (0, 0, 0.65)))
    sim = Simulator(v, noise=False, floor_depth_m=None, initial_depth_m=5.0, direct_wrench=True)
    sim.x[8] = 0.2
    sim.x[11] = 0.5
    sim.step_wrench(np.zeros(6), 1.0)
    assert sim.nu[2] == pytest.approx(0.2 * math.exp(-80.0 / (28.0 + 38.7)), rel=1e-8)
    assert sim.nu[5] == pytest.approx(0.5 * math.exp(-2.9 / (0.65 + 0.39)), rel=1e-8)


def test_buoyant_vehicle_rises_and_floats_at_the_surface(l2rov):
    sim = Simulator(l2rov, noise=False, initial_depth_m=0.5)
    zs = []
    for _ in range(1200):
        sim.step(np.zeros(6), 0.05)
        zs.append(sim.eta[2])
    zs = np.array(zs)
    # it rises (z decreases), never leaves the water, and settles where the lost buoyancy
    # across the waterline band balances the net buoyancy: z = -band * f_b / B
    assert zs[20] < 0.5
    band = l2rov.waterline_band_m
    assert zs.min() > -band
    assert zs[-1] == pytest.approx(-band * 9.0 / l2rov.buoyancy_n, abs=1e-5)


def test_heavy_vehicle_rests_on_the_floor(l2rov):
    sim = Simulator(l2rov.with_changes(net_buoyancy_n=-20.0), noise=False, initial_depth_m=1.0)
    for _ in range(600):
        sim.step(np.zeros(6), 0.05)
    assert 1.2 < sim.eta[2] < 1.2 + 20.0 / 8000.0 + 1e-4


def test_coriolis_does_no_work(l2rov):
    # No input, damping or restoring: kinetic energy 1/2 nu^T M nu is conserved.
    v = l2rov.with_changes(
        net_buoyancy_n=0.0, cb_m=(0.0, 0.0, 0.0), linear_damping=(0.0,) * 6,
        quadratic_damping=(0.0,) * 6,
    )
    sim = Simulator(v, noise=False, floor_depth_m=None, initial_depth_m=50.0, direct_wrench=True,
                    max_step=0.001)
    sim.x[6:12] = [0.3, -0.2, 0.1, 0.4, -0.3, 0.6]
    M = v.mass_matrix()
    T0 = 0.5 * sim.nu @ M @ sim.nu
    for _ in range(100):
        sim.step_wrench(np.zeros(6), 0.1)
    assert 0.5 * sim.nu @ M @ sim.nu == pytest.approx(T0, rel=1e-8)
    # and the velocity did change: Coriolis was active
    assert not np.allclose(sim.nu, [0.3, -0.2, 0.1, 0.4, -0.3, 0.6], atol=1e-3)


def test_kernel_matches_the_matrix_model(l2rov):
    rng = np.random.default_rng(3)
    model = VehicleModel(l2rov)
    P = dyn.pack_params(l2rov, direct_wrench=True)
    E = dyn.default_environment()
    for _ in range(20):
        x = np.zeros(dyn.NX)
        x[:6] = rng.uniform(-0.6, 0.6, 6)
        x[2] = 3.0
        x[6:12] = rng.uniform(-1, 1, 6)
        tau = rng.uniform(-20, 20, 6)
        dx = np.zeros(dyn.NX)
        dyn.derivative(x, tau, P, E, dx)
        assert np.allclose(dx[6:12], model.acceleration(x[:6], x[6:12], tau), rtol=1e-10, atol=1e-10)
        from sim.model import jacobian

        assert np.allclose(dx[:6], jacobian(x[:6]) @ x[6:12], rtol=1e-12, atol=1e-12)


def test_paper_simplification_switch(l2rov):
    x = np.zeros(dyn.NX)
    x[2] = 3.0
    x[6:12] = [0.5, 0.2, 0.1, 0.3, 0.2, 0.4]
    out = []
    for coriolis in (True, False):
        P = dyn.pack_params(l2rov, coriolis=coriolis, direct_wrench=True)
        dx = np.zeros(dyn.NX)
        dyn.derivative(x, np.zeros(6), P, dyn.default_environment(), dx)
        out.append(dx[6:12])
    M = l2rov.mass_matrix()
    D = np.diag(l2rov.linear_damping)
    g = VehicleModel(l2rov).restoring(x[:6])
    assert np.allclose(out[1], np.linalg.solve(M, -D @ x[6:12] - g))
    assert not np.allclose(out[0], out[1])


def test_batch_equals_single(l2rov):
    rng = np.random.default_rng(7)
    n = 6
    vehicles = [l2rov.with_changes(net_buoyancy_n=float(b)) for b in rng.uniform(0, 15, n)]
    batch = BatchSimulator(vehicles)
    singles = [Simulator(v, noise=False) for v in vehicles]
    x0 = rng.uniform(-0.2, 0.2, (n, dyn.NX))
    x0[:, 2] = rng.uniform(0.3, 0.9, n)
    x0[:, 12:] = 0.0
    batch.X[:] = x0
    for k, s in enumerate(singles):
        s.x[:] = x0[k]
    cmds = rng.uniform(-1, 1, (n, 6))
    for _ in range(40):
        batch.step(cmds, 0.05)
        for k, s in enumerate(singles):
            s.step(cmds[k], 0.05)
    for k, s in enumerate(singles):
        assert np.array_equal(batch.X[k], s.x)


def test_thruster_lag_and_limit(l2rov):
    sim = Simulator(l2rov, noise=False, floor_depth_m=None, initial_depth_m=5.0)
    tc = l2rov.thrusters[0].time_constant_s
    sim.step([2.0, 0, 0, 0, 0, 0], tc)  # a command beyond 1 saturates at 21.6 N
    assert sim.thrust[0] == pytest.approx(21.6 * (1 - math.exp(-1.0)), rel=1e-6)
    sim.step([2.0, 0, 0, 0, 0, 0], 20 * tc)
    assert sim.thrust[0] == pytest.approx(21.6, rel=1e-6)


def test_sensors_repeat_and_quantise(l2rov):
    a = Simulator(l2rov, seed=5, initial_depth_m=0.5, floor_depth_m=None)
    b = Simulator(l2rov, seed=5, initial_depth_m=0.5, floor_depth_m=None)
    ra = [a.sense() for _ in range(3000)]
    rb = [b.sense() for _ in range(3000)]
    assert ra == rb
    p = np.array([s.pressure_pa for s in ra])
    assert np.allclose(np.round(p / 20.0) * 20.0, p)  # multiples of 0.2 mbar
    z = np.array([s.depth_m for s in ra])
    assert np.std(z) == pytest.approx(np.sqrt(0.002**2 + 0.00204**2 / 12), rel=0.08)
    assert np.mean(z) == pytest.approx(0.5, abs=2e-4)
    yaw = np.degrees([s.yaw for s in ra])
    assert np.std(yaw) == pytest.approx(0.02, rel=0.08)


def test_environment_rejects_bad_values_by_name():
    with pytest.raises(ValueError, match=r"damping_scale.yaw = -1.0 is outside the allowed range \(0, 20\]"):
        Environment(damping_scale={"yaw": -1.0})
    with pytest.raises(ValueError, match="buoyancy_n = nan"):
        Environment(buoyancy_n=float("nan"))
    with pytest.raises(ValueError, match="unknown axis"):
        Environment(damping_scale={"twist": 1.0})


def test_current_drifts_a_passive_vehicle(l2rov):
    sim = Simulator(neutral(l2rov), noise=False, floor_depth_m=None, initial_depth_m=5.0)
    sim.set_environment(Environment(current_mps=(0.2, 0.0, 0.0)))
    for _ in range(600):
        sim.step(np.zeros(6), 0.05)
    # after many time constants the vehicle moves with the water
    assert sim.nu[0] == pytest.approx(0.2, rel=1e-3)
