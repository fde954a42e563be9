"""How much of the station's wrench an ArduSub vehicle applies: its pilot gain, in force.

ArduSub does not pass MANUAL_CONTROL straight to its mixer. ``transform_manual_control_to_rc_override``
(``ArduSub/joystick.cpp``) scales surge, sway and yaw by 0.4 · gain and heave by
0.8 · gain · JS_THR_GAIN around the neutral 1500 µs, truncates, and clamps to 1100-1900 µs; the
mixer then reads (pwm − 1500) / 400. So with the firmware's default gain (``JS_GAIN_DEFAULT`` 0.5)
a full stick is half the thrust. The gain starts at JS_GAIN_DEFAULT (clamped to JS_GAIN_MIN..MAX)
and moves at run time with the gain buttons of *any* ground station; the vehicle reports it as
NAMED_VALUE_FLOAT ``PilotGain`` (and a "#Gain is NN%" text). Input hold (``InputHold``) and the
roll/pitch mode (``RollPitch``) replace the sticks' x, y, z with held or zero values.

:class:`Authority` follows all of it. The link divides each axis' command by its scale, so the
vehicle applies the fraction of the axis' maximum that the station computed, up to
:meth:`fraction` of it (gain 0.5: half); the station's auto modes need the whole authority on
their axis and are refused, naming the gain and the parameters, while it is less
(:meth:`refusal`). :meth:`full_authority_plan` says what bringing the vehicle to gain 1 writes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: ArduSub's defaults (ArduSub/Parameters.cpp)
JS_DEFAULTS = {"JS_GAIN_DEFAULT": 0.5, "JS_GAIN_MAX": 1.0, "JS_GAIN_MIN": 0.25, "JS_GAIN_STEPS": 4.0,
               "JS_THR_GAIN": 1.0}
WATCHED = tuple(JS_DEFAULTS)
#: the gain buttons' functions (AP_JSButton: gain_inc, gain_dec)
GAIN_INC, GAIN_DEC = 42.0, 43.0
#: the gain at which the station's full command is the vehicle's full thrust
FULL = 1.0


def initial_gain(p: dict[str, float]) -> float:
    """The gain ``init_joystick`` starts with, from the JS_GAIN_* parameters."""
    d = p.get("JS_GAIN_DEFAULT", JS_DEFAULTS["JS_GAIN_DEFAULT"])
    lo, hi = p.get("JS_GAIN_MIN", 0.25), p.get("JS_GAIN_MAX", 1.0)
    steps = max(1, int(p.get("JS_GAIN_STEPS", 4.0)))
    if steps == 1 or lo - 0.01 < d < hi + 0.01:
        g = min(max(d, lo), hi)
    else:
        g = lo + (steps // 2 - 1) * (hi - lo) / (steps - 1)
    return min(max(g, 0.1), 1.0)


class Authority:
    def __init__(self) -> None:
        self.params: dict[str, float] = {}
        self.gain: float | None = None  # None until known (parameters read or PilotGain heard)
        self.gain_source: str | None = None
        self.input_hold = False
        self.roll_pitch = False

    def from_params(self, params: dict[str, float]) -> None:
        self.params = {k: params[k] for k in WATCHED if k in params}
        if self.gain_source != "PilotGain":  # what the vehicle reports beats what it started with
            self.gain, self.gain_source = initial_gain(params), "JS_GAIN_DEFAULT"

    def named_value(self, name: str, value: float) -> bool:
        """One NAMED_VALUE_FLOAT; True when it changed something the station uses."""
        if name == "PilotGain":
            changed = self.gain is None or abs(value - self.gain) > 1e-4
            self.gain, self.gain_source = float(value), "PilotGain"
            return changed
        if name == "InputHold":
            old, self.input_hold = self.input_hold, value > 0.5
            return old != self.input_hold
        if name == "RollPitch":
            old, self.roll_pitch = self.roll_pitch, value > 0.5
            return old != self.roll_pitch
        return False

    @property
    def thr_gain(self) -> float:
        return self.params.get("JS_THR_GAIN", JS_DEFAULTS["JS_THR_GAIN"])

    def scales(self) -> tuple[float, float, float, float]:
        """How far, as a fraction of the axis' thrust, one full unit of MANUAL_CONTROL moves the
        vehicle: (x, y, z, r). Gain unknown: assumed the firmware default until the vehicle says."""
        g = JS_DEFAULTS["JS_GAIN_DEFAULT"] if self.gain is None else self.gain
        return (g, g, g * self.thr_gain, g)

    def fraction(self) -> tuple[float, float, float, float]:
        """The fraction of each axis' maximum the vehicle can apply: its scale, at most 1."""
        sx, sy, sz, sr = self.scales()
        return min(1.0, sx), min(1.0, sy), min(1.0, sz), min(1.0, sr)

    def manual_control(self, n: Sequence[float] | NDArray[np.float64]) -> tuple[int, int, int, int]:
        """(x, y, z, r) for the normalised wrench ``n`` (surge, sway, heave down, yaw in [-1, 1]):
        each divided by its scale, so the vehicle's (pwm − 1500)/400 equals it while it is within
        :meth:`fraction`; beyond, the stick is full and the vehicle clips. The firmware truncates
        (pwm = int(1500 + v · scale · 0.4)), so the value sent is the one whose truncated PWM is
        nearest to the wanted one."""
        sx, sy, sz, sr = self.scales()
        out = []
        for v, s, full in ((n[0], sx, 1000.0), (n[1], sy, 1000.0), (-n[2], sz, 500.0), (n[3], sr, 1000.0)):
            want = 0.0 if s <= 0 else max(-full, min(full, full * v / s))
            out.append(int(round(want)))
        x, y, z, r = out
        return x, y, 500 + z, r

    def refusal(self, axis: str) -> str | None:
        """Why an auto mode on ``axis`` ("depth" or "heading") may not fly now, or None."""
        if self.input_hold:
            return (f"auto-{axis} refused: the vehicle's input hold is on (InputHold = 1; a joystick's "
                    "input_hold_set button): it replaces the station's heave and surge with held values")
        if self.roll_pitch:
            return (f"auto-{axis} refused: the vehicle is in roll/pitch mode (RollPitch = 1; the "
                    "roll_pitch_toggle button): its sticks move the attitude, not the vehicle")
        f = self.fraction()
        have = f[2] if axis == "depth" else f[3]
        if self.gain is None:
            return f"auto-{axis} refused: the vehicle's pilot gain is not known yet (parameters not read)"
        if have < FULL - 1e-3:
            what = (f"pilot gain {self.gain:.2f} × JS_THR_GAIN {self.thr_gain:.2f}" if axis == "depth"
                    else f"pilot gain {self.gain:.2f}")
            return (f"auto-{axis} refused: the vehicle applies {100 * have:.0f} % of the station's {axis} "
                    f"command ({what}; PilotGain from {self.gain_source}); bring the vehicle to full authority "
                    "(POST /api/v1/vehicle/authority: JS_GAIN_MAX = 1, JS_GAIN_DEFAULT = 1 and gain_inc "
                    "presses) or raise the gain on the pilot's joystick")
        return None

    def view(self) -> dict[str, Any]:
        f = self.fraction()
        return {"pilot_gain": self.gain, "gain_source": self.gain_source, "thr_gain": self.thr_gain,
                "input_hold": self.input_hold, "roll_pitch": self.roll_pitch,
                "fraction": {"surge": f[0], "sway": f[1], "heave": f[2], "yaw": f[3]},
                **{k: self.params[k] for k in WATCHED if k in self.params}}


def gain_button(params: dict[str, float], function: float) -> int | None:
    """The joystick button (0-15) whose unshifted function is ``function``, from BTNn_FUNCTION."""
    for i in range(16):
        if math.isclose(params.get(f"BTN{i}_FUNCTION", -1.0), function):
            return i
    return None


def presses_to_full(gain: float, params: dict[str, float]) -> int:
    """gain_inc presses from ``gain`` to JS_GAIN_MAX (the ladder's step is (MAX − MIN)/(STEPS − 1))."""
    lo, hi = params.get("JS_GAIN_MIN", 0.25), params.get("JS_GAIN_MAX", 1.0)
    steps = max(1, int(params.get("JS_GAIN_STEPS", 4.0)))
    if steps == 1 or hi - lo <= 0:
        return 1
    return max(0, math.ceil((hi - gain) / ((hi - lo) / (steps - 1)) - 1e-6))
