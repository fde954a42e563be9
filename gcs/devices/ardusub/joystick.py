"""ArduSub's pilot-input path: one accepted MANUAL_CONTROL -> the six RC PWM values.

Written in our own words from reading ``ArduSub/joystick.cpp`` (docs/mavlink.md, section 10):
``init_joystick``, ``transform_manual_control_to_rc_override``, ``handle_jsbutton_press`` /
``handle_jsbutton_release`` and ``set_neutral_controls``. No firmware
code is reproduced; the arithmetic is modelled as the firmware does it (float32 products,
conversion to int16 truncating toward zero, then a clamp to 1100..1900).

:class:`Joystick` holds the state the firmware keeps in file scope and in ``Sub`` (gain, trims,
the input-hold state, ``roll_pitch_flag``, the one previous-buttons mask shared by all buttons,
``x_last/y_last/z_last``, camera, lights and video values). It does no I/O: what the firmware
does to the rest of the vehicle (arm, disarm, a mode change) and the STATUSTEXTs it sends come
back in :class:`Output` for the vehicle to carry out.

Generations: ``"4.1"`` is the notes' Gen B (16 buttons, overrides RC7..RC11 with camera, lights
and video, exact-neutral input-hold release, no roll/pitch text, lights on the RC9/RC10 PWM
range); ``"4.7"`` is Gen D (32 buttons, ``s``/``t`` added to pitch/roll, +-50 input-hold release,
"#Attitude Control"/"#Movement Control" texts, lights on 0..1000).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

f32 = np.float32

# --- button functions (AP_JSButton's enum, the ones the vehicle acts on) ----------------------
NONE, SHIFT, ARM_TOGGLE, ARM, DISARM = 0, 1, 2, 3, 4
MODE_MANUAL, MODE_STABILIZE, MODE_DEPTH_HOLD, MODE_POSHOLD, MODE_AUTO = 5, 6, 7, 8, 9
MODE_CIRCLE, MODE_GUIDED, MODE_ACRO, MODE_SURFTRAK = 10, 11, 12, 13
MOUNT_CENTER, MOUNT_TILT_UP, MOUNT_TILT_DOWN, CAMERA_TRIGGER, CAMERA_SOURCE_TOGGLE = 21, 22, 23, 24, 25
MOUNT_PAN_RIGHT, MOUNT_PAN_LEFT = 26, 27
LIGHTS1_CYCLE, LIGHTS1_BRIGHTER, LIGHTS1_DIMMER = 31, 32, 33
LIGHTS2_CYCLE, LIGHTS2_BRIGHTER, LIGHTS2_DIMMER = 34, 35, 36
GAIN_TOGGLE, GAIN_INC, GAIN_DEC = 41, 42, 43
TRIM_ROLL_INC, TRIM_ROLL_DEC, TRIM_PITCH_INC, TRIM_PITCH_DEC = 44, 45, 46, 47
INPUT_HOLD_SET, ROLL_PITCH_TOGGLE = 48, 49

#: ArduSub's custom mode number of each mode button (defines.h)
MODE_OF_BUTTON = {MODE_MANUAL: 19, MODE_STABILIZE: 0, MODE_DEPTH_HOLD: 2, MODE_POSHOLD: 16, MODE_AUTO: 3,
                  MODE_CIRCLE: 7, MODE_GUIDED: 4, MODE_ACRO: 1, MODE_SURFTRAK: 21}

PWM_MIN, PWM_MAX, PWM_CENTER = 1100, 1900, 1500
SEV_INFO = 6  # MAV_SEVERITY_INFO


def _to_int16(value) -> int:
    """A float expression stored in an int16: truncation toward zero."""
    return int(value)


def _pwm(value) -> int:
    """``constrain_int16((int16) expr, 1100, 1900)``."""
    return min(max(_to_int16(value), PWM_MIN), PWM_MAX)


def _constrain(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


@dataclass
class Output:
    """What one MANUAL_CONTROL did: the six RC PWM values (pitch, roll, throttle, yaw, forward,
    lateral = RC1..RC6), the actions for the vehicle in order (``("arm",)``, ``("disarm",)``,
    ``("mode", custom_mode)``) and the STATUSTEXTs to send (severity, text)."""

    rc: tuple[int, int, int, int, int, int]
    actions: list[tuple] = field(default_factory=list)
    texts: list[tuple[int, str]] = field(default_factory=list)


class Joystick:
    """The firmware's joystick state and its transform; ``params`` is the vehicle's table (read
    live, and written where the firmware saves a parameter)."""

    def __init__(self, params: dict, generation: str = "4.1"):
        self.params = params
        self.generation = generation
        self.new = generation != "4.1"  # Gen C/D behaviour
        self.n_buttons = 32 if self.new else 16
        self.cam_tilt = self.cam_pan = 1500.0
        self.roll_trim = self.pitch_trim = self.z_trim = self.x_trim = self.y_trim = 0
        self.x_last = self.y_last = 0
        self.z_last = 500  # not set in the firmware before the first message; neutral is harmless
        self.buttons_prev = 0
        self.controls_reset_since_input_hold = True
        self.input_hold_engaged = False
        self.roll_pitch_flag = 0
        if self.new:
            self.lights1 = self.lights2 = 0.0
            self.video_switch = 0.0
        else:
            self.lights1 = float(params.get("RC9_MIN", 1100))
            self.lights2 = float(params.get("RC10_MIN", 1100))
            self.video_switch = 1100.0
        self._video_toggled = False
        self._low_gain = False
        self._lights_increasing = {1: True, 2: True}
        #: the last RC1..RC6 values (pitch, roll, throttle, yaw, forward, lateral)
        self.rc = (1500, 1500, int(params.get("RC3_TRIM", 1100)) if self.new else 1500, 1500, 1500, 1500)
        self.gain = 0.5
        self.init_gain()

    # --- gain -----------------------------------------------------------------------------------
    def _p(self, name: str, default: float) -> float:
        return float(self.params.get(name, default))

    def _save(self, name: str, value) -> None:
        self.params[name] = float(f32(value))

    def init_gain(self) -> None:
        """``init_joystick``'s gain: JS_GAIN_DEFAULT if it lies within MIN..MAX (or one step),
        else the middle of the ladder, then clamped to 0.1..1.0."""
        steps = int(self._p("JS_GAIN_STEPS", 4))
        if steps < 1:
            steps = 1
            self._save("JS_GAIN_STEPS", 1)
        gmin, gmax = f32(self._p("JS_GAIN_MIN", 0.25)), f32(self._p("JS_GAIN_MAX", 1.0))
        default = f32(self._p("JS_GAIN_DEFAULT", 0.5))
        if steps == 1 or (gmin - 0.01 < default < gmax + 0.01):
            gain = _constrain(default, gmin, gmax)
        else:
            gain = f32(gmin + f32((steps // 2 - 1) * (gmax - gmin)) / f32(steps - 1))
        self.gain = float(f32(_constrain(f32(gain), f32(0.1), f32(1.0))))

    def _gain_step(self, sign: int) -> str:
        gmin = _constrain(f32(self._p("JS_GAIN_MIN", 0.25)), f32(0.10), f32(0.80))
        self._save("JS_GAIN_MIN", gmin)
        gmax = _constrain(f32(self._p("JS_GAIN_MAX", 1.0)), gmin, f32(1.0))
        self._save("JS_GAIN_MAX", gmax)
        steps = int(_constrain(int(self._p("JS_GAIN_STEPS", 4)), 1, 10))
        self._save("JS_GAIN_STEPS", steps)
        if steps == 1:
            gain = _constrain(f32(self._p("JS_GAIN_DEFAULT", 0.5)), gmin, gmax)
        else:
            step = f32((gmax - gmin) / f32(steps - 1))
            gain = _constrain(f32(f32(self.gain) + sign * step), gmin, gmax)
        self.gain = float(f32(gain))
        return f"#Gain is {float(f32(self.gain) * f32(100)):2.0f}%"

    # --- the transform --------------------------------------------------------------------------
    def transform(self, x: int, y: int, z: int, r: int, buttons: int, buttons2: int = 0, s: int = 0,
                  t: int = 0, *, armed: bool = False) -> Output:
        """One accepted MANUAL_CONTROL (ArduSub's axes: x, y, r in -1000..1000, z in 0..1000 with
        500 neutral) -> RC1..RC6. ``armed`` is the vehicle's state as the buttons find it."""
        out = Output(rc=self.rc)
        gain = f32(self.gain)
        rpy_scale = f32(0.4 * float(gain))
        throttle_scale = f32(0.8 * float(gain) * self._p("JS_THR_GAIN", 1.0))
        rpy_center = 1500
        throttle_base = _to_int16(f32(1500) - f32(500) * throttle_scale)  # float maths, as the C does
        self.cam_tilt = self.cam_pan = 1500.0
        mask = (buttons & 0xFFFF) | ((buttons2 & 0xFFFF) << 16) if self.new else buttons & 0xFFFF
        shift = any(mask >> i & 1 and self._function(i, False) == SHIFT for i in range(self.n_buttons))
        state = {"armed": armed}
        for i in range(self.n_buttons):
            now, before = mask >> i & 1, self.buttons_prev >> i & 1
            if now:
                self._press(self._function(i, shift), held=bool(before), out=out, state=state)
            elif before:
                self._release(self._function(i, shift))
        self.buttons_prev = mask
        if self.roll_pitch_flag == 1:
            self.pitch_trim = _to_int16(f32(-x) * rpy_scale)
            self.roll_trim = _to_int16(f32(y) * rpy_scale)
        if not self.controls_reset_since_input_hold:
            z_tot, y_tot, x_tot = self.z_trim + 500, self.y_trim, self.x_trim
            if self.new:
                self.controls_reset_since_input_hold = abs(z - 500) < 50 and abs(y) < 50 and abs(x) < 50
            else:
                self.controls_reset_since_input_hold = z == 500 and y == 0 and x == 0
        else:
            z_tot, y_tot, x_tot = z + self.z_trim, y + self.y_trim, x + self.x_trim
        ss, tt = (s, t) if self.new else (0, 0)
        pitch = _pwm(ss + self.pitch_trim + rpy_center)
        roll = _pwm(tt + self.roll_trim + rpy_center)
        throttle = _pwm(f32(z_tot) * throttle_scale + f32(throttle_base))
        yaw = _pwm(f32(r) * rpy_scale + f32(rpy_center))
        if self.roll_pitch_flag == 0:
            forward = _pwm(f32(x_tot) * rpy_scale + f32(rpy_center))
            lateral = _pwm(f32(y_tot) * rpy_scale + f32(rpy_center))
        else:
            forward = _pwm(f32(self.x_trim) * rpy_scale + f32(rpy_center))
            lateral = _pwm(f32(self.y_trim) * rpy_scale + f32(rpy_center))
        self.rc = out.rc = (pitch, roll, throttle, yaw, forward, lateral)
        self.x_last, self.y_last, self.z_last = x, y, z
        return out

    def _function(self, i: int, shift: bool) -> int:
        return int(self.params.get(f"BTN{i}_{'SFUNCTION' if shift else 'FUNCTION'}", 0))

    def _press(self, fn: int, *, held: bool, out: Output, state: dict) -> None:
        """``handle_jsbutton_press``: "repeat" functions act on every message while held,
        "edge" ones only when ``held`` is false."""
        if fn == ARM_TOGGLE:
            out.actions.append(("disarm",) if state["armed"] else ("arm",))
            state["armed"] = not state["armed"]
        elif fn == ARM:
            out.actions.append(("arm",))
            state["armed"] = True
        elif fn == DISARM:
            out.actions.append(("disarm",))
            state["armed"] = False
        elif fn in MODE_OF_BUTTON:
            if fn != MODE_SURFTRAK or self.new:
                out.actions.append(("mode", MODE_OF_BUTTON[fn]))
        elif fn == MOUNT_CENTER:
            out.actions.append(("mount_center",))
        elif fn == MOUNT_TILT_UP:
            self.cam_tilt = 1900.0
        elif fn == MOUNT_TILT_DOWN:
            self.cam_tilt = 1100.0
        elif fn == MOUNT_PAN_RIGHT:
            self.cam_pan = 1900.0
        elif fn == MOUNT_PAN_LEFT:
            self.cam_pan = 1100.0
        elif fn == CAMERA_SOURCE_TOGGLE:
            if not held:
                self._video_toggled = not self._video_toggled
                if self._video_toggled:
                    self.video_switch = 1000.0 if self.new else 1900.0
                    out.texts.append((SEV_INFO, "Video Toggle: Source 2"))
                else:
                    self.video_switch = 0.0 if self.new else 1100.0
                    out.texts.append((SEV_INFO, "Video Toggle: Source 1"))
        elif fn in (LIGHTS1_CYCLE, LIGHTS1_BRIGHTER, LIGHTS1_DIMMER, LIGHTS2_CYCLE, LIGHTS2_BRIGHTER,
                    LIGHTS2_DIMMER):
            if not held:
                self._lights(fn)
        elif fn == GAIN_TOGGLE:
            if not held:
                self._low_gain = not self._low_gain
                self.gain = 0.5 if self._low_gain else 1.0
                out.texts.append((SEV_INFO, f"#Gain: {float(f32(self.gain) * f32(100)):2.0f}%"))
        elif fn in (GAIN_INC, GAIN_DEC):
            if not held:
                out.texts.append((SEV_INFO, self._gain_step(1 if fn == GAIN_INC else -1)))
        elif fn in (TRIM_ROLL_INC, TRIM_ROLL_DEC):
            self.roll_trim = _constrain(self.roll_trim + (10 if fn == TRIM_ROLL_INC else -10), -200, 200)
        elif fn in (TRIM_PITCH_INC, TRIM_PITCH_DEC):
            self.pitch_trim = _constrain(self.pitch_trim + (10 if fn == TRIM_PITCH_INC else -10), -200, 200)
        elif fn == INPUT_HOLD_SET:
            if state["armed"] and not held:
                self._input_hold_set(out)
        elif fn == ROLL_PITCH_TOGGLE:
            if not held:
                self.roll_pitch_flag = 1 - self.roll_pitch_flag
                if self.new:
                    out.texts.append((SEV_INFO, "#Attitude Control" if self.roll_pitch_flag else "#Movement Control"))
        # relays, servos, custom and script functions: no hardware behind them in the simulation

    def _release(self, fn: int) -> None:
        """``handle_jsbutton_release``: only the momentary relays and servos act, and there are
        none in the simulation."""

    def _lights(self, fn: int) -> None:
        which = 1 if fn in (LIGHTS1_CYCLE, LIGHTS1_BRIGHTER, LIGHTS1_DIMMER) else 2
        steps = max(1, int(self._p("JS_LIGHTS_STEPS", 8)))
        if self.new:
            lo, hi, step = 0.0, 1000.0, float(int(1000 / steps))
        else:
            ch = 9 if which == 1 else 10
            lo, hi = self._p(f"RC{ch}_MIN", 1100), self._p(f"RC{ch}_MAX", 1900)
            step = float(int(hi - lo) // steps)
        value = self.lights1 if which == 1 else self.lights2
        if fn in (LIGHTS1_BRIGHTER, LIGHTS2_BRIGHTER):
            value = _constrain(value + step, lo, hi)
        elif fn in (LIGHTS1_DIMMER, LIGHTS2_DIMMER):
            value = _constrain(value - step, lo, hi)
        else:
            up = self._lights_increasing[which]
            value = _constrain(value + step if up else value - step, lo, hi)
            if value >= hi or value <= lo:
                self._lights_increasing[which] = not up
        if which == 1:
            self.lights1 = value
        else:
            self.lights2 = value

    def _input_hold_set(self, out: Output) -> None:
        was = self.input_hold_engaged
        self.z_trim = self.z_last - 500 if abs(self.z_last - 500) > 50 else 0
        self.x_trim = self.x_last if abs(self.x_last) > 50 else 0
        self.y_trim = self.y_last if abs(self.y_last) > 50 else 0
        self.input_hold_engaged = bool(self.x_trim or self.y_trim or self.z_trim)
        if self.input_hold_engaged:
            out.texts.append((SEV_INFO, "#Input Hold Set"))
        elif was:
            out.texts.append((SEV_INFO, "#Input Hold Disabled"))
        self.controls_reset_since_input_hold = not self.input_hold_engaged

    def clear_input_hold(self) -> None:
        """What ``AP_Arming_Sub::disarm`` calls: the x/y/z trims and the engaged flag only."""
        self.x_trim = self.y_trim = self.z_trim = 0
        self.input_hold_engaged = False

    def set_neutral_controls(self) -> tuple[int, ...]:
        """The pilot-input failsafe's neutral: 1500 on RC1..RC6 as overrides (4.1), each channel's
        RCn_TRIM (RC3_TRIM = 1100) as its input (4.7); the roll and pitch trims cleared."""
        if self.new:
            self.rc = tuple(int(self._p(f"RC{i}_TRIM", 1100 if i == 3 else 1500)) for i in range(1, 7))
        else:
            self.rc = (1500,) * 6
        self.pitch_trim = self.roll_trim = 0
        return self.rc

    # --- what the vehicle reports ---------------------------------------------------------------
    def lights_fraction(self, which: int) -> float:
        """Lights as the NAMED_VALUE_FLOAT reports them (norm/2 + 0.5, so 0..1)."""
        v = self.lights1 if which == 1 else self.lights2
        if self.new:
            return v / 1000.0
        ch = 9 if which == 1 else 10
        lo, hi = self._p(f"RC{ch}_MIN", 1100), self._p(f"RC{ch}_MAX", 1900)
        return (v - lo) / (hi - lo) if hi > lo else 0.0
