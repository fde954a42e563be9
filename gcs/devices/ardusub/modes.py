"""The flight modes ArduSub runs onboard (MANUAL, STABILIZE, ALT_HOLD, SURFACE), for the virtual
vehicle: RC pulses -> the mixer's inputs (:class:`gcs.link.mavlink.mixer.MotorInputs`).

Firmware behaviour followed (ArduPilot ArduSub 4.1.1 and later, read and written down here in
our own words; docs/mavlink.md lists each behaviour and its function):

- ``ModeManual::run`` (4.1 ``Sub::manual_run``): pass-through, :func:`gcs.link.mavlink.mixer.rc_to_inputs`.
- ``Sub::get_pilot_desired_yaw_rate`` with the 4.1.1+ STABILIZE/ALT_HOLD stick input
  ``RC_Channel::pwm_to_angle_dz_trim(RC4_DZ * gain, RC4_TRIM)`` times ACRO_YAW_P:
  :func:`pilot_yaw_rate_cds`.
- ``ModeStabilize::run`` / ``ModeAlthold::run_pre`` (4.1.1 "reverted to 3.5 implementation"): a
  yaw-rate target while the stick is off centre (the heading is recorded, ``last_pilot_heading``),
  rate 0 for 250 ms after it centres (still recording), then the recorded heading is held; roll
  and pitch angle targets from ``get_pilot_desired_lean_angles`` (RC2/RC1 control_in, ANGLE_MAX
  scaling and its circular limit; the lateral-tilt -> Euler-roll conversion is left out).
- ``Sub::get_pilot_desired_climb_rate`` with ``RC_Channel::get_control_mid``, THR_DZ, PILOT_SPEED_UP,
  ``get_pilot_speed_dn`` (PILOT_SPEED_DN 0 = PILOT_SPEED_UP): :func:`pilot_climb_rate_cms`.
- ``ModeAlthold::control_depth``: climb rate limited to [-dn, +up], with the climb stick centred the
  target is kept at or below the surface (SURFACE_DEPTH; 4.1: SURFACE_DEPTH - 5 cm); PILOT_ACCEL_Z
  limits how fast the climb-rate target changes; forward/lateral are norm_input.
- ``Sub::update_surface_and_bottom_detector``: at_surface when the depth estimate is shallower than
  -SURFACE_DEPTH, left again 5 cm below that threshold; armed only.
- ``ModeSurface::run``: climbs at clamp(|WPNAV_SPEED_UP|, 1, PILOT_SPEED_UP) cm/s, yaw rate =
  control_in * ACRO_YAW_P with no heading hold, roll/pitch from control_in, forward/lateral
  norm_input; on reaching the surface it asks for ALT_HOLD (``switch_to``).

Stand-ins (the firmware's AC_AttitudeControl and AC_PosControl PID cascades are not reproduced;
these give the behaviour a pilot sees, with the gains in :class:`Gains`):

- yaw: a PI on yaw rate, ``yaw = KR (r_t - r) + KI_R integral(r_t - r)``, with the rate target from
  the stick, or ``KA wrap(heading_hold - yaw)`` when holding; so a P on angle with rate damping
  (a PD on yaw angle) while holding. Rate targets limited to ATC_RATE_Y_MAX.
- roll and pitch: a PD on the angle to the pilot's angle target (0 with the joystick's trims).
  The vectored frame has no pitch authority; the pitch input is computed and ignored by its mixer.
- depth: the climb-rate target is integrated into a target depth, kept within ``leash_m`` of the
  vehicle (AC_PosControl's leash) and not moved on while the output is at its limit; a PID on
  depth error and climb-rate error gives the bidirectional throttle, ``thr01 = 0.5 + T/2``.
  PSC_JERK_Z and the bottom detector are not modelled.

Angles in rad, rates in rad/s, depth in m positive down (the autopilot's own estimate, from the
barometer: :meth:`gcs.devices.ardusub.baro.Barometers.autopilot_depth_m`), heave velocity in m/s positive down.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from gcs.link.mavlink.mixer import (
    ACRO_YAW_P_DEFAULT,
    NEUTRAL,
    MotorInputs,
    norm_input,
    pwm_to_angle_dz_trim,
    rc_to_inputs,
    throttle01,
    throttle_control_in,
)

#: ArduSub 4.1.1+ defaults of the parameters the modes read
MODE_DEFAULTS: dict[str, float] = {
    "ACRO_YAW_P": ACRO_YAW_P_DEFAULT, "RC1_DZ": 30.0, "RC2_DZ": 30.0, "RC3_DZ": 30.0, "RC4_DZ": 40.0,
    "RC1_TRIM": 1500.0, "RC2_TRIM": 1500.0, "RC4_TRIM": 1500.0, "THR_DZ": 100.0,
    "PILOT_SPEED_UP": 100.0, "PILOT_SPEED_DN": 0.0, "PILOT_ACCEL_Z": 100.0, "SURFACE_DEPTH": -10.0,
    "ANGLE_MAX": 4500.0, "ATC_RATE_Y_MAX": 180.0, "WPNAV_SPEED_UP": 250.0,
}
#: MAVLink custom mode numbers of the modes modelled
MODE_NUMBERS = {"STABILIZE": 0, "ALT_HOLD": 2, "SURFACE": 9, "MANUAL": 19}
HEADING_HOLD_DELAY_S = 0.25  # the stick must be centred this long before the heading is held
SURFACE_HYSTERESIS_M = 0.05


@dataclass(frozen=True)
class Gains:
    """The stand-in controllers' gains (not ArduPilot's; chosen for a BlueROV2-sized vehicle)."""

    yaw_angle_p: float = 4.5  # 1/s: rad/s of rate target per rad of heading error (as ATC_ANG_YAW_P)
    yaw_rate_p: float = 0.5  # yaw input per rad/s of rate error
    yaw_rate_i: float = 1.0  # yaw input per rad of integrated rate error
    yaw_i_max: float = 0.5
    tilt_p: float = 2.0  # roll/pitch input per rad
    tilt_d: float = 0.5  # per rad/s
    depth_p: float = 3.0  # bidirectional throttle per m of depth error
    depth_d: float = 2.0  # per m/s of climb-rate error
    depth_i: float = 0.5  # per m s
    depth_i_max: float = 0.3
    leash_m: float = 0.3  # the depth target stays within this of the vehicle


@dataclass(frozen=True)
class VehicleState:
    """What the autopilot knows of itself: its depth estimate and its AHRS attitude."""

    depth_m: float  # positive down
    heave_mps: float  # d(depth)/dt, positive down
    yaw: float
    yaw_rate: float
    roll: float = 0.0
    roll_rate: float = 0.0
    pitch: float = 0.0
    pitch_rate: float = 0.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def pilot_yaw_rate_cds(pwm4: int, gain: float, params: Mapping[str, float] | None = None) -> float:
    """STABILIZE/ALT_HOLD: the yaw-rate target (centidegrees/s) of the yaw stick: the stick angle
    ``pwm_to_angle_dz_trim(int(RC4_DZ * gain), RC4_TRIM)`` times ACRO_YAW_P."""
    p = {**MODE_DEFAULTS, **(params or {})}
    angle = pwm_to_angle_dz_trim(int(pwm4), int(p["RC4_DZ"] * gain), int(p["RC4_TRIM"]))
    return angle * p["ACRO_YAW_P"]


def pilot_speed_dn_cms(params: Mapping[str, float] | None = None) -> float:
    """``get_pilot_speed_dn``: PILOT_SPEED_DN, or PILOT_SPEED_UP where that is 0."""
    p = {**MODE_DEFAULTS, **(params or {})}
    return abs(p["PILOT_SPEED_DN"]) if p["PILOT_SPEED_DN"] != 0 else abs(p["PILOT_SPEED_UP"])


def pilot_climb_rate_cms(pwm3: int, params: Mapping[str, float] | None = None) -> float:
    """ALT_HOLD: the climb rate (cm/s, up positive) of the throttle stick: 0 within THR_DZ of the
    stick's middle (``get_control_mid``, 480 with the defaults), linear to -speed_dn at 0 and to
    +PILOT_SPEED_UP at 1000."""
    p = {**MODE_DEFAULTS, **(params or {})}
    dz = int(p["RC3_DZ"])
    thr = float(throttle_control_in(int(pwm3), dz))
    mid = float(throttle_control_in((1100 + 1900) // 2, dz))
    band = _clamp(p["THR_DZ"], 0.0, 400.0)
    top, bottom = mid + band, mid - band
    if thr < bottom:
        return pilot_speed_dn_cms(p) * (thr - bottom) / bottom
    if thr > top:
        return p["PILOT_SPEED_UP"] * (thr - top) / (1000.0 - top)
    return 0.0


def _mode_name(mode: int | str) -> str:
    if isinstance(mode, str):
        name = mode.upper()
        if name in MODE_NUMBERS:
            return name
    else:
        for name, num in MODE_NUMBERS.items():
            if num == int(mode):
                return name
    raise ValueError(f"mode = {mode!r} is not modelled; modes: {', '.join(MODE_NUMBERS)}")


class OnboardModes:
    """The modes' controller state between loops. Call :meth:`step` every control loop.

    After a step in SURFACE that reached the surface, ``switch_to`` is ``"ALT_HOLD"`` (the
    firmware's ``set_mode(ALT_HOLD, SURFACE_COMPLETE)``); the caller changes its mode."""

    def __init__(self, params: Mapping[str, float] | None = None, *, firmware: str = "4.1.2",
                 gains: Gains | None = None):
        #: parameters read (live: the caller may pass its own dict and change it)
        self.params = params if params is not None else {}
        major, minor = (int(x) for x in (firmware.split(".") + ["0", "0"])[:2])
        #: 4.1 holds the target 5 cm further below SURFACE_DEPTH than 4.5/master
        self.surface_margin_cm = 5.0 if (major, minor) < (4, 5) else 0.0
        self.gains = gains or Gains()
        self.mode: str | None = None
        self.switch_to: str | None = None
        self.at_surface = False
        self.last_pilot_heading = 0.0  # rad
        self.last_pilot_yaw_input_t = -math.inf
        self.holding_heading = False
        self._yaw_i = 0.0
        self.target_depth_m = 0.0
        self.target_climb_cms = 0.0  # the slewed climb-rate target, up positive
        self._depth_i = 0.0
        self._T = 0.0  # the last bidirectional throttle out

    def _p(self, name: str) -> float:
        return float(self.params[name]) if name in self.params else MODE_DEFAULTS[name]

    # --- mode changes ------------------------------------------------------------------------
    def _init_mode(self, mode: str, s: VehicleState) -> None:
        self.mode = mode
        self.last_pilot_heading = s.yaw
        self.last_pilot_yaw_input_t = -math.inf
        self.holding_heading = False
        self._yaw_i = 0.0
        self.target_depth_m = s.depth_m
        self.target_climb_cms = -100.0 * s.heave_mps
        self._depth_i = 0.0
        self._T = 0.0

    def _surface_detector(self, s: VehicleState) -> None:
        threshold_m = self._p("SURFACE_DEPTH") / 100.0  # altitude, negative below the surface
        altitude = -s.depth_m
        if self.at_surface:
            self.at_surface = altitude >= threshold_m - SURFACE_HYSTERESIS_M
        else:
            self.at_surface = altitude > threshold_m

    # --- the loop ----------------------------------------------------------------------------
    def step(self, mode: int | str, rc_pwm6: Sequence[float], gain: float, state: VehicleState, dt: float,
             t: float, *, armed: bool = True) -> MotorInputs:
        """One loop: the mixer's inputs for ``mode`` (name or custom-mode number) from RC1..RC6
        pulses (pitch, roll, throttle, yaw, forward, lateral), the joystick gain, the autopilot's
        state, the loop period ``dt`` and the time ``t`` (s)."""
        name = _mode_name(mode)
        self.switch_to = None
        if name != self.mode:
            self._init_mode(name, state)
        if not armed:
            self._init_mode(name, state)  # disarmed: heading and depth targets follow the vehicle
            return NEUTRAL
        self._surface_detector(state)
        pwm = [int(p) for p in rc_pwm6]
        if name == "MANUAL":
            return rc_to_inputs(pwm, self.params)
        if name == "SURFACE":
            if self.at_surface:
                self.switch_to = "ALT_HOLD"
                self._init_mode("ALT_HOLD", state)
                name = "ALT_HOLD"
            else:
                return self._surface(pwm, state, dt)
        roll, pitch = self._lean(pwm, state)
        yaw = self._yaw_with_hold(pwm[3], gain, state, dt, t)
        fwd, lat = norm_input(pwm[4]), norm_input(pwm[5])
        if name == "STABILIZE":
            return MotorInputs(roll, pitch, yaw, throttle01(pwm[2]), fwd, lat)
        climb = _clamp(pilot_climb_rate_cms(pwm[2], self.params), -pilot_speed_dn_cms(self.params),
                       self._p("PILOT_SPEED_UP"))
        thr01 = self._depth(climb, state, dt, hold_below_surface=abs(climb) < 0.05)
        return MotorInputs(roll, pitch, yaw, thr01, fwd, lat)

    def _surface(self, pwm: list[int], s: VehicleState, dt: float) -> MotorInputs:
        roll, pitch = self._lean(pwm, s)
        yaw_angle = pwm_to_angle_dz_trim(pwm[3], int(self._p("RC4_DZ")), int(self._p("RC4_TRIM")))
        yaw = self._yaw_rate_loop(math.radians(yaw_angle * self._p("ACRO_YAW_P") / 100.0), s, dt)
        climb = _clamp(abs(self._p("WPNAV_SPEED_UP")), 1.0, self._p("PILOT_SPEED_UP"))
        thr01 = self._depth(climb, s, dt, hold_below_surface=False)
        return MotorInputs(roll, pitch, yaw, thr01, norm_input(pwm[4]), norm_input(pwm[5]))

    # --- attitude ----------------------------------------------------------------------------
    def _lean(self, pwm: list[int], s: VehicleState) -> tuple[float, float]:
        """Roll and pitch inputs levelling the vehicle to the pilot's angle targets (control_in of
        RC2/RC1 scaled by ANGLE_MAX/4500, within ANGLE_MAX together)."""
        angle_max = _clamp(self._p("ANGLE_MAX"), 1000.0, 8000.0)
        scale = angle_max / 4500.0
        roll_cd = pwm_to_angle_dz_trim(pwm[1], int(self._p("RC2_DZ")), int(self._p("RC2_TRIM"))) * scale
        pitch_cd = pwm_to_angle_dz_trim(pwm[0], int(self._p("RC1_DZ")), int(self._p("RC1_TRIM"))) * scale
        total = math.hypot(roll_cd, pitch_cd)
        if total > angle_max:
            roll_cd, pitch_cd = roll_cd * angle_max / total, pitch_cd * angle_max / total
        g = self.gains
        roll = g.tilt_p * (math.radians(roll_cd / 100.0) - s.roll) - g.tilt_d * s.roll_rate
        pitch = g.tilt_p * (math.radians(pitch_cd / 100.0) - s.pitch) - g.tilt_d * s.pitch_rate
        return _clamp(roll, -1.0, 1.0), _clamp(pitch, -1.0, 1.0)

    def _rate_limit(self) -> float:
        return math.radians(self._p("ATC_RATE_Y_MAX")) if self._p("ATC_RATE_Y_MAX") > 0 else math.inf

    def _yaw_rate_loop(self, rate_target: float, s: VehicleState, dt: float) -> float:
        g = self.gains
        lim = self._rate_limit()
        err = _clamp(rate_target, -lim, lim) - s.yaw_rate
        self._yaw_i = _clamp(self._yaw_i + g.yaw_rate_i * err * dt, -g.yaw_i_max, g.yaw_i_max)
        return _clamp(g.yaw_rate_p * err + self._yaw_i, -1.0, 1.0)

    def _yaw_with_hold(self, pwm4: int, gain: float, s: VehicleState, dt: float, t: float) -> float:
        rate_cds = pilot_yaw_rate_cds(pwm4, gain, self.params)
        if rate_cds != 0.0:
            self.holding_heading = False
            self.last_pilot_heading = s.yaw
            self.last_pilot_yaw_input_t = t
            return self._yaw_rate_loop(math.radians(rate_cds / 100.0), s, dt)
        if t < self.last_pilot_yaw_input_t + HEADING_HOLD_DELAY_S:
            self.holding_heading = False
            self.last_pilot_heading = s.yaw
            return self._yaw_rate_loop(0.0, s, dt)
        self.holding_heading = True
        return self._yaw_rate_loop(self.gains.yaw_angle_p * _wrap(self.last_pilot_heading - s.yaw), s, dt)

    # --- depth -------------------------------------------------------------------------------
    def _depth(self, climb_cms: float, s: VehicleState, dt: float, *, hold_below_surface: bool) -> float:
        """The vertical controller stand-in: climb-rate target (cm/s, up) -> thr01."""
        g = self.gains
        step = self._p("PILOT_ACCEL_Z") * dt
        self.target_climb_cms += _clamp(climb_cms - self.target_climb_cms, -step, step)
        # the target does not run on while the output is already at its limit that way
        # (AC_PosControl's check of the motors' limit flags)
        if not ((self.target_climb_cms > 0 and self._T >= 1.0) or (self.target_climb_cms < 0 and self._T <= -1.0)):
            self.target_depth_m -= self.target_climb_cms / 100.0 * dt
        if hold_below_surface and self.at_surface:
            surface_m = -(self._p("SURFACE_DEPTH") - self.surface_margin_cm) / 100.0  # a depth, positive
            self.target_depth_m = max(self.target_depth_m, surface_m)
        self.target_depth_m = _clamp(self.target_depth_m, s.depth_m - g.leash_m, s.depth_m + g.leash_m)
        err = s.depth_m - self.target_depth_m  # > 0: too deep, push up
        climb_err = self.target_climb_cms / 100.0 + s.heave_mps  # target up-rate minus actual up-rate
        self._depth_i = _clamp(self._depth_i + g.depth_i * err * dt, -g.depth_i_max, g.depth_i_max)
        T = _clamp(g.depth_p * err + g.depth_d * climb_err + self._depth_i, -1.0, 1.0)
        self._T = T
        return 0.5 + 0.5 * T
