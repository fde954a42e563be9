"""The virtual ArduSub's pilot-input path, as ArduSub's firmware does it.

Values are worked out by hand from the firmware's formulas (docs/mavlink.md, section 10):
``rpyScale = 0.4 gain``, ``throttleScale = 0.8 gain JS_THR_GAIN``, ``throttleBase =
(int16)(1500 - 500 throttleScale)``; each output is the float expression truncated to an int16,
then clamped to 1100..1900. With the default gain 0.5: rpyScale 0.2, throttleScale 0.4,
throttleBase 1300.
"""

import numpy as np
import pytest

from gcs.devices.ardusub import VirtualArduSub
from gcs.devices.ardusub.joystick import Joystick
from gcs.devices.ardusub.params import default_params
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.conventions import mav
from sim.vehicle import load_vehicle

GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)
# RC outputs: (pitch, roll, throttle, yaw, forward, lateral)
PITCH, ROLL, THROTTLE, YAW, FORWARD, LATERAL = range(6)


def btn(*ids):
    return sum(1 << i for i in ids)


def js(generation="4.1", **params):
    p = default_params(generation, 1, 1)
    p.update(params)
    return Joystick(p, generation)


@pytest.fixture(scope="module")
def rov():
    return load_vehicle("bluerov2")


def decode(data: bytes):
    p = mav.MAVLink(None)
    p.robust_parsing = True
    return [m for m in (p.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]


def texts(data: bytes):
    return [m.text for m in decode(data) if m.get_type() == "STATUSTEXT"]


def manual(x=0, y=0, z=500, r=0, buttons=0, target=1, src=GCS):
    return mav.MAVLink_manual_control_message(target, x, y, z, r, buttons).pack(src)


def heartbeat(src=GCS, kind=mav.MAV_TYPE_GCS):
    return mav.MAVLink_heartbeat_message(kind, 8, 0, 0, 0, 3).pack(src)


def arm_command(src=GCS):
    return mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(src)


# --- init_joystick's gain ------------------------------------------------------------------------


def test_gain_starts_at_js_gain_default_or_the_middle_of_the_ladder():
    assert js().gain == 0.5  # defaults 0.5 / 0.25 / 1.0 / 4
    # outside MIN..MAX: MIN + (STEPS/2 - 1) (MAX - MIN) / (STEPS - 1), STEPS/2 in integers
    assert js(JS_GAIN_DEFAULT=1.5).gain == pytest.approx(0.25 + 1 * 0.75 / 3)
    assert js(JS_GAIN_DEFAULT=0.05, JS_GAIN_STEPS=5).gain == pytest.approx(0.25 + 1 * 0.75 / 4)
    j = js(JS_GAIN_DEFAULT=1.5, JS_GAIN_STEPS=0)  # STEPS < 1 is saved as 1: then the clamped default
    assert j.params["JS_GAIN_STEPS"] == 1 and j.gain == 1.0


# --- transform_manual_control_to_rc_override's scales ---------------------------------------------


def test_the_axes_at_gain_half_and_at_gain_one():
    j = js()
    assert j.transform(1000, 0, 1000, 1000, 0).rc == (1500, 1500, 1700, 1700, 1700, 1500)
    assert j.transform(-1000, -1000, 0, -1000, 0).rc == (1500, 1500, 1300, 1300, 1300, 1300)
    assert j.transform(0, 0, 500, 0, 0).rc == (1500,) * 6
    full = js(JS_GAIN_DEFAULT=1.0)
    assert full.transform(1000, -1000, 1000, 1000, 0).rc == (1500, 1500, 1900, 1900, 1900, 1100)
    assert full.transform(0, 0, 0, 0, 0).rc[THROTTLE] == 1100


def test_js_thr_gain_scales_only_the_throttle_and_the_clamp_holds():
    j = js(JS_THR_GAIN=2.0)  # throttleScale 0.8, throttleBase 1100
    assert j.transform(1000, 0, 1000, 0, 0).rc[THROTTLE] == 1900
    assert j.transform(0, 0, 0, 0, 0).rc[THROTTLE] == 1100
    assert j.transform(0, 0, 600, 0, 0).rc[THROTTLE] == 1580  # 600 * 0.8 + 1100
    assert j.transform(1000, 0, 500, 0, 0).rc[FORWARD] == 1700, "rpyScale is untouched"
    # JS_THR_GAIN 4: scale 1.6, base 700; z = 1000 is 2300 before the clamp
    assert js(JS_THR_GAIN=4.0).transform(0, 0, 1000, 0, 0).rc[THROTTLE] == 1900


def test_outputs_truncate_toward_zero_in_float32():
    j = js()
    rc = j.transform(333, -333, 500, 1, 0).rc
    assert rc[FORWARD] == 1566  # 1500 + 66.6
    assert rc[LATERAL] == 1433  # 1500 - 66.6 = 1433.4
    assert rc[YAW] == 1500  # 1500.2
    rc = j.transform(0, 0, 501, -1, 0).rc
    assert (rc[YAW], rc[THROTTLE]) == (1499, 1500)  # 1499.8; 501 * 0.4 + 1300 = 1500.4


# --- buttons: one shared previous mask, edges and repeats ----------------------------------------


def test_gain_inc_steps_once_per_press_up_the_ladder_and_says_so():
    j = js()
    outs = [j.transform(1000, 0, 500, 0, btn(11)) for _ in range(3)]  # BTN11 = gain_inc, held
    assert [o.texts for o in outs] == [[(6, "#Gain is 75%")], [], []] and j.gain == 0.75
    # the scales are taken before the buttons: the new gain applies from the next message
    assert (outs[0].rc[FORWARD], outs[1].rc[FORWARD]) == (1700, 1800)
    j.transform(0, 0, 500, 0, 0)  # released
    assert j.transform(0, 0, 500, 0, btn(11)).texts == [(6, "#Gain is 100%")] and j.gain == 1.0
    j.transform(0, 0, 500, 0, 0)
    assert j.transform(0, 0, 500, 0, btn(11)).texts == [(6, "#Gain is 100%")] and j.gain == 1.0  # at the top
    ladder = []
    for _ in range(4):  # BTN12 = gain_dec
        j.transform(0, 0, 500, 0, 0)
        ladder.append((j.transform(0, 0, 500, 0, btn(12)).texts[0][1], j.gain))
    assert ladder == [("#Gain is 75%", 0.75), ("#Gain is 50%", 0.5), ("#Gain is 25%", 0.25),
                      ("#Gain is 25%", 0.25)]


def test_a_button_pressed_while_another_is_held_is_its_own_edge():
    j = js()
    j.transform(0, 0, 500, 0, btn(11))  # gain_inc: 0.75
    out = j.transform(0, 0, 500, 0, btn(11, 12))  # 11 still held; 12 (gain_dec) rises
    assert out.texts == [(6, "#Gain is 50%")] and j.gain == 0.5


def test_gain_inc_reclamps_and_saves_the_gain_parameters():
    j = js(JS_GAIN_MIN=0.05, JS_GAIN_MAX=1.5, JS_GAIN_STEPS=20)
    j.transform(0, 0, 500, 0, btn(11))
    assert j.params["JS_GAIN_MIN"] == pytest.approx(0.10) and j.params["JS_GAIN_MAX"] == 1.0
    assert j.params["JS_GAIN_STEPS"] == 10
    assert j.gain == pytest.approx(0.5 + 0.9 / 9)  # step (1.0 - 0.1) / (10 - 1)


def test_gain_toggle_flips_between_half_and_full_ignoring_min_max():
    j = js(BTN15_FUNCTION=41)
    assert j.transform(0, 0, 500, 0, btn(15)).texts == [(6, "#Gain: 50%")] and j.gain == 0.5
    j.transform(0, 0, 500, 0, 0)
    assert j.transform(0, 0, 500, 0, btn(15)).texts == [(6, "#Gain: 100%")] and j.gain == 1.0


def test_trim_buttons_repeat_while_held_under_shift_and_clamp_at_200():
    j = js()
    for _ in range(3):  # BTN5 = shift; BTN12's SFUNCTION = trim_pitch_inc (+10 per message)
        out = j.transform(0, 0, 500, 0, btn(5, 12))
    assert out.rc[PITCH] == 1530 and out.texts == [] and j.gain == 0.5, "shifted: not gain_dec"
    for _ in range(2):  # BTN14's SFUNCTION = trim_roll_inc
        out = j.transform(0, 0, 500, 0, btn(5, 14))
    assert out.rc[ROLL] == 1520
    for _ in range(30):
        out = j.transform(0, 0, 500, 0, btn(5, 12))
    assert out.rc[PITCH] == 1700


def test_mount_buttons_are_rates_only_while_held():
    j = js()
    j.transform(0, 0, 500, 0, btn(10))  # BTN10 = mount_tilt_up
    assert j.cam_tilt == 1900
    j.transform(0, 0, 500, 0, btn(10))
    assert j.cam_tilt == 1900, "repeats while held"
    j.transform(0, 0, 500, 0, 0)
    assert j.cam_tilt == 1500


def test_arm_disarm_and_mode_buttons_are_actions_that_repeat_while_held():
    j = js()
    assert j.transform(0, 0, 500, 0, btn(6)).actions == [("arm",)]  # BTN6 = arm
    assert j.transform(0, 0, 500, 0, btn(6)).actions == [("arm",)]
    assert j.transform(0, 0, 500, 0, btn(4)).actions == [("disarm",)]  # BTN4 = disarm
    assert j.transform(0, 0, 500, 0, btn(2)).actions == [("mode", 2)]  # BTN2 = depth hold (ALT_HOLD)
    assert j.transform(0, 0, 500, 0, btn(1)).actions == [("mode", 19)]  # BTN1 = manual
    assert j.transform(0, 0, 500, 0, btn(3)).actions == [("mode", 0)]  # BTN3 = stabilize


def test_lights_step_per_press_on_the_generations_scales():
    old = js("4.1")  # RC9 1100..1900 in (1900 - 1100) / 8 = 100 steps
    old.transform(0, 0, 500, 0, btn(14))  # BTN14 = lights1_brighter
    old.transform(0, 0, 500, 0, btn(14))  # held: once
    assert old.lights1 == 1200 and old.lights_fraction(1) == pytest.approx(0.125)
    new = js("4.7")  # 0..1000 in 1000 / 8 = 125 steps
    new.transform(0, 0, 500, 0, btn(14))
    assert new.lights1 == 125 and new.lights_fraction(1) == pytest.approx(0.125)
    new.transform(0, 0, 500, 0, btn(13))  # BTN13 = lights1_dimmer
    assert new.lights1 == 0


# --- input hold ------------------------------------------------------------------------------------


def test_input_hold_uses_the_previous_messages_sticks_and_holds_until_they_are_near_neutral():
    j = js("4.7")
    j.transform(600, -300, 900, 0, 0, armed=True)
    out = j.transform(700, 0, 500, 0, btn(8), armed=True)  # BTN8 = input_hold_set
    assert out.texts == [(6, "#Input Hold Set")] and j.input_hold_engaged
    # the held values: x 600, y -300, z 900 (zTrim 400); the live sticks ignored
    held = (1620, 1440, 1660)  # 600*0.2+1500, -300*0.2+1500, (400+500)*0.4+1300
    assert (out.rc[FORWARD], out.rc[LATERAL], out.rc[THROTTLE]) == held
    out = j.transform(40, -30, 540, 0, 0, armed=True)  # within 50 of neutral: still held this message
    assert (out.rc[FORWARD], out.rc[LATERAL], out.rc[THROTTLE]) == held
    out = j.transform(40, -30, 540, 0, 0, armed=True)  # released: the sticks add to the held trims
    assert (out.rc[FORWARD], out.rc[LATERAL], out.rc[THROTTLE]) == (1628, 1434, 1676)


def test_input_hold_on_4_1_waits_for_exact_neutral_and_needs_the_vehicle_armed():
    j = js("4.1")
    j.transform(600, 0, 500, 0, 0)
    assert j.transform(0, 0, 500, 0, btn(8), armed=False).texts == [] and not j.input_hold_engaged
    j.transform(0, 0, 500, 0, 0)
    j.transform(600, 0, 500, 0, 0, armed=True)
    assert j.transform(600, 0, 500, 0, btn(8), armed=True).rc[FORWARD] == 1620  # set, sticks still out
    assert j.transform(40, 0, 500, 0, 0, armed=True).rc[FORWARD] == 1620, "4.1: 40 is not neutral"
    j.transform(0, 0, 500, 0, 0, armed=True)  # exactly neutral: released after this message
    assert j.transform(100, 0, 500, 0, 0, armed=True).rc[FORWARD] == 1640  # (100 + 600) * 0.2
    j.transform(0, 0, 500, 0, 0, armed=True)
    out = j.transform(0, 0, 500, 0, btn(8), armed=True)  # set again after neutral sticks: disabled
    assert out.texts == [(6, "#Input Hold Disabled")] and not j.input_hold_engaged and j.x_trim == 0
    j.transform(0, 0, 500, 0, 0, armed=True)
    assert j.transform(0, 0, 500, 0, btn(8), armed=True).texts == []  # was not engaged: no text


def test_input_hold_disabled_text_and_clear_on_disarm():
    j = js()
    j.transform(600, 0, 500, 0, 0, armed=True)
    j.transform(0, 0, 500, 0, btn(8), armed=True)
    j.transform(0, 0, 500, 0, 0, armed=True)
    assert j.transform(0, 0, 500, 0, btn(8), armed=True).texts == [(6, "#Input Hold Disabled")]
    j.transform(600, 0, 500, 0, 0, armed=True)
    j.transform(0, 0, 500, 0, btn(8), armed=True)
    j.clear_input_hold()
    assert not j.input_hold_engaged and (j.x_trim, j.y_trim, j.z_trim) == (0, 0, 0)


# --- roll/pitch mode and neutral controls -----------------------------------------------------------


def test_roll_pitch_toggle_moves_the_sticks_to_pitch_roll_and_neutralises_forward_lateral():
    j = js("4.7", BTN15_FUNCTION=49)
    out = j.transform(500, -250, 500, 0, btn(15))
    assert out.texts == [(6, "#Attitude Control")] and j.roll_pitch_flag == 1
    # pitchTrim = (int16)(-500 * 0.2) = -100, rollTrim = (int16)(-250 * 0.2) = -50
    assert out.rc == (1400, 1450, 1500, 1500, 1500, 1500)
    j.transform(500, -250, 500, 0, 0)
    out = j.transform(500, -250, 500, 0, btn(15))
    assert out.texts == [(6, "#Movement Control")] and j.roll_pitch_flag == 0
    assert out.rc == (1400, 1450, 1500, 1500, 1600, 1450), "the trims persist; the sticks move again"
    old = js("4.1", BTN15_FUNCTION=49)
    assert old.transform(0, 0, 500, 0, btn(15)).texts == [] and old.roll_pitch_flag == 1  # 4.1: silent


def test_set_neutral_controls_per_generation_clears_roll_and_pitch_trims():
    old = js("4.1")
    old.transform(0, 0, 500, 0, btn(5, 12))
    assert old.pitch_trim == 10
    assert old.set_neutral_controls() == (1500,) * 6 and old.pitch_trim == 0
    new = js("4.7")
    # each channel's radio_trim: RC3_TRIM is 1500 on this generation's defaults table (neutral throttle)
    assert new.set_neutral_controls() == (1500, 1500, 1500, 1500, 1500, 1500)


# --- the vehicle: who is obeyed --------------------------------------------------------------------


def test_manual_control_from_another_sysid_or_to_target_zero_is_ignored(rov):
    sub = VirtualArduSub(rov)
    sub.receive(manual(x=1000, src=mav.MAVLink(None, srcSystem=254, srcComponent=190)))
    sub.receive(manual(x=1000, target=0))
    assert np.all(sub.inputs == 0.0) and sub.received.manual == []
    sub.receive(manual(x=1000))
    assert sub.inputs[0] == pytest.approx(0.5) and sub.rc[FORWARD] == 1700  # gain 0.5
    other = VirtualArduSub(rov, gcs_sysid=254)
    other.receive(manual(x=1000, src=mav.MAVLink(None, srcSystem=254, srcComponent=190)))
    assert other.rc[FORWARD] == 1700 and other.params["SYSID_MYGCS"] == 254


def test_manual_control_counts_as_a_gcs_heartbeat(rov):
    sub = VirtualArduSub(rov)
    sub.receive(arm_command())
    sub.receive(heartbeat())
    out = b""
    for k in range(1, 101):  # 10 s of MANUAL_CONTROL only, no HEARTBEAT
        out += sub.advance(0.1 * k)
        sub.receive(manual())
    assert sub.armed and not sub.gcs_failsafe
    assert "Lost GCS heartbeat" not in texts(out)


def test_a_heartbeat_from_the_gcs_sysid_of_any_type_keeps_the_gcs_failsafe_away(rov):
    sub = VirtualArduSub(rov)
    sub.params["FS_PILOT_INPUT"] = 0.0
    sub.receive(arm_command())
    for k in range(1, 9):
        sub.advance(1.0 * k)
        sub.receive(heartbeat(mav.MAVLink(None, srcSystem=255, srcComponent=1), kind=mav.MAV_TYPE_ONBOARD_CONTROLLER))
    assert sub.armed and not sub.gcs_failsafe
    sub.advance(12.0)  # then nothing: FS_GCS_ENABLE 2 disarms after 2.5 s
    assert not sub.armed and sub.gcs_failsafe


def test_rc_channels_override_from_the_gcs_is_pilot_input(rov):
    sub = VirtualArduSub(rov)
    sub.receive(arm_command())
    out = b""
    for k in range(1, 7):
        out += sub.advance(1.0 * k)
        sub.receive(heartbeat())
        sub.receive(mav.MAVLink_rc_channels_override_message(
            1, 1, 65535, 65535, 1600, 65535, 1700, 65535, 65535, 65535).pack(GCS))
    assert sub.armed and "Lost manual control" not in texts(out)
    assert sub.rc[THROTTLE] == 1600 and sub.rc[FORWARD] == 1700 and sub.inputs[0] == pytest.approx(0.5)


def test_mav_options_bit_0_on_4_7_accepts_only_the_gcs(rov):
    stranger = mav.MAVLink(None, srcSystem=200, srcComponent=190)
    sub = VirtualArduSub(rov, firmware="4.7")
    sub.params["MAV_OPTIONS"] = 1.0
    assert sub.receive(arm_command(stranger)) == b"" and not sub.armed
    assert decode(sub.receive(arm_command()))[0].result == mav.MAV_RESULT_ACCEPTED
    open_ = VirtualArduSub(rov, firmware="4.7")  # bit clear: everything accepted
    assert decode(open_.receive(arm_command(stranger)))[0].result == mav.MAV_RESULT_ACCEPTED


def test_gcs_sysid_hi_makes_a_range_of_gcs_on_4_7(rov):
    sub = VirtualArduSub(rov, firmware="4.7", gcs_sysid=250)
    sub.params["MAV_GCS_SYSID_HI"] = 255.0
    sub.receive(manual(x=1000, src=mav.MAVLink(None, srcSystem=252, srcComponent=190)))
    assert sub.rc[FORWARD] == 1700
    sub.receive(manual(x=-1000, src=mav.MAVLink(None, srcSystem=249, srcComponent=190)))
    assert sub.rc[FORWARD] == 1700, "249 is below the range"


# --- the vehicle: failsafes and arming ---------------------------------------------------------------


def test_pilot_input_failsafe_fires_after_boot_even_disarmed(rov):
    sub = VirtualArduSub(rov)
    assert texts(sub.advance(2.99)) == ["ArduSub V4.1.2 (virtual)", "Frame: VECTORED"]
    out = decode(sub.advance(3.01))
    lost = [(m.severity, m.text) for m in out if m.get_type() == "STATUSTEXT"]
    assert lost == [(mav.MAV_SEVERITY_CRITICAL, "Lost manual control")] and not sub.armed
    assert texts(sub.advance(10.0)) == [], "once per loss"


def test_pilot_input_failsafe_neutralises_and_disarms_at_fs_pilot_timeout(rov):
    sub = VirtualArduSub(rov)
    sub.receive(mav.MAVLink_param_set_message(1, 1, b"FS_PILOT_TIMEOUT", 1.5, 9).pack(GCS))
    sub.receive(arm_command())
    sub.receive(heartbeat())
    sub.receive(manual(x=1000, z=1000))
    sub.advance(1.49)
    assert sub.armed and sub.rc[FORWARD] == 1700
    assert texts(sub.advance(1.51)) == ["Lost manual control", "Disarming motors (failsafe)"]
    assert not sub.armed and sub.rc == (1500,) * 6 and np.all(sub.inputs == 0.0)


def test_an_arm_refusal_is_failed_and_its_prearm_text_follows_the_ack(rov):
    sub = VirtualArduSub(rov, prearm_failure="Leak detected")
    sub.advance(0.5)
    stream = sub.receive(arm_command()) + sub.advance(0.51)
    kinds = [(m.get_type(), getattr(m, "result", None), getattr(m, "text", None)) for m in decode(stream)
             if m.get_type() in ("COMMAND_ACK", "STATUSTEXT")]
    assert kinds == [("COMMAND_ACK", mav.MAV_RESULT_FAILED, None), ("STATUSTEXT", None, "PreArm: Leak detected")]
    assert not sub.armed and sub.summary()["arm_commands"] == [[0.5, True, mav.MAV_RESULT_FAILED]]


def test_buttons_arm_disarm_and_change_mode_through_the_vehicle(rov):
    sub = VirtualArduSub(rov)
    sub.receive(manual(buttons=btn(6)))  # arm
    assert sub.armed
    sub.receive(manual(buttons=btn(2)))  # depth hold
    assert ardusub.MODES[sub.mode] == "ALT_HOLD"
    sub.receive(manual(x=600))
    sub.receive(manual(buttons=btn(8)))  # input hold set
    assert sub.joystick.input_hold_engaged
    sub.receive(manual(buttons=btn(4)))  # disarm: clears the input hold
    assert not sub.armed and not sub.joystick.input_hold_engaged
    refused = VirtualArduSub(rov, prearm_failure="Leak detected")
    refused.receive(manual(buttons=btn(6)))
    assert not refused.armed and texts(refused.advance(0.01))[-1] == "PreArm: Leak detected"


def test_button_texts_go_out_with_the_next_advance(rov):
    sub = VirtualArduSub(rov)
    sub.advance(0.1)
    assert sub.receive(manual(buttons=btn(11))) == b""
    assert texts(sub.advance(0.11)) == ["#Gain is 75%"]


# --- the vehicle: what it reports --------------------------------------------------------------------


def named(data: bytes):
    return [(m.name, round(m.value, 4)) for m in decode(data) if m.get_type() == "NAMED_VALUE_FLOAT"]


def test_named_value_floats_follow_sys_status_with_the_pilot_gain(rov):
    sub = VirtualArduSub(rov)
    nvf = named(sub.advance(0.5))  # SYS_STATUS at t = 0
    assert nvf == [("CamTilt", 0.5), ("CamPan", 0.5), ("TetherTrn", 0.0), ("Lights1", 0.0), ("Lights2", 0.0),
                   ("PilotGain", 0.5), ("InputHold", 0.0)]
    new = VirtualArduSub(rov, firmware="4.7", js_gain=0.75)
    nvf = dict(named(new.advance(0.5)))
    assert nvf["PilotGain"] == 0.75 and nvf["RollPitch"] == 0.0
    kinds = [m.get_type() for m in decode(new.advance(1.5))]
    # one burst in the EXTENDED_STATUS group, after SYS_STATUS (the group goes out in ap_message order)
    i = kinds.index("SYS_STATUS")
    j = kinds.index("NAMED_VALUE_FLOAT", i)
    assert kinds[j:j + 8] == ["NAMED_VALUE_FLOAT"] * 8


def test_the_mixer_gets_the_rc_pwm_normalised_and_the_applied_wrench_is_recorded(rov):
    sub = VirtualArduSub(rov)
    sub.receive(arm_command())
    sub.receive(heartbeat())
    sub.receive(manual(z=1000))  # full up at gain 0.5: throttle 1700, norm 0.5
    sub.advance(0.05)
    heave_max = sub.axis_max[2]
    assert sub.rc[THROTTLE] == 1700 and sub.inputs[2] == pytest.approx(-0.5)
    assert sub.applied_tau[2] == pytest.approx(-0.5 * heave_max)
    s = sub.summary()
    assert s["peak_heave_n"] == pytest.approx(0.5 * heave_max, abs=1e-3)
    assert (s["pilot_gain"], s["input_hold"], s["roll_pitch"], s["rc_pwm"]) == (
        0.5, False, 0, [1500, 1500, 1700, 1500, 1500, 1500])


# --- parameters and firmware generations ----------------------------------------------------------


def test_parameter_tables_of_both_generations(rov):
    old, new = default_params("4.1", 1, 1), default_params("4.7", 1, 1)
    assert len(old) >= 400 and len(new) >= 400
    assert old["SYSID_MYGCS"] == 255 and old["SYSID_THISMAV"] == 1 and "MAV_GCS_SYSID" not in old
    assert "FS_GCS_TIMEOUT" not in old, "4.1: a fixed 2.5 s"
    assert (new["MAV_SYSID"], new["MAV_GCS_SYSID"], new["MAV_GCS_SYSID_HI"], new["MAV_OPTIONS"]) == (1, 255, 0, 0)
    assert "SYSID_MYGCS" not in new and new["FS_GCS_TIMEOUT"] == 5.0
    for p in (old, new):
        assert (p["FS_GCS_ENABLE"], p["FS_PILOT_INPUT"], p["FS_PILOT_TIMEOUT"]) == (2, 2, 3.0)
        assert (p["JS_GAIN_DEFAULT"], p["JS_GAIN_MIN"], p["JS_GAIN_MAX"], p["JS_GAIN_STEPS"]) == (0.5, 0.25, 1.0, 4)
        assert (p["RC1_TRIM"], p["MOT_PWM_MIN"], p["MOT_PWM_MAX"]) == (1500, 1100, 1900)
        assert (p["SURFACE_DEPTH"], p["PILOT_SPEED_UP"], p["MOT_FV_CPLNG_K"]) == (-10.0, 100, 1.0)
        assert [(p[f"BTN{i}_FUNCTION"], p[f"BTN{i}_SFUNCTION"]) for i in (1, 4, 8, 9, 11, 14)] == [
            (5, 0), (4, 0), (48, 0), (23, 27), (42, 47), (32, 44)]
    assert (old["RC3_TRIM"], new["RC3_TRIM"]) == (1100, 1500)
    assert "BTN31_FUNCTION" in new and "BTN16_FUNCTION" not in old
    assert (new["RC7_OPTION"], new["RC8_OPTION"], old["RC7_OPTION"]) == (214, 213, 0)
    sub = VirtualArduSub(rov, firmware="4.7")
    sub.receive(mav.MAVLink_param_request_list_message(1, 1).pack(GCS))
    msgs = [m for m in decode(sub.advance(len(new) / 50.0 + 0.2)) if m.get_type() == "PARAM_VALUE"]
    assert len(msgs) == msgs[0].param_count == len(new) and msgs[0].param_id == "FORMAT_VERSION"


def test_firmware_versions_and_the_device_flags(rov):
    from gcs.cli import _build_parser

    new = VirtualArduSub(rov, firmware="4.7")
    assert texts(new.advance(0.001))[0] == "ArduSub V4.7.0-dev (virtual)"
    (_, v) = decode(new.receive(mav.MAVLink_command_long_message(
        1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0).pack(GCS)))
    assert v.flight_sw_version == (4 << 24) | (7 << 16) | (0 << 8) | 0  # type dev
    with pytest.raises(ValueError):
        VirtualArduSub(rov, firmware="4.5")
    args = _build_parser().parse_args(["device", "--mavlink", "udpin:127.0.0.1:0", "--firmware", "4.7",
                                       "--gcs-sysid", "200", "--js-gain", "1.0"])
    assert (args.firmware, args.gcs_sysid, args.js_gain) == ("4.7", 200, 1.0)
    defaults = _build_parser().parse_args(["device", "--mavlink", "udpin:127.0.0.1:0"])
    assert (defaults.firmware, defaults.gcs_sysid, defaults.js_gain) == ("4.1", None, None)
