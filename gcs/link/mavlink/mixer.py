"""ArduSub's vectored-frame motor mixer and the RC -> motor-input step: what the virtual vehicle
applies and what the station predicts a real one applies (one definition for both).

Firmware behaviour followed (ArduPilot's ArduSub and AP_Motors, read and written down here in
our own words):

- ``AP_Motors6DOF::setup_motors`` for FRAME_CONFIG = 1 (SUB_FRAME_VECTORED): the factor table
  (roll, pitch, yaw, throttle, forward, lateral) of motors 1..6, :data:`VECTORED_FACTORS`.
- ``AP_Motors6DOF::output_armed_stabilizing_vectored``: bidirectional throttle
  (``AP_Motors::get_throttle_bidirectional``), the forward/vertical coupling cut
  ``max(0, 1 - MOT_FV_CPLNG_K |T|)`` on the pair whose forward factor has the sign of the forward
  input, ``MOT_n_DIRECTION`` and each motor clipped to [-1, 1] on its own (no normalisation):
  :func:`vectored`.
- ``AP_Motors6DOF::calc_thrust_to_pwm`` / ``output_to_motors`` (4.1.0 and later):
  ``1500 + t (MOT_PWM_MAX - 1500)`` above zero, ``1500 + t (1500 - MOT_PWM_MIN)`` below, truncated
  toward zero like the float -> int16 conversion; 1500 on every motor when not spinning
  (SHUT_DOWN, GROUND_IDLE): :func:`motor_pwm`.
- ``RC_Channel::norm_input`` (no dead zone) and the MANUAL mode's use of it
  (``ModeManual::run``; 4.1 ``Sub::manual_run``): ``set_roll(RC2)``, ``set_pitch(RC1)``,
  ``set_yaw(RC4 * ACRO_YAW_P / 3.375)``, ``set_throttle((pwm - 1100) / 800)``, ``set_forward(RC5)``,
  ``set_lateral(RC6)``: :func:`norm_input`, :func:`rc_to_inputs`.

Not modelled: spool-up (the throttle ramp after arming, MOT_SPOOL_TIME), the battery current
limit (MOT_BAT_CURR_MAX, off by default), the throttle filter (PILOT_THR_FILT, off by default),
the other frames' mixers.

The link to the simulator (:class:`MotorMap`): ArduSub knows a frame only by its factor table,
the simulator only by each thruster's position and direction. ``[ardusub] motors`` in the vehicle
file says which thruster is motor 1..6; whether the motor's positive output pushes along its
thruster's ``direction`` or against it is derived from the geometry, by comparing the motor's
factor row with the thruster's column of ``Vehicle.thruster_matrix()``; a row whose sign pattern
matches neither way raises ``ValueError`` naming the motor (the file and the frame disagree).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.vehicle import Vehicle, commands_from_forces, forces_from_commands

#: RC defaults (RCn_MIN, RCn_TRIM, RCn_MAX)
RC_MIN, RC_TRIM, RC_MAX = 1100, 1500, 1900
#: ACRO_YAW_P default: cd/s of yaw rate per cd of stick angle; MANUAL divides by it
ACRO_YAW_P_DEFAULT = 3.375

#: columns of the factor table
ROLL, PITCH, YAW, THROTTLE, FORWARD, LATERAL = range(6)
#: SUB_FRAME_VECTORED: (roll, pitch, yaw, throttle, forward, lateral) of motors 1..6
VECTORED_FACTORS = np.array([
    [0.0, 0.0, +1.0, 0.0, -1.0, +1.0],
    [0.0, 0.0, -1.0, 0.0, -1.0, -1.0],
    [0.0, 0.0, -1.0, 0.0, +1.0, +1.0],
    [0.0, 0.0, +1.0, 0.0, +1.0, -1.0],
    [+1.0, 0.0, 0.0, -1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0, -1.0, 0.0, 0.0],
])
#: the forward/vertical coupling's direction of each motor (which pair a forward input cuts)
FV_COUPLING_DIRECTION = np.array([-1.0, -1.0, +1.0, +1.0, 0.0, 0.0])

#: parameter defaults (ArduSub's), used for any name missing from the ``params`` given
MIXER_DEFAULTS: dict[str, float] = {"MOT_FV_CPLNG_K": 1.0, "MOT_PWM_MIN": 1100.0, "MOT_PWM_MAX": 1900.0,
                                    "ACRO_YAW_P": ACRO_YAW_P_DEFAULT,
                                    **{f"MOT_{i}_DIRECTION": 1.0 for i in range(1, 7)},
                                    **{f"RC{i}_REVERSED": 0.0 for i in range(1, 7)}}


class MotorInputs(NamedTuple):
    """What a flight mode hands the mixer: roll, pitch, yaw, forward, lateral in [-1, 1] and the
    throttle ``thr01`` in [0, 1] (0.5 is neutral), as ``set_roll`` ... ``set_throttle`` take them."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    thr01: float = 0.5
    forward: float = 0.0
    lateral: float = 0.0


NEUTRAL = MotorInputs()


def _param(params: Mapping[str, float] | None, name: str) -> float:
    if params is not None and name in params:
        return float(params[name])
    return MIXER_DEFAULTS[name]


def _trunc_div(a: int, b: int) -> int:
    """Integer division truncating toward zero (C's), not Python's floor."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


# --- RC -> normalised inputs -----------------------------------------------------------------
def norm_input(pwm: float, trim: float = RC_TRIM, lo: float = RC_MIN, hi: float = RC_MAX,
               reversed: bool = False) -> float:
    """``RC_Channel::norm_input``: -1..1 around the trim with no dead zone; a half whose trim is
    at (or beyond) its end returns 0."""
    if pwm < trim:
        v = (pwm - trim) / (trim - lo) if trim > lo else 0.0
    else:
        v = (pwm - trim) / (hi - trim) if hi > trim else 0.0
    v = min(max(v, -1.0), 1.0)
    return -v if reversed else v


def throttle01(pwm: float, lo: float = RC_MIN, hi: float = RC_MAX) -> float:
    """The throttle the modes give the mixer: (pwm - 1100)/800 clamped to [0, 1] (4.1's RC3_TRIM
    1100 norm_input, and master's (norm_input + 1)/2 with RC3_TRIM 1500, agree on this)."""
    return min(max((pwm - lo) / (hi - lo), 0.0), 1.0)


def pwm_to_angle_dz_trim(pwm: int, dead_zone: int, trim: int = RC_TRIM, lo: int = RC_MIN,
                         hi: int = RC_MAX, reversed: bool = False) -> int:
    """``RC_Channel::pwm_to_angle_dz_trim``: centidegrees (+-4500 at the ends) measured from the edge
    of a band ``trim +- dead_zone`` that returns 0, in integer arithmetic truncating toward zero.
    The pulse is first limited to [lo, hi]."""
    pwm, dz = int(pwm), int(dead_zone)
    pwm = min(max(pwm, lo), hi)
    top, bottom = trim + dz, trim - dz
    if pwm > top and hi != top:
        v = _trunc_div(4500 * (pwm - top), hi - top)
    elif pwm < bottom and bottom != lo:
        v = _trunc_div(4500 * (pwm - bottom), bottom - lo)
    else:
        v = 0
    return -v if reversed else v


def throttle_control_in(pwm: int, dead_zone: int = 30, lo: int = RC_MIN, hi: int = RC_MAX) -> int:
    """``get_control_in`` of the throttle (a range channel, 0..1000): measured from ``lo + dead_zone``,
    integer arithmetic; 0 at or below that, 1000 at ``hi``."""
    pwm = min(max(int(pwm), lo), hi)
    base = lo + int(dead_zone)
    if pwm <= base:
        return 0
    return min(_trunc_div(1000 * (pwm - base), hi - base), 1000)


def rc_to_inputs(pwm6: Sequence[float], params: Mapping[str, float] | None = None) -> MotorInputs:
    """MANUAL mode: RC1..RC6 pulses (pitch, roll, throttle, yaw, forward, lateral) -> the mixer's
    inputs. No dead zone; yaw is scaled by ACRO_YAW_P/3.375 (1 at the default)."""
    if len(pwm6) != 6:
        raise ValueError(f"pwm6 = {list(pwm6)!r} must be six pulses, RC1..RC6")
    rev = [bool(_param(params, f"RC{i}_REVERSED")) for i in range(1, 7)]
    pitch, roll, thr, yaw, fwd, lat = (float(p) for p in pwm6)
    yaw_scale = _param(params, "ACRO_YAW_P") / ACRO_YAW_P_DEFAULT
    return MotorInputs(roll=norm_input(roll, reversed=rev[1]), pitch=norm_input(pitch, reversed=rev[0]),
                       yaw=norm_input(yaw, reversed=rev[3]) * yaw_scale, thr01=throttle01(thr),
                       forward=norm_input(fwd, reversed=rev[4]), lateral=norm_input(lat, reversed=rev[5]))


# --- the mixer -------------------------------------------------------------------------------
def throttle_bidirectional(thr01: float) -> float:
    """``get_throttle_bidirectional``: 2 (thr01 - 0.5) clamped to [-1, 1]."""
    return min(max(2.0 * (thr01 - 0.5), -1.0), 1.0)


def vectored(inputs: MotorInputs | Sequence[float], params: Mapping[str, float] | None = None, *,
             throttle_thrust_max: float = 1.0) -> NDArray[np.float64]:
    """``output_armed_stabilizing_vectored``: the six motor outputs in [-1, 1] (motor 1 first).

    ``inputs`` is a :class:`MotorInputs` (or the same six numbers in its order: roll, pitch, yaw,
    thr01, forward, lateral). ``params`` may carry MOT_FV_CPLNG_K and MOT_n_DIRECTION (defaults
    otherwise). ``throttle_thrust_max`` is the spool-up limit on |T| (1 once spooled up)."""
    roll, pitch, yaw, thr01, forward, lateral = (float(x) for x in inputs)
    T = throttle_bidirectional(thr01)
    T = min(max(T, -throttle_thrust_max), throttle_thrust_max)
    F = VECTORED_FACTORS
    rpy = roll * F[:, ROLL] + pitch * F[:, PITCH] + yaw * F[:, YAW]
    limit = max(0.0, 1.0 - _param(params, "MOT_FV_CPLNG_K") * abs(T))
    fwd = np.full(6, forward)
    if forward != 0.0:
        cut = (FV_COUPLING_DIRECTION != 0.0) & ((FV_COUPLING_DIRECTION < 0.0) == (forward < 0.0))
        fwd[cut] = min(max(forward, -limit), limit)
    linear = T * F[:, THROTTLE] + fwd * F[:, FORWARD] + lateral * F[:, LATERAL]
    direction = np.array([_param(params, f"MOT_{i}_DIRECTION") for i in range(1, 7)])
    outputs: NDArray[np.float64] = np.clip(direction * (rpy + linear), -1.0, 1.0)
    return outputs


def motor_pwm(outputs: ArrayLike, params: Mapping[str, float] | None = None, *,
              spinning: bool = True) -> NDArray[np.int_]:
    """``calc_thrust_to_pwm``: the servo pulses (int) of motor outputs in [-1, 1], truncated toward
    zero; all 1500 when the motors are not spinning (disarmed: SHUT_DOWN / GROUND_IDLE)."""
    out = np.asarray(outputs, dtype=float)
    if not spinning:
        return np.full(out.shape, 1500, dtype=int)
    up = _param(params, "MOT_PWM_MAX") - 1500.0
    down = 1500.0 - _param(params, "MOT_PWM_MIN")
    pwm = 1500.0 + np.where(out > 0.0, out * up, out * down)
    pulses: NDArray[np.int_] = np.trunc(pwm).astype(int)
    return pulses


# --- ArduSub motors -> the simulator's thrusters ---------------------------------------------
#: below these a component of a thruster's column counts as zero when comparing sign patterns:
#: of the unit direction (X, Y, Z: about 3 degrees) and of the yaw/roll lever, m
ZERO_FORCE, ZERO_LEVER_M = 0.05, 0.005


def _geometry_signs(vehicle: Vehicle, index: Sequence[int]) -> NDArray[np.float64]:
    """+1 where motor k's positive output pushes along its thruster's direction, -1 against it.
    Compares (forward, lateral, yaw, throttle-up) of each factor row, and roll where the row has
    it, with (X, Y, N, -Z, K) of the thruster's column; ValueError naming the motor otherwise."""
    Tm = vehicle.thruster_matrix()
    names = [t.name for t in vehicle.thrusters]
    signs = np.zeros(6)
    for k, i in enumerate(index):
        row = VECTORED_FACTORS[k]
        col = Tm[:, i]
        # (factor, geometry, zero threshold, label)
        pairs = [(row[FORWARD], col[0], ZERO_FORCE, "forward/X"), (row[LATERAL], col[1], ZERO_FORCE, "lateral/Y"),
                 (row[YAW], col[5], ZERO_LEVER_M, "yaw/N"), (row[THROTTLE], -col[2], ZERO_FORCE, "throttle(up)/-Z")]
        if row[ROLL] != 0.0:
            pairs.append((row[ROLL], col[3], ZERO_LEVER_M, "roll/K"))
        fac = np.array([p[0] for p in pairs])
        geo = np.array([0.0 if abs(p[1]) < p[2] else math.copysign(1.0, p[1]) for p in pairs])
        want = np.sign(fac)
        for s in (1.0, -1.0):
            if np.array_equal(s * geo, want):
                signs[k] = s
                break
        else:
            got = ", ".join(f"{p[3]} {p[0]:+g} vs {p[1]:+.3f}" for p in pairs)
            raise ValueError(
                f"ArduSub motor {k + 1} (thruster {names[i]!r}): the vectored frame's factors do not match the "
                f"thruster's geometry in either direction ({got}); check [ardusub] motors and the thruster's "
                "position and direction")
    return signs


class MotorMap:
    """ArduSub motor outputs -> the simulator's thruster commands, for a vehicle file with an
    ``[ardusub]`` table (FRAME_CONFIG 1 only)."""

    def __init__(self, vehicle: Vehicle) -> None:
        if vehicle.ardusub is None:
            raise ValueError(f"vehicle = {vehicle.name!r} has no [ardusub] table: not an ArduSub frame")
        if vehicle.ardusub.frame_config != 1:
            raise ValueError(f"vehicle = {vehicle.name!r}: FRAME_CONFIG = {vehicle.ardusub.frame_config}; "
                             "only 1 (vectored) is modelled")
        self.vehicle = vehicle
        names = [t.name for t in vehicle.thrusters]
        #: thruster index of ArduSub motor 1..6
        self.index = [names.index(n) for n in vehicle.ardusub.motors]
        #: +1 / -1: motor k's positive output along (+1) or against (-1) its thruster's direction
        self.signs = _geometry_signs(vehicle, self.index)
        self.T = vehicle.thruster_matrix()
        self.lo, self.hi = vehicle.thruster_limits()

    def thruster_commands(self, outputs: ArrayLike) -> NDArray[np.float64]:
        """The (6,) command vector in thruster order, in [-1, 1], that ``Simulator.step`` takes.

        Motor k's output t drives its thruster at s_k t (s_k its geometric sign): the ESC turns
        the pulse into spin, and the thruster's own curve (``max_forward_n`` when it pushes along
        its direction, ``max_reverse_n`` against) gives the force."""
        out = np.clip(np.asarray(outputs, dtype=float), -1.0, 1.0)
        commands = np.zeros(6)
        commands[self.index] = self.signs * out
        return commands

    def thruster_forces(self, outputs: ArrayLike) -> NDArray[np.float64]:
        """Steady thrust of each thruster (N, thruster order) for motor outputs."""
        return forces_from_commands(self.thruster_commands(outputs), self.lo, self.hi)

    def commands_for_forces(self, forces: ArrayLike) -> NDArray[np.float64]:
        """Thruster forces (N) -> commands, the simulator's own inverse map."""
        return commands_from_forces(np.asarray(forces, dtype=float), self.lo, self.hi)

    def applied_wrench(self, outputs: ArrayLike) -> NDArray[np.float64]:
        """T f: the body wrench (X, Y, Z down, K, M, N) the motor outputs give at steady thrust."""
        return self.T @ self.thruster_forces(outputs)
