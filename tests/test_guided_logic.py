"""The guided Case 2 assistant's pure parts: reading an oscillation, proposing the next step."""

import math

import numpy as np
import pytest

from gcs.control.gains import PAPER_CASE2
from gcs.tuning.guided import (
    B_D_OFF,
    GuidedConfig,
    Oscillation,
    Step,
    detect_oscillation,
    propose,
    with_value,
)
from sim.errors import RangeError

T = np.arange(0.0, 15.0, 0.05)  # 20 Hz for 15 s, as an experiment sees it


def test_a_sustained_sine_gives_its_amplitude_and_period():
    e = 0.03 * np.sin(2 * math.pi * T / 2.0 + 0.3)
    o = detect_oscillation(T, e, threshold=0.01)
    assert o.amplitude == pytest.approx(0.03, rel=0.02)
    assert o.period_s == pytest.approx(2.0, rel=0.02)
    assert o.sustained and not o.died_down
    assert o.decay_per_cycle == pytest.approx(1.0, abs=0.01)
    assert o.half_cycles >= 13  # 15 s of a 2 s period, from the first zero crossing


def test_a_decaying_sine_gives_its_decay_ratio_per_cycle():
    # e = A exp(-s t) sin(w t): one period later the amplitude is exp(-s T) times smaller
    s, period = 0.2, 2.0
    e = 0.05 * np.exp(-s * T) * np.sin(2 * math.pi * T / period)
    o = detect_oscillation(T, e, threshold=0.001)
    assert o.decay_per_cycle == pytest.approx(math.exp(-s * period), rel=0.03)  # 0.670
    assert not o.sustained  # 0.67 < 0.9
    assert o.period_s == pytest.approx(period, rel=0.02)


def test_noise_below_the_threshold_is_no_oscillation():
    rng = np.random.default_rng(1)
    e = 0.002 * rng.standard_normal(T.size)
    o = detect_oscillation(T, e, threshold=0.01)
    assert (o.half_cycles, o.sustained, o.died_down, o.amplitude) == (0, False, True, 0.0)


def test_one_overshoot_has_died_down():
    # a step response with one overshoot of 2 cm then settled: e from -0.1 through +0.02 to 0
    e = np.where(T < 1.0, -0.1 * (1 - T), 0.02 * np.sin(math.pi * (T - 1.0)) * (T < 2.0))
    o = detect_oscillation(T, e, threshold=0.01)
    assert o.died_down and not o.sustained
    assert o.half_cycles <= 2


CFG = GuidedConfig.defaults("depth", 0.5)


def step(index, phase, field, value, osc, safe=True, gains=None):
    return Step(index, phase, field, value, gains or PAPER_CASE2.depth, 0.6, osc, 0.0,
                "ok" if safe else "unsafe: test", 0.0, 15.0)


CALM = Oscillation(0.0, None, 0, None, False, True, 0.01)
RINGING = Oscillation(0.05, 2.0, 10, 0.97, True, False, 0.01)
DAMPED = Oscillation(0.02, 1.8, 2, 0.4, False, True, 0.01)


def test_defaults_follow_table_4():
    assert (CFG.d_p, CFG.d_d, CFG.b_p_start, CFG.b_p_max) == (0.05, 0.25, 5.0, 100.0)
    yaw = GuidedConfig.defaults("yaw", 0.0)
    assert yaw.d_d / yaw.d_p == pytest.approx(14.32 / 5.72)


def test_b_p_rises_geometrically_with_mu_p_zero_and_no_derivative_action():
    p = propose(CFG, [])
    assert (p.phase, p.field, p.value) == ("raise_b_p", "b_p", 5.0)
    assert (p.gains.mu_p, p.gains.b_d, p.gains.mu_d) == (0.0, B_D_OFF, 0.0)
    p = propose(CFG, [step(1, "raise_b_p", "b_p", 5.0, CALM)])
    assert p.value == 6.5  # 5 x 1.3


def test_a_sustained_oscillation_stops_the_raise_and_b_d_starts_at_a_tenth():
    steps = [step(1, "raise_b_p", "b_p", 5.0, CALM), step(2, "raise_b_p", "b_p", 40.0, RINGING)]
    p = propose(CFG, steps)
    assert (p.phase, p.field, p.value) == ("raise_b_d", "b_d", 4.0)
    assert (p.gains.b_p, p.gains.d_d, p.gains.mu_d) == (40.0, 0.25, 0.0)
    assert "period 2 s" in p.why and "amplitude 0.05" in p.why
    # undoing the step that oscillated is forgetting it: b_p rises again from 5
    assert propose(CFG, steps[:1]).value == 6.5


def test_an_unsafe_step_keeps_the_last_b_p_flown_safely():
    steps = [step(1, "raise_b_p", "b_p", 30.0, CALM), step(2, "raise_b_p", "b_p", 39.0, CALM, safe=False)]
    p = propose(CFG, steps)
    assert p.phase == "raise_b_d" and p.gains.b_p == 30.0


def test_b_d_rises_until_the_oscillation_dies_then_mu_p_is_swept_below_mu_d():
    steps = [step(1, "raise_b_p", "b_p", 40.0, RINGING), step(2, "raise_b_d", "b_d", 4.0, RINGING)]
    assert propose(CFG, steps).value == 6.0  # 4 x 1.5
    steps.append(step(3, "raise_b_d", "b_d", 6.0, DAMPED))
    p = propose(CFG, steps)
    assert (p.phase, p.value, p.gains.mu_d, p.gains.b_d) == ("mu_p", 0.0, 0.2, 6.0)
    seen = []
    for k, mu in enumerate((0.0, 0.05, 0.1, 0.15)):
        p = propose(CFG, steps)
        seen.append(p.value)
        g = p.gains
        steps.append(Step(4 + k, "mu_p", "mu_p", mu, g, 0.6, DAMPED, [0.3, 0.2, 0.1, 0.25][k], "ok", 0.0, 15.0))
    assert seen == [0.0, 0.05, 0.1, 0.15]  # every value below mu_d = 0.2
    done = propose(CFG, steps)
    assert done.phase == "done" and done.gains.mu_p == 0.1  # the lowest step-response ISTSE


def test_the_pilots_value_is_checked_against_the_gain_ranges():
    p = propose(CFG, [])
    assert with_value(p, 7.0).gains.b_p == 7.0
    with pytest.raises(RangeError) as e:
        with_value(p, -1.0)
    assert (e.value.field, e.value.value, e.value.allowed) == ("b_p", -1.0, "[0.001, 10000]")


def test_the_set_point_must_leave_room_for_the_step_below_the_depth_limit():
    GuidedConfig.defaults("depth", 1.7).check(2.0)  # 1.7 + 3 x 0.1 = 2.0
    with pytest.raises(RangeError) as e:
        GuidedConfig.defaults("depth", 1.75).check(2.0)
    assert e.value.field == "setpoint" and e.value.allowed == "[0, 1.7] m"
    with pytest.raises(RangeError) as e:
        GuidedConfig.defaults("depth", 0.5, d_d=0.01).check(100.0)
    assert e.value.field == "d_d"
