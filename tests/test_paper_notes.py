"""The points of docs/paper.md that no other test pins, each against numbers worked out by hand
from the equations. Section numbers refer to docs/paper.md."""

import importlib
import math

import numpy as np
import pytest

from gcs.control import PAPER_CASE1, MinJerkTrajectory, nlpd_plus
from gcs.control.estimator import DepthRateFilter, yaw_rate
from gcs.control.reference import moves
from gcs.flight.core import StationCore
from sim import dynamics as dyn
from sim.environment import Environment
from sim.model import VehicleModel
from sim.sensors import ATMOSPHERE_PA, SensorSample

# L2ROV: W = 28 kg * 9.81 = 274.68 N, B = W + 9 N = 283.68 N, centre of buoyancy 3 cm above
# the centre of gravity (z_b = 0.03 m in the paper's notation, cb_m = (0, 0, -0.03)).
B = 283.68
ZB = 0.03
DIAGONAL_INERTIA = ((0.35, 0.0, 0.0), (0.0, 0.69, 0.0), (0.0, 0.0, 0.65))


def _accel(vehicle, eta, nu, env=None):
    """nu' from the simulator's kernel with ideal actuators and no input."""
    P = dyn.pack_params(vehicle, direct_wrench=True)
    E = (env or Environment()).pack()
    x = np.zeros(dyn.NX)
    x[:6] = eta
    x[6:12] = nu
    dx = np.zeros(dyn.NX)
    dyn.derivative(x, np.zeros(6), P, E, dx)
    return dx[6:12]


def _reproduce():
    """The reproduction module, :mod:`gcs.offline.paper.reproduce`."""
    return importlib.import_module("gcs.offline.paper.reproduce")


# --- §1: g(eta) is minus the paper's eq 12 --------------------------------------------------
def test_restoring_vector_is_minus_eq_12(l2rov):
    phi, theta = 0.2, 0.1
    g = VehicleModel(l2rov).restoring([0.0, 0.0, 0.5, phi, theta, 0.3])
    # eq 12 as printed: (f_b s_th, -f_b c_th s_phi, -f_b c_th c_phi, -z_b B c_th s_phi, -z_b B s_th, 0)
    # with f_b = 9 N: (0.898501, -1.779091, -8.776533, -1.682309, -0.849622, 0)
    eq12 = np.array([0.898501, -1.779091, -8.776533, -1.682309, -0.849622, 0.0])
    assert np.allclose(g, -eq12, atol=1e-6)
    # the heave entry is +f_b c_th c_phi: eq 1 then gives w' < 0, the buoyant vehicle rises
    assert g[2] == pytest.approx(9.0 * math.cos(theta) * math.cos(phi))


def test_restoring_moment_rights_a_rolled_vehicle(l2rov):
    # rolled 0.2 rad at rest, diagonal inertia so the roll row decouples:
    # p' = -z_b B sin(phi) / (I_xx - K_pdot) = -0.03 * 283.68 * 0.198669 / (0.35 + 0.25)
    v = l2rov.with_changes(inertia_kgm2=DIAGONAL_INERTIA)
    acc = _accel(v, [0.0, 0.0, 0.5, 0.2, 0.0, 0.0], np.zeros(6))
    assert acc[3] == pytest.approx(-2.817926, abs=1e-6)
    # and pitched 0.1 rad: q' = -z_b B sin(theta) / (I_yy - M_qdot) = -0.849622 / 1.10
    acc = _accel(v, [0.0, 0.0, 0.5, 0.0, 0.1, 0.0], np.zeros(6))
    assert acc[4] == pytest.approx(-0.849622 / 1.10, abs=1e-6)


# --- §2: the feed-forward of NLPD+ enters with a plus sign ----------------------------------
def test_nlpd_plus_feeds_forward_with_the_corrected_sign(l2rov):
    model = VehicleModel(l2rov)
    gains = [None, None, PAPER_CASE1.depth, None, None, PAPER_CASE1.yaw]
    # Level, 1 cm below a reference descending at 0.2 m/s and accelerating at 0.1 m/s^2, moving
    # with it: tau_z = (m - Z_wdot) a + Z_w v + f_b - k_p e = 66.7 * 0.1 + 80 * 0.2 + 9 - 70 * 0.01
    eta = np.array([0.0, 0.0, 0.51, 0.0, 0.0, 0.0])
    nu = np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    tau = nlpd_plus(model, eta, nu, [0, 0, 0.5, 0, 0, 0], [0, 0, 0.2, 0, 0, 0],
                    [0, 0, 0.1, 0, 0, 0], np.zeros(6), gains)
    assert tau[2] == pytest.approx(30.97, abs=1e-9)
    # eq 58 as printed (same g) would give -(6.67 + 16 + 9 + 0.7) = -32.37 N: a push upward
    # On a yaw reference turning at 0.5 rad/s and accelerating at 0.2 rad/s^2, on track:
    # tau_N = (I_zz - N_rdot) r' + N_r r = 1.04 * 0.2 + 2.9 * 0.5
    eta = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    nu = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])
    tau = nlpd_plus(model, eta, nu, eta, [0, 0, 0, 0, 0, 0.5], [0, 0, 0, 0, 0, 0.2],
                    np.zeros(6), gains)
    assert tau[5] == pytest.approx(1.658, abs=1e-9)
    assert tau[2] == pytest.approx(9.0, abs=1e-9)


# --- §4: damping is eq 7, not Y_v = Z_w and M_q = N_r ----------------------------------------
def test_damping_is_eq_7(l2rov):
    assert l2rov.linear_damping == (30.0, 70.0, 80.0, 1.4, 2.5, 2.9)
    v = l2rov.with_changes(inertia_kgm2=DIAGONAL_INERTIA, net_buoyancy_n=0.0, cb_m=(0, 0, 0))
    # sway at 0.1 m/s: v' = -Y_v v / (m - Y_vdot) = -70 * 0.1 / 42.8 (80 would give -0.186916)
    acc = _accel(v, [0, 0, 0.5, 0, 0, 0], [0, 0.1, 0, 0, 0, 0])
    assert acc[1] == pytest.approx(-0.163551, abs=1e-6)
    # pitch at 0.1 rad/s: q' = -M_q q / (I_yy - M_qdot) = -2.5 * 0.1 / 1.10 (2.9 would give -0.263636)
    acc = _accel(v, [0, 0, 0.5, 0, 0, 0], [0, 0, 0, 0, 0.1, 0])
    assert acc[4] == pytest.approx(-0.227273, abs=1e-6)


# --- §6: scenario 2's perturbations of the plant ---------------------------------------------
def test_scenario2_perturbs_the_plant_by_buoyancy_and_yaw_damping(l2rov):
    v = l2rov.with_changes(inertia_kgm2=DIAGONAL_INERTIA)
    env = Environment(buoyancy_n=7.7, damping_scale={"yaw": 1.9})
    # level at rest: w' = -(9 + 7.7) / (m - Z_wdot) = -16.7 / 66.7 (rising)
    acc = _accel(v, [0, 0, 0.5, 0, 0, 0], np.zeros(6), env)
    assert acc[2] == pytest.approx(-0.250375, abs=1e-6)
    # turning at 0.5 rad/s: r' = -1.9 * N_r * r / (I_zz - N_rdot) = -1.9 * 2.9 * 0.5 / 1.04
    acc = _accel(v, [0, 0, 0.5, 0, 0, 0], [0, 0, 0, 0, 0, 0.5], env)
    assert acc[5] == pytest.approx(-2.649038, abs=1e-6)


def test_scenario2_disturbances_of_the_reproduction():
    r = _reproduce()
    implied, literal = r.SCENARIOS["scenario2"], r.SCENARIOS["scenario2_literal"]
    assert implied.buoyancy_n == pytest.approx(0.11 * 70.0)  # Case 1's 11 cm at k_p = 70 N/m
    assert literal.buoyancy_n == pytest.approx(3.3 * 9.0)  # "+330 %" of 9 N
    for env in (implied, literal):
        assert env.damping_scale == {"yaw": 1.9}  # N_r + 90 %
    assert r.SCENARIOS["scenario1"] == Environment()


# --- §8: the depth rate and the heading rate -------------------------------------------------
def test_depth_rate_filter_hand_values():
    f = DepthRateFilter(0.5)
    assert f.beta == pytest.approx(1.0 / 6.0)  # alpha^2 / (2 - alpha)
    assert f.update(0.0, 0.50) == (0.50, 0.0)  # the first reading starts the filter at rest
    # predict 0.50, innovation 0.01: z = 0.50 + 0.5 * 0.01, w = (1/6) / 0.05 * 0.01
    z, w = f.update(0.05, 0.51)
    assert (z, w) == pytest.approx((0.505, 1.0 / 30.0))
    # predict 0.505 + 0.05/30 = 0.5066667, innovation 0.0133333
    z, w = f.update(0.10, 0.52)
    assert (z, w) == pytest.approx((0.5133333, 0.0777778), abs=1e-7)
    # a steady descent at 0.2 m/s is followed without lag once the filter has settled
    for k in range(3, 400):
        z, w = f.update(0.05 * k, 0.5 + 0.2 * 0.05 * k)
    assert w == pytest.approx(0.2, abs=1e-9)
    assert z == pytest.approx(0.5 + 0.2 * 0.05 * 399, abs=1e-9)


def test_heading_rate_is_the_last_row_of_J():
    # psi' = (sin(phi) q + cos(phi) r) / cos(theta) = (0.0998334 * 0.3 + 0.9950042 * 0.4) / 0.9800666
    assert yaw_rate(0.1, 0.2, 0.3, 0.4) == pytest.approx(0.4366557, abs=1e-7)
    assert yaw_rate(0.0, 0.0, 0.3, 0.4) == 0.4


# --- §9: the configuration matrix from positions and directions ------------------------------
def test_configuration_matrix_columns_are_force_and_r_cross_force(l2rov):
    T = l2rov.thruster_matrix()
    expected = np.array([
        # X    Y    Z     K      M      N
        [0.0, 0.0, 1.0, 0.00, -0.30, 0.0],  # T1 (0.30, 0, 0), pushing +z
        [0.0, 0.0, 1.0, -0.22, 0.15, 0.0],  # T2 (-0.15, -0.22, 0), +z
        [0.0, 0.0, 1.0, 0.22, 0.15, 0.0],  # T3 (-0.15, 0.22, 0), +z
        [1.0, 0.0, 0.0, 0.00, 0.00, 0.2],  # T4 (0, -0.20, 0), +x
        [1.0, 0.0, 0.0, 0.00, 0.00, -0.2],  # T5 (0, 0.20, 0), +x
        [0.0, 1.0, 0.0, 0.00, 0.00, 0.0],  # T6 at the origin, +y
    ]).T
    assert np.allclose(T, expected, atol=1e-15)
    # eq 15 writes tau_M = +sum l_ix f_i and tau_N = +sum l_iy f_i: r x F gives the minus signs
    assert T[4, 0] == pytest.approx(-0.30) and T[5, 4] == pytest.approx(-0.20)


# --- §10: the published reference trajectories -----------------------------------------------
def test_published_trajectories():
    r = _reproduce()
    assert r.DEPTH_MOVES == [(0.0, 5.0, 0.2, 0.6), (12.0, 17.0, 0.6, 0.4), (22.0, 26.0, 0.4, 0.7)]
    assert r.YAW_MOVES == [(0.0, 4.0, 0.0, 90.0), (10.0, 14.0, 90.0, -45.0),
                           (20.0, 24.0, -45.0, 30.0)]
    depth = MinJerkTrajectory(moves(r.DEPTH_MOVES, 30.0))
    yaw = MinJerkTrajectory(moves(r.YAW_MOVES, 30.0))
    # halfway through each minimum-jerk move the reference is halfway, at the move's top speed
    # 1.875 * (change) / (duration)
    for tr, t, pos, vel in [(depth, 2.5, 0.4, 1.875 * 0.4 / 5), (depth, 14.5, 0.5, -1.875 * 0.2 / 5),
                            (depth, 24.0, 0.55, 1.875 * 0.3 / 4), (yaw, 2.0, 45.0, 1.875 * 90 / 4),
                            (yaw, 12.0, 22.5, -1.875 * 135 / 4), (yaw, 22.0, -7.5, 1.875 * 75 / 4)]:
        s = tr.sample(t)
        assert (s.pos, s.vel) == pytest.approx((pos, vel))
    # it starts where the simulated vehicle starts, at rest, and stays inside the 1.2 m pool
    assert depth.sample(0.0).pos == 0.2 and yaw.sample(0.0).pos == 0.0
    zs = [depth.sample(t).pos for t in np.arange(0.0, 30.01, 0.05)]
    assert 0.2 <= min(zs) and max(zs) <= 0.7 < 1.2
    assert depth.sample(30.0).pos == 0.7 and yaw.sample(30.0).pos == 30.0


# --- §11: the defaults for what the paper does not give --------------------------------------
def test_vehicle_defaults(l2rov):
    assert l2rov.added_mass == (-13.2, -14.8, -38.7, -0.25, -0.41, -0.39)
    assert l2rov.quadratic_damping == (0.0,) * 6
    assert l2rov.cg_m == (0.0, 0.0, 0.0) and l2rov.cb_m == (0.0, 0.0, -0.03)
    assert [t.position_m for t in l2rov.thrusters] == [
        (0.30, 0.0, 0.0), (-0.15, -0.22, 0.0), (-0.15, 0.22, 0.0),
        (0.0, -0.20, 0.0), (0.0, 0.20, 0.0), (0.0, 0.0, 0.0)]
    for t in l2rov.thrusters:  # 2.2 kgf both ways, 80 ms first-order lag
        assert (t.max_forward_n, t.max_reverse_n, t.time_constant_s) == (21.6, 21.6, 0.08)
    s = l2rov.sensors
    assert (s.rate_hz, s.depth_noise_m, s.pressure_resolution_pa) == (20.0, 0.002, 20.0)
    assert (s.attitude_noise_deg, s.gyro_noise_dps) == (0.02, 0.1)
    assert l2rov.net_buoyancy_n == 9.0 and l2rov.mass_kg == 28.0


# --- §13: eq 5's full inertia tensor is kept --------------------------------------------------
def test_mass_matrix_keeps_the_off_diagonal_inertia(l2rov):
    M = l2rov.mass_matrix()
    assert np.allclose(np.diag(M), [41.2, 42.8, 66.7, 0.60, 1.10, 1.04])
    assert np.allclose(M[3:, 3:], [[0.60, -0.02, -0.04], [-0.02, 1.10, -0.02],
                                   [-0.04, -0.02, 1.04]])
    assert np.allclose(M[:3, 3:], 0.0) and np.allclose(M[3:, :3], 0.0)  # origin at the CG


# --- §15: only the heave and yaw rows of the law drive the thrusters -------------------------
def test_only_heave_and_yaw_rows_are_applied(l2rov):
    core = StationCore(l2rov)
    depth = 0.5
    sample = SensorSample(t=0.0, pressure_pa=ATMOSPHERE_PA + 9810.0 * depth, depth_m=depth,
                          roll=0.1, pitch=0.0, yaw=0.0, p=0.0, q=0.0, r=0.0)
    core.tick(sample, now=0.0)
    core.arm()
    core.set_modes(auto_depth=True, auto_heading=True)  # holds 0.5 m and 0 rad
    nxt = SensorSample(t=0.05, pressure_pa=sample.pressure_pa, depth_m=depth,
                       roll=0.1, pitch=0.0, yaw=0.0, p=0.0, q=0.0, r=0.0)
    _, tel = core.tick(nxt, now=0.05)
    # on target, rolled 0.1 rad: the heave row is f_b cos(theta) cos(phi) = 9 cos 0.1 = 8.955037;
    # eq 40 would also put g_K = z_b B cos(theta) sin(phi) = 0.849622 N m on roll: it is left out
    assert tel.tau_heave_n == pytest.approx(8.955037, abs=1e-6)
    assert tel.tau_roll_nm == pytest.approx(0.0, abs=1e-12)
    assert tel.tau_pitch_nm == pytest.approx(0.0, abs=1e-12)
    assert tel.tau_yaw_nm == pytest.approx(0.0, abs=1e-12)
