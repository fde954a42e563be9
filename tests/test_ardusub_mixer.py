"""ArduSub's mixer (gcs.link.mavlink.mixer) and the virtual ArduSub's onboard modes and barometers
(gcs.devices.ardusub.modes, .baro) against values worked out by hand from the firmware's behaviour
(docs/mavlink.md, "ArduSub as its firmware behaves").

BlueROV2 geometry used in the hand values: the four horizontals at 45 degrees, 30 N each way, so
one thruster's surge or sway share is 30 cos45 = 21.213 N and its yaw lever is
(0.156 + 0.111) cos45 = 0.188798 m."""

import math
from dataclasses import replace

import numpy as np
import pytest

from gcs.devices.ardusub.baro import ATMOSPHERE_PA, Barometers
from gcs.devices.ardusub.modes import Gains, OnboardModes, VehicleState, pilot_climb_rate_cms, pilot_yaw_rate_cds
from gcs.link.mavlink.mixer import (
    NEUTRAL,
    MotorInputs,
    MotorMap,
    motor_pwm,
    norm_input,
    pwm_to_angle_dz_trim,
    rc_to_inputs,
    throttle01,
    throttle_control_in,
    vectored,
)
from sim.vehicle import load_vehicle

C45 = math.cos(math.radians(45.0))
SHARE = 30.0 * C45  # 21.2132 N
LEVER = (0.156 + 0.111) * C45  # 0.188798 m
NEUTRAL_PWM = (1500, 1500, 1500, 1500, 1500, 1500)


@pytest.fixture(scope="module")
def bluerov2():
    return load_vehicle("bluerov2")


@pytest.fixture(scope="module")
def motor_map(bluerov2):
    return MotorMap(bluerov2)


# --- the mixer -------------------------------------------------------------------------------
def test_forward_alone_drives_the_four_horizontals(motor_map):
    out = vectored(MotorInputs(forward=1.0))
    np.testing.assert_allclose(out, [-1, -1, 1, 1, 0, 0])
    # motors 1 and 2 push against their thrusters' direction: every horizontal thruster goes +1
    np.testing.assert_allclose(motor_map.thruster_commands(out), [1, 1, 1, 1, 0, 0])
    np.testing.assert_allclose(motor_map.applied_wrench(out), [4 * SHARE, 0, 0, 0, 0, 0], atol=1e-9)
    assert 4 * SHARE == pytest.approx(84.85, abs=0.01)


def test_each_axis_alone(motor_map):
    np.testing.assert_allclose(motor_map.applied_wrench(vectored(MotorInputs(lateral=1.0))),
                               [0, 4 * SHARE, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(motor_map.applied_wrench(vectored(MotorInputs(yaw=1.0))),
                               [0, 0, 0, 0, 0, 4 * 30.0 * LEVER], atol=1e-9)
    # throttle up (thr01 1 -> T = +1): motors 5, 6 at -1, both verticals push up (Z is down)
    np.testing.assert_allclose(vectored(MotorInputs(thr01=1.0)), [0, 0, 0, 0, -1, -1])
    np.testing.assert_allclose(motor_map.applied_wrench(vectored(MotorInputs(thr01=1.0))), [0, 0, -60, 0, 0, 0],
                               atol=1e-9)
    # roll right: motor 5 (right side, y = +0.218) pushes down, 6 up: K = 2 * 30 * 0.218
    np.testing.assert_allclose(motor_map.applied_wrench(vectored(MotorInputs(roll=1.0))),
                               [0, 0, 0, 2 * 30 * 0.218, 0, 0], atol=1e-9)
    # no pitch authority on this frame
    np.testing.assert_allclose(vectored(MotorInputs(pitch=1.0)), np.zeros(6))


def test_forward_vertical_coupling_cuts_the_rear_pair(motor_map):
    # thr01 0.9 -> T = 0.8; limit = 1 - 1.0 * 0.8 = 0.2 on motors 3, 4 (forward > 0)
    out = vectored(MotorInputs(forward=0.5, thr01=0.9), {"MOT_FV_CPLNG_K": 1.0})
    np.testing.assert_allclose(out, [-0.5, -0.5, 0.2, 0.2, -0.8, -0.8])
    tau = motor_map.applied_wrench(out)
    assert tau[0] == pytest.approx((0.5 + 0.5 + 0.2 + 0.2) * 30 * C45)  # 29.70 N instead of 42.43
    assert tau[2] == pytest.approx(-48.0)  # vertical never cut
    # K = 0 disables it
    np.testing.assert_allclose(vectored(MotorInputs(forward=0.5, thr01=0.9), {"MOT_FV_CPLNG_K": 0.0}),
                               [-0.5, -0.5, 0.5, 0.5, -0.8, -0.8])
    # forward < 0 cuts motors 1, 2 instead
    np.testing.assert_allclose(vectored(MotorInputs(forward=-0.5, thr01=0.9)), [0.2, 0.2, -0.5, -0.5, -0.8, -0.8])
    # descending counts the same: |T|
    np.testing.assert_allclose(vectored(MotorInputs(forward=0.5, thr01=0.1))[:4], [-0.5, -0.5, 0.2, 0.2])


def test_motors_clip_individually_so_the_wrench_turns(motor_map):
    inputs = MotorInputs(yaw=0.8, forward=0.5)
    out = vectored(inputs)
    # sums 0.3, -1.3, -0.3, 1.3: only the two saturated motors are cut, to -1 and 1
    np.testing.assert_allclose(out, [0.3, -1.0, -0.3, 1.0, 0, 0])
    tau = motor_map.applied_wrench(out)
    assert tau[0] == pytest.approx(SHARE * (-0.3 + 1 - 0.3 + 1))  # 29.70 N
    assert tau[5] == pytest.approx(LEVER * 30 * (0.3 + 1 + 0.3 + 1))  # 14.73 N m
    # unclipped sums would give 42.43 N and 18.12 N m; scaled down together the ratio would stay 2.34
    unclipped_ratio = (SHARE * 2.0) / (LEVER * 30 * 2.6)
    assert tau[0] / tau[5] == pytest.approx(2.0167, abs=1e-3)
    assert abs(tau[0] / tau[5] - unclipped_ratio) > 0.3


def test_motor_direction_flips_one_motor(motor_map):
    out = vectored(MotorInputs(forward=1.0), {"MOT_1_DIRECTION": -1.0})
    np.testing.assert_allclose(out, [1, -1, 1, 1, 0, 0])
    tau = motor_map.applied_wrench(out)
    # thruster 1 now pushes backwards and to the right: surge 2 shares, sway 2 shares, a yaw
    np.testing.assert_allclose(tau[[0, 1, 5]], [2 * SHARE, 2 * SHARE, 2 * 30 * LEVER], atol=1e-9)


def test_pwm_truncates_toward_zero():
    np.testing.assert_array_equal(motor_pwm([-0.0001, 0.0001, 1.0, -1.0, 0.5, -0.25]),
                                  [1499, 1500, 1900, 1100, 1700, 1400])
    np.testing.assert_array_equal(motor_pwm([0.5, -0.5, 0, 0, 0, 0], {"MOT_PWM_MIN": 1000, "MOT_PWM_MAX": 2000}),
                                  [1750, 1250, 1500, 1500, 1500, 1500])
    np.testing.assert_array_equal(motor_pwm([1, -1, 1, -1, 1, -1], spinning=False), [1500] * 6)


# --- RC -> inputs ----------------------------------------------------------------------------
def test_norm_input_and_throttle():
    assert norm_input(1700) == 0.5
    assert norm_input(1300) == -0.5
    assert norm_input(1700, reversed=True) == -0.5
    assert norm_input(2000) == 1.0
    assert norm_input(1050, trim=1100) == 0.0  # a half whose trim sits at its end returns 0
    assert norm_input(1501) == pytest.approx(1 / 400)  # no dead zone
    assert throttle01(1700) == 0.75
    assert throttle01(1100) == 0.0 and throttle01(1500) == 0.5
    assert throttle_control_in(1500) == 480  # get_control_mid with RC3_DZ 30


def test_rc_to_inputs_channel_order():
    # RC1 pitch, RC2 roll, RC3 throttle, RC4 yaw, RC5 forward, RC6 lateral
    got = rc_to_inputs((1300, 1600, 1700, 1700, 1800, 1200))
    assert got == MotorInputs(roll=0.25, pitch=-0.5, yaw=0.5, thr01=0.75, forward=0.75, lateral=-0.75)
    assert rc_to_inputs((1500, 1500, 1600, 1600, 1500, 1500), {"ACRO_YAW_P": 6.75}).yaw == pytest.approx(0.5)
    with pytest.raises(ValueError, match="six"):
        rc_to_inputs((1500,) * 4)


# --- motors -> the simulator's thrusters -----------------------------------------------------
def test_signs_come_from_the_geometry(bluerov2, motor_map):
    np.testing.assert_array_equal(motor_map.signs, [-1, -1, 1, 1, 1, 1])
    # turn thruster T1 round (direction negated): motor 1 now pushes along it, the wrench is unchanged
    th = list(bluerov2.thrusters)
    th[0] = replace(th[0], direction=tuple(-x for x in th[0].direction))
    flipped = MotorMap(bluerov2.with_changes(thrusters=tuple(th)))
    np.testing.assert_array_equal(flipped.signs, [1, -1, 1, 1, 1, 1])
    out = vectored(MotorInputs(forward=1.0))
    np.testing.assert_allclose(flipped.applied_wrench(out), motor_map.applied_wrench(out), atol=1e-9)
    # the commands round-trip through the simulator's own force map
    out = vectored(MotorInputs(yaw=0.3, forward=-0.4, lateral=0.2, thr01=0.3))
    np.testing.assert_allclose(motor_map.commands_for_forces(motor_map.thruster_forces(out)),
                               motor_map.thruster_commands(out))


def test_motor_order_that_does_not_match_raises(bluerov2):
    swapped = bluerov2.with_changes(ardusub=replace(bluerov2.ardusub, motors=("T2", "T1", "T3", "T4", "T5", "T6")))
    with pytest.raises(ValueError, match=r"ArduSub motor 1 \(thruster 'T2'\)"):
        MotorMap(swapped)
    verticals = bluerov2.with_changes(ardusub=replace(bluerov2.ardusub, motors=("T1", "T2", "T3", "T5", "T4", "T6")))
    with pytest.raises(ValueError, match=r"ArduSub motor 4 \(thruster 'T5'\)"):
        MotorMap(verticals)


# --- modes -----------------------------------------------------------------------------------
def test_alt_hold_climb_band():
    for pwm in (1423, 1500, 1577):
        assert pilot_climb_rate_cms(pwm) == 0.0
    assert pilot_climb_rate_cms(1422) < 0.0 < pilot_climb_rate_cms(1578)
    assert pilot_climb_rate_cms(1900) == pytest.approx(100.0)  # PILOT_SPEED_UP
    assert pilot_climb_rate_cms(1100) == pytest.approx(-100.0)  # PILOT_SPEED_DN 0: use UP
    assert pilot_climb_rate_cms(1100, {"PILOT_SPEED_DN": 50.0}) == pytest.approx(-50.0)
    # gain 0.5 full stick 1700: control_in 740 -> 100 (740 - 580)/420
    assert pilot_climb_rate_cms(1700) == pytest.approx(100.0 * 160 / 420)


def test_yaw_rate_from_the_stick():
    # gain 0.5: dead zone 20 us; 4500 (1700 - 1520)/380 = 2131 cd, x 3.375
    assert pilot_yaw_rate_cds(1700, 0.5) == pytest.approx(2131 * 3.375)
    assert pilot_yaw_rate_cds(1700, 0.5) / 100 == pytest.approx(71.92, abs=0.01)
    assert pwm_to_angle_dz_trim(1300, 20) == -2131  # truncated toward zero, not floored to -2132
    assert pilot_yaw_rate_cds(1520, 0.5) == 0.0 and pilot_yaw_rate_cds(1521, 0.5) == pytest.approx(11 * 3.375)
    assert pilot_yaw_rate_cds(1700, 1.0) == pytest.approx(2000 * 3.375)  # dead zone 40
    assert pilot_yaw_rate_cds(1900, 0.5) == pytest.approx(4500 * 3.375)  # 151.9 deg/s


def _state(yaw=0.0, depth=1.0, r=0.0, w=0.0):
    return VehicleState(depth_m=depth, heave_mps=w, yaw=yaw, yaw_rate=r)


def test_heading_held_250_ms_after_the_stick_centres():
    m = OnboardModes(gains=Gains(yaw_rate_i=0.0))
    stick = (1500, 1500, 1500, 1700, 1500, 1500)
    y = m.step("STABILIZE", stick, 0.5, _state(yaw=0.3), 0.01, 0.0).yaw
    assert y == pytest.approx(0.5 * math.radians(71.92125))  # rate P on the pilot's rate, r = 0
    m.step("STABILIZE", stick, 0.5, _state(yaw=0.4), 0.01, 0.1)  # the last off-centre stick: t = 0.1
    assert m.last_pilot_heading == 0.4
    m.step("STABILIZE", NEUTRAL_PWM, 0.5, _state(yaw=0.5), 0.01, 0.2)
    assert not m.holding_heading and m.last_pilot_heading == 0.5  # coasting: heading still recorded
    m.step("STABILIZE", NEUTRAL_PWM, 0.5, _state(yaw=0.6), 0.01, 0.34)
    assert not m.holding_heading and m.last_pilot_heading == 0.6
    y = m.step("STABILIZE", NEUTRAL_PWM, 0.5, _state(yaw=0.7), 0.01, 0.36).yaw
    assert m.holding_heading and m.last_pilot_heading == 0.6  # 260 ms after: held
    assert y == pytest.approx(0.5 * 4.5 * (0.6 - 0.7))  # pushed back to the held heading
    y = m.step("ALT_HOLD", NEUTRAL_PWM, 0.5, _state(yaw=0.55), 0.01, 0.5).yaw
    assert m.last_pilot_heading == 0.55  # a mode change takes the present heading
    y = m.step("ALT_HOLD", NEUTRAL_PWM, 0.5, _state(yaw=0.5), 0.01, 0.51).yaw
    assert m.holding_heading and y == pytest.approx(0.5 * 4.5 * 0.05)


def test_manual_is_pass_through_and_disarmed_is_neutral():
    m = OnboardModes()
    pwm = (1300, 1600, 1700, 1700, 1800, 1200)
    assert m.step("MANUAL", pwm, 0.5, _state(), 0.01, 0.0) == rc_to_inputs(pwm)
    assert m.step(19, pwm, 0.5, _state(), 0.01, 0.01) == rc_to_inputs(pwm)
    assert m.step("ALT_HOLD", pwm, 0.5, _state(), 0.01, 0.02, armed=False) == NEUTRAL
    with pytest.raises(ValueError, match="GUIDED"):
        m.step("GUIDED", pwm, 0.5, _state(), 0.01, 0.03)


def test_alt_hold_keeps_the_target_below_the_surface():
    m = OnboardModes()  # 4.1: SURFACE_DEPTH - 5 cm = 0.15 m
    m.step("ALT_HOLD", NEUTRAL_PWM, 0.5, _state(depth=0.05), 0.01, 0.0)
    assert m.at_surface and m.target_depth_m == pytest.approx(0.15)
    m = OnboardModes(firmware="4.5.0")
    m.step("ALT_HOLD", NEUTRAL_PWM, 0.5, _state(depth=0.05), 0.01, 0.0)
    assert m.target_depth_m == pytest.approx(0.10)
    m = OnboardModes()
    m.step("ALT_HOLD", NEUTRAL_PWM, 0.5, _state(depth=1.0), 0.01, 0.0)
    assert not m.at_surface and m.target_depth_m == pytest.approx(1.0)


def test_surface_climbs_then_asks_for_alt_hold():
    m = OnboardModes()
    out = m.step("SURFACE", NEUTRAL_PWM, 0.5, _state(depth=2.0), 0.01, 0.0)
    assert out.thr01 > 0.5 and m.switch_to is None
    assert m.target_climb_cms == pytest.approx(1.0)  # 100 cm/s, reached at PILOT_ACCEL_Z 100 cm/s^2
    m.step("SURFACE", NEUTRAL_PWM, 0.5, _state(depth=0.05), 0.01, 0.01)
    assert m.switch_to == "ALT_HOLD" and m.mode == "ALT_HOLD"


def test_closed_loop_rate_and_depth_in_the_simulator(bluerov2, motor_map):
    from sim.simulator import Simulator

    sim = Simulator(bluerov2, noise=False, initial_depth_m=1.0, floor_depth_m=None)
    m = OnboardModes()
    dt, t = 0.01, 0.0

    def run(pwm, seconds):
        nonlocal t
        for _ in range(int(round(seconds / dt))):
            s = sim.sense()
            st = VehicleState(s.depth_m, float(sim.nu[2]), s.yaw, s.r, s.roll, s.p, s.pitch, s.q)
            sim.step(motor_map.thruster_commands(vectored(m.step("ALT_HOLD", pwm, 0.5, st, dt, t))), dt)
            t += dt
        return sim.sense()

    run(NEUTRAL_PWM, 1.0)
    s = run((1500, 1500, 1500, 1700, 1500, 1500), 2.0)
    assert math.degrees(s.r) == pytest.approx(71.92, rel=0.03)  # a yaw RATE
    s = run(NEUTRAL_PWM, 0.3)
    held = s.yaw
    s = run(NEUTRAL_PWM, 2.0)
    assert abs(s.yaw - held) < math.radians(1.0) and abs(s.depth_m - 1.0) < 0.03  # heading and depth held
    d0 = run((1500, 1500, 1700, 1500, 1500, 1500), 2.0).depth_m
    d1 = run((1500, 1500, 1700, 1500, 1500, 1500), 1.0).depth_m
    assert (d0 - d1) / 1.0 == pytest.approx(100 * 160 / 420 / 100, rel=0.1)  # z is a climb rate: 0.38 m/s


# --- barometers ------------------------------------------------------------------------------
def test_water_instance_chooses_the_message():
    deep = ATMOSPHERE_PA + 19_600.0  # 2 m at 9800 Pa/m
    for water, other in ((1, 0), (0, 1)):
        b = Barometers(water, drift_pa_per_sqrt_s=0.0)
        b.update(0.0, ATMOSPHERE_PA, 15.0)
        b.update(0.1, deep, 15.0)
        assert b.message_fields(water) == (pytest.approx(deep / 100), 1500)
        assert b.message_fields(other) == (pytest.approx(1013.25), 2500)
        assert b.autopilot_depth_m() == pytest.approx(2.0)
        assert b.water_message == ("SCALED_PRESSURE2" if water == 1 else "SCALED_PRESSURE")
    with pytest.raises(ValueError, match="SCALED_PRESSURE3 is not sent"):
        b.message_fields(2)
    b = Barometers(2, drift_pa_per_sqrt_s=0.0)
    assert b.count == 3 and b.kinds == ("air", "air", "water") and b.water_message == "SCALED_PRESSURE3"


def test_depth_published_at_10_hz_as_the_samples_average():
    b = Barometers(1, drift_pa_per_sqrt_s=0.0)
    b.update(0.0, ATMOSPHERE_PA, 15.0)
    assert not b.update(0.05, ATMOSPHERE_PA + 9_800.0, 15.0)
    assert b.autopilot_depth_m() == 0.0 and b.message_fields(1)[0] == pytest.approx(1013.25)
    assert b.update(0.1, ATMOSPHERE_PA + 29_400.0, 15.5)
    assert b.autopilot_depth_m() == pytest.approx(2.0)  # the mean of 1 m and 3 m
    assert b.message_fields(1)[1] == 1525
    b2 = Barometers(1, drift_pa_per_sqrt_s=0.0, spec_grav=1.024)
    b2.update(0.0, ATMOSPHERE_PA, 15.0)
    b2.update(0.1, ATMOSPHERE_PA + 9_800.0, 15.0)
    assert b2.autopilot_depth_m() == pytest.approx(1.0 / 1.024)


def test_reference_ratchets_when_reading_above_the_surface():
    b = Barometers(1, drift_pa_per_sqrt_s=0.0)
    b.update(0.0, ATMOSPHERE_PA + 980.0, 15.0)  # booted 0.1 m deep: that reads 0
    assert b.autopilot_depth_m() == 0.0
    b.update(0.1, ATMOSPHERE_PA, 15.0)  # lifted out: above the reference
    assert b.autopilot_depth_m() == pytest.approx(-0.1) and b.calibrations == 1
    b.update(0.2, ATMOSPHERE_PA, 15.0)
    assert b.autopilot_depth_m() == pytest.approx(0.0)  # re-zeroed at the surface
    b.update(0.3, ATMOSPHERE_PA + 9_800.0, 15.0)
    assert b.autopilot_depth_m() == pytest.approx(1.0)  # without the ratchet: 0.9
    b.update(0.4, ATMOSPHERE_PA + 4_900.0, 15.0)
    assert b.calibrations == 1  # going shallower underwater does not recalibrate


def test_air_barometer_drifts_a_little():
    b = Barometers(1, seed=3)
    readings = []
    for k in range(601):
        b.update(k * 0.1, ATMOSPHERE_PA + 9_800.0, 15.0)
        readings.append(b.message_fields(0)[0] * 100.0)
    assert max(abs(p - ATMOSPHERE_PA) for p in readings) < 100.0
    assert np.ptp(readings) > 0.0
    assert b.autopilot_depth_m() == 0.0  # booted there: the water sensor's reference is that pressure
