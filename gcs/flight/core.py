"""The control tick: sensor sample in, thruster commands and one telemetry sample out.

This is the station's decision-making in one place, free of I/O and of clocks, so that the live
loop (:mod:`gcs.flight.loop`), the offline reproduction of the paper (:mod:`gcs.offline.paper.reproduce`) and the
tests run exactly the same code. A tick: estimate (depth rate filter, heading rate from the
gyro), sample the references, run NLPD+ on the axes whose auto mode is on and take the pilot's
input on the others, allocate to the thrusters, publish.

The methods below are what the commands of :mod:`gcs.flight.commands` call, on the loop's thread
between ticks; each validates fully before it changes anything.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.control.allocation import Allocation, Allocator
from gcs.control.estimator import DepthRateFilter, yaw_rate
from gcs.control.gains import PAPER_CASE2, GainSet
from gcs.control.kernels import NG, integrate_axes, pack_gains, tick_law
from gcs.control.laws import model_vector
from gcs.control.reference import MinJerkTrajectory, RefSample, Setpoint
from gcs.shared.telemetry import TelemetrySample
from gcs.shared.units import deg, to_deg
from sim.errors import RangeError
from sim.model import VehicleModel
from sim.sensors import SensorSample, wrap_pi
from sim.simulator import FLOOR_MARGIN_M
from sim.vehicle import Vehicle

Z, YAW = 2, 5
PILOT_TIMEOUT_S = 0.5
#: While surfacing, the upward push stops once the measured depth is this shallow; the vehicle's
#: positive buoyancy keeps it at the surface (see docs/failsafes.md).
SURFACED_M = 0.1


class CommandError(RangeError):
    """A command refused before it changed anything; names the field, value and range."""


@dataclass
class PilotInput:
    surge: float = 0.0
    sway: float = 0.0
    heave: float = 0.0
    yaw: float = 0.0
    received: float = -math.inf  # station clock, s

    def fresh(self, now: float) -> bool:
        return now - self.received <= PILOT_TIMEOUT_S


def _finite(field: str, v: object, lo: float, hi: float, unit: str = "") -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CommandError(field, v, f"[{lo}, {hi}]{unit}", f"{field} = {v} is not a finite number")
    if not lo <= v <= hi:
        raise CommandError(field, v, f"[{lo}, {hi}]{unit}")
    return float(v)


_warm = False


def warm_up() -> None:
    """Compile (or load from numba's cache) the tick's kernels once per process, when the first
    core is built, so that the loop's first tick does not pay for it."""
    global _warm
    if _warm:
        return
    from gcs.control.estimator import filter_update
    from gcs.control.kernels import NA, NQ, allocate

    z6 = np.zeros(6)
    Q = np.zeros(NQ)
    tick_law(Q, np.ones(NG), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.zeros(8), True, True, z6.copy(),
             z6.copy(), np.zeros(2))
    A = np.ones(NA)
    allocate(A, z6, z6.copy(), z6.copy(), z6.copy(), np.zeros(6, dtype=bool))
    integrate_axes(z6.copy(), np.array([math.nan]), 0.0, True, True, np.zeros(NG), 0.0, 0.0, z6, z6)
    filter_update(np.zeros(4), 0.5, 1.0 / 6.0, 0.0, 0.0)
    yaw_rate(0.0, 0.0, 0.0, 0.0)
    wrap_pi(0.0)  # also called from Python (references, telemetry): its own signature
    MinJerkTrajectory([(0.0, 0.0), (1.0, 1.0)]).sample(0.5)
    _warm = True


class StationCore:
    def __init__(
        self,
        vehicle: Vehicle,
        gains: GainSet = PAPER_CASE2,
        *,
        coriolis: bool = True,
        max_depth_m: float | None = None,
        depth_filter_alpha: float = 0.5,
    ) -> None:
        warm_up()
        self.vehicle = vehicle
        self.model = VehicleModel(vehicle, coriolis=coriolis)
        self.allocator = Allocator(vehicle)
        #: what a vehicle with a mixer of its own applies of an allocation (gcs.link.WatchedLink.predict)
        self.vehicle_applies: Callable[[Allocation], Allocation] | None = None
        self.depth_filter = DepthRateFilter(depth_filter_alpha)
        self._G = np.zeros(NG)
        self.gains = gains
        self.max_depth_m = vehicle.max_depth_m if max_depth_m is None else max_depth_m
        #: the floor's depth where the station knows it (the simulated pool), else None
        self.floor_depth_m: float | None = None
        if not (math.isfinite(self.max_depth_m) and 0.0 < self.max_depth_m <= vehicle.max_depth_m):
            raise CommandError("max_depth_m", self.max_depth_m, f"(0, {vehicle.max_depth_m:g}] m")
        #: failsafe surfacing (gcs.flight.failsafe): the heave axis pushes up, whatever the pilot or
        #: the depth loop want, until disarmed
        self.surfacing = False
        self.surface_thrust = 0.5  # fraction of the heave axis maximum
        self._rehold = False
        self.armed = False
        self.auto_depth = False
        self.auto_heading = False
        self.depth_ref: Setpoint | MinJerkTrajectory = Setpoint(0.0)
        self.yaw_ref: Setpoint | MinJerkTrajectory = Setpoint(0.0)
        self.pilot = PilotInput()
        self.integral = np.zeros(6)
        #: how far ahead (s) the feed-forward samples each reference: an identified thruster lag
        #: (gcs.flight.commands.SetModel; docs/paper.md §16); 0 with the vehicle file's model
        self.ff_lead_s = {Z: 0.0, YAW: 0.0}
        self.t = 0.0
        self.seq = 0
        self._z = 0.0
        self._yaw = 0.0
        self._t_int = np.array([math.nan])  # time of the last integration
        self._Q = model_vector(self.model)
        self._ref = np.zeros(8)
        self._err = np.zeros(2)
        self.last: TelemetrySample | None = None

    # --- commands ------------------------------------------------------------------------
    def arm(self) -> None:
        """Arming never surprises: the references become the depth and heading measured now
        (what engaging a mode does), so an engaged auto mode holds where the vehicle is, a
        trajectory or a target set before is not resumed, and the thrusters start from what
        holding there takes. Arming an armed vehicle changes nothing."""
        if self.armed:
            return
        self.armed = True
        self.integral[:] = 0.0
        self.hold_present()

    def hold_present(self) -> None:
        """Both references to the present measured depth (within the limits) and heading."""
        self.depth_ref = Setpoint(self.depth_now())
        self.yaw_ref = Setpoint(self._yaw)

    def depth_now(self) -> float:
        """The measured depth of the last tick, within [0, max depth]: what a hold holds."""
        return min(max(self._z, 0.0), self.max_depth_m)

    def disarm(self) -> None:
        self.armed = False
        self.surfacing = False

    def surface(self) -> None:
        """Failsafe surfacing: from the next tick the heave axis pushes up with
        ``surface_thrust`` of its maximum until the vehicle is within SURFACED_M of the surface.
        Auto-depth is disengaged (its reference would fight the ascent); only disarming ends it."""
        if self.armed:
            self.surfacing = True
            self.auto_depth = False
            self.integral[Z] = 0.0

    def rehold(self) -> None:
        """After a gap in the sensor stream: on the next tick restart the depth-rate filter and
        re-hold the engaged auto modes at the depth and heading measured then."""
        self._rehold = True

    def set_modes(self, auto_depth: bool | None = None, auto_heading: bool | None = None) -> None:
        """Engaging an auto mode holds the present depth or heading (bumpless transfer)."""
        if auto_depth is not None and auto_depth != self.auto_depth:
            self.auto_depth = bool(auto_depth)
            if self.auto_depth:
                self.depth_ref = Setpoint(self.depth_now())
                self.integral[Z] = 0.0
        if auto_heading is not None and auto_heading != self.auto_heading:
            self.auto_heading = bool(auto_heading)
            if self.auto_heading:
                self.yaw_ref = Setpoint(self._yaw)
                self.integral[YAW] = 0.0

    def set_gains(self, gains: GainSet) -> None:
        """New gains apply from the next tick. The integral term is kept as a force, so a
        change of k_i does not make it jump."""
        self.gains = gains

    @property
    def gains(self) -> GainSet:
        return self._gains

    @gains.setter
    def gains(self, gains: GainSet) -> None:
        pack_gains(gains, self._G)  # the compiled law's form of them
        self._gains = gains

    @property
    def deepest_target_m(self) -> float:
        """The deepest depth target the station takes: its depth limit (``--max-depth``, the
        vehicle's rating), and where the floor is known, the floor less ``FLOOR_MARGIN_M``."""
        if self.floor_depth_m is None:
            return self.max_depth_m
        return min(self.max_depth_m, round(self.floor_depth_m - FLOOR_MARGIN_M, 6))  # 1.1, not 1.0999…

    def depth_refusal(self, field: str, v: float) -> CommandError | None:
        """Why a depth target ``v`` (finite) cannot be taken, naming the limit it passes; or None."""
        deepest = self.deepest_target_m
        if 0.0 <= v <= deepest:
            return None
        allowed = f"[0.0, {round(deepest, 6)}] m"
        if v > deepest and self.floor_depth_m is not None and deepest < self.max_depth_m:
            return CommandError(field, v, allowed, f"{field} = {v} is outside the allowed range {allowed}: "
                                                   f"below the floor at {self.floor_depth_m:g} m (targets stay "
                                                   f"{FLOOR_MARGIN_M:g} m above it)")
        if v > deepest:
            return CommandError(field, v, allowed, f"{field} = {v} is outside the allowed range {allowed}: "
                                                   "deeper than the station's depth limit (--max-depth, within "
                                                   "the vehicle's rating)")
        return CommandError(field, v, allowed)

    def check_depth(self, field: str, v: object) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            _finite(field, v, 0.0, round(self.deepest_target_m, 6), " m")  # raises: not a finite number
        d = float(v)  # type: ignore[arg-type]
        refusal = self.depth_refusal(field, d)
        if refusal is not None:
            raise refusal
        return d

    def set_setpoint(self, depth_m: float | None = None, yaw_deg: float | None = None) -> None:
        d = None if depth_m is None else self.check_depth("depth_m", depth_m)
        y = None if yaw_deg is None else _finite("yaw_deg", yaw_deg, -360.0, 360.0, " deg")
        if d is not None:
            self.depth_ref = Setpoint(d)
        if y is not None:
            self.yaw_ref = Setpoint(wrap_pi(deg(y)))

    def set_trajectory(self, depth_m: Sequence[Any] | NDArray[np.float64] | None = None,
                       yaw_deg: Sequence[Any] | NDArray[np.float64] | None = None) -> None:
        """Waypoints ``[[t, value], ...]`` (or the (n, 2) arrays :func:`gcs.control.reference.waypoint_array`
        made of them where the command was received) with t relative to now. If the first
        waypoint is later than now, the move starts from the present reference. On arrays, the
        work here does not grow with the number of waypoints but by numpy's vectorised steps."""
        from gcs.control.reference import waypoint_array

        new = {}
        for name, pts in (("depth_m", depth_m), ("yaw_deg", yaw_deg)):
            if pts is None:
                continue
            a = pts if isinstance(pts, np.ndarray) else waypoint_array(name, pts)
            t, v = a[:, 0], a[:, 1]
            if name == "depth_m":
                i = int(np.argmax(v))
                refusal = self.depth_refusal(f"{name}[{i}][1]", float(v[i]))
                if refusal is not None:
                    raise refusal
            else:
                v = v * (math.pi / 180.0)
            current = (self.depth_ref if name == "depth_m" else self.yaw_ref).sample(self.t).pos
            if t[0] > 0.0:
                t, v = np.concatenate(([0.0], t)), np.concatenate(([current], v))
            new[name] = MinJerkTrajectory.from_arrays(t, v, t0=self.t)
        # an axis left out keeps its reference; a finished trajectory there becomes its hold
        # value, so the trajectory shown is only the one just sent
        for name, attr in (("depth_m", "depth_ref"), ("yaw_deg", "yaw_ref")):
            if name in new:
                setattr(self, attr, new[name])
            elif isinstance(getattr(self, attr), MinJerkTrajectory) and getattr(self, attr).done(self.t):
                setattr(self, attr, Setpoint(getattr(self, attr).sample(self.t).pos))

    def cancel_trajectory(self) -> None:
        """Hold the reference where it is now."""
        self.depth_ref = Setpoint(self.depth_ref.sample(self.t).pos)
        self.yaw_ref = Setpoint(self.yaw_ref.sample(self.t).pos)

    def trajectory_active(self) -> bool:
        return any(
            isinstance(r, MinJerkTrajectory) and not r.done(self.t)
            for r in (self.depth_ref, self.yaw_ref)
        )

    def set_pilot_input(self, now: float, surge: float = 0.0, sway: float = 0.0, heave: float = 0.0,
                        yaw: float = 0.0) -> None:
        vals: dict[str, float] = {}
        for name, v in (("surge", surge), ("sway", sway), ("heave", heave), ("yaw", yaw)):
            vals[name] = _finite(name, v, -1.0, 1.0)
        self.pilot = PilotInput(**vals, received=now)

    # --- the tick ------------------------------------------------------------------------
    def tick(self, s: SensorSample, now: float, wall_time: float = 0.0) -> tuple[NDArray[np.float64], TelemetrySample]:
        """One control period. Returns (normalised thruster commands, TelemetrySample)."""
        self.t = s.t
        if self._rehold:
            self.depth_filter.reset()
        z, w_z = self.depth_filter.update(s.t, s.depth_m)
        psi_dot = yaw_rate(s.roll, s.pitch, s.q, s.r)
        self._z, self._yaw = z, s.yaw
        if self._rehold:
            self._rehold = False
            if self.auto_depth:
                self.depth_ref = Setpoint(self.depth_now())
                self.integral[Z] = 0.0
            if self.auto_heading:
                self.yaw_ref = Setpoint(s.yaw)
                self.integral[YAW] = 0.0
        zr = self.depth_ref.sample(s.t)
        if not 0.0 <= zr.pos <= self.max_depth_m:  # the reference never leads past the limits
            zr = RefSample(min(max(zr.pos, 0.0), self.max_depth_m), 0.0, 0.0)
        yr = self.yaw_ref.sample(s.t)

        pilot = self.pilot if self.pilot.fresh(now) else PilotInput()
        if pilot.heave > 0.0 and z >= self.max_depth_m:  # no manual descent past the maximum
            pilot = PilotInput(pilot.surge, pilot.sway, 0.0, pilot.yaw, pilot.received)
        amax = self.allocator.axis_max
        tau = np.array(
            [pilot.surge * amax[0], pilot.sway * amax[1], pilot.heave * amax[2],
             0.0, 0.0, pilot.yaw * amax[5]]
        )
        ref = self._ref
        # the feed-forward may look ahead on the reference (a thruster lag, set_model's lead_s);
        # the rate error is always against the reference's rate now
        zf = self._ahead(self.depth_ref, zr, s.t, Z)
        yf = self._ahead(self.yaw_ref, yr, s.t, YAW)
        ref[0], ref[1], ref[2], ref[3], ref[4], ref[5] = zr.pos, zf.vel, zf.acc, yr.pos, yf.vel, yf.acc
        ref[6], ref[7] = zr.vel, yr.vel
        # the compiled law (gcs.control.kernels), the same the batch runs call
        tick_law(self._Q, self._G, z, w_z, s.roll, s.pitch, s.yaw, s.p, s.q, s.r, psi_dot, ref,
                 self.armed and self.auto_depth, self.armed and self.auto_heading, self.integral, tau,
                 self._err)
        e_z, e_yaw = float(self._err[0]), float(self._err[1])
        if self.surfacing:
            tau[Z] = -self.surface_thrust * amax[Z] if z > SURFACED_M else 0.0
        if not self.armed:
            tau[:] = 0.0
        alloc = self.allocator.allocate(tau)
        if self.vehicle_applies is not None:
            alloc = self.vehicle_applies(alloc)
        if self.armed:
            self._integrate(s.t, e_z, e_yaw, tau, alloc.tau_applied)
        self.seq += 1
        ta = alloc.tau_applied
        sample = TelemetrySample(
            t=s.t,
            wall_time=wall_time,
            seq=self.seq,
            depth_m=z,
            depth_ref_m=zr.pos,
            depth_err_m=e_z,
            depth_rate_mps=w_z,
            depth_rate_ref_mps=zr.vel,
            yaw_deg=to_deg(s.yaw),
            yaw_ref_deg=to_deg(wrap_pi(yr.pos)),
            yaw_err_deg=to_deg(e_yaw),
            yaw_rate_dps=to_deg(psi_dot),
            yaw_rate_ref_dps=to_deg(yr.vel),
            roll_deg=to_deg(s.roll),
            pitch_deg=to_deg(s.pitch),
            tau_surge_n=float(ta[0]),
            tau_sway_n=float(ta[1]),
            tau_heave_n=float(ta[2]),
            tau_roll_nm=float(ta[3]),
            tau_pitch_nm=float(ta[4]),
            tau_yaw_nm=float(ta[5]),
            thrust_n=tuple(float(f) for f in alloc.forces),
            saturated=bool(alloc.saturated.any()),
            armed=self.armed,
            auto_depth=self.auto_depth,
            auto_heading=self.auto_heading,
        )
        self.last = sample
        return alloc.commands, sample

    def _integrate(self, t: float, e_z: float, e_yaw: float, tau_wanted: NDArray[np.float64],
                   tau_applied: NDArray[np.float64]) -> None:
        """Integral action with anti-windup: clamp to i_limit, and stop integrating along an
        axis whose wrench the thrusters could not deliver (conditional integration)."""
        integrate_axes(self.integral, self._t_int, t, self.auto_depth and not self.surfacing,
                       self.auto_heading, self._G, e_z, e_yaw, tau_wanted, tau_applied)

    # --- the nominal model (gcs.flight.commands.SetModel) ----------------------------------------
    def set_model(self, vehicle: Vehicle, lead_s: tuple[float, float] = (0.0, 0.0)) -> None:
        """Use ``vehicle``'s parameters as the nominal model from the next tick: NLPD+'s
        feed-forward and buoyancy compensation (M, C, D, g) and the thruster allocation.
        ``lead_s`` (heave, yaw): the feed-forward takes the reference's rate and acceleration
        that far ahead, so that a force the thrusters deliver late arrives on time."""
        self.model = VehicleModel(vehicle, coriolis=self.model.coriolis)
        self._Q = model_vector(self.model)  # the compiled law's form of it
        self.allocator = Allocator(vehicle)
        self.ff_lead_s = {Z: float(lead_s[0]), YAW: float(lead_s[1])}

    def _ahead(self, ref: Setpoint | MinJerkTrajectory, now: RefSample, t: float, axis: int) -> RefSample:
        lead = self.ff_lead_s[axis]
        return now if lead <= 0.0 else ref.sample(t + lead)
