"""The vehicle link over MAVLink (pymavlink): the station as the ground station of an ArduSub sub.

``gcs run --link mavlink:URL`` flies an ArduSub vehicle through :class:`MavlinkLink`, the
:class:`gcs.link.VehicleLink` the control loop, the failsafes and the status call, on the loop's
thread. It is built in three layers, each in its own module:

* :mod:`.transport` (:class:`~gcs.link.mavlink.transport.MavlinkTransport`): the connection,
  the reader and writer threads, the parser, reconnection;
* :mod:`.session` (:class:`~gcs.link.mavlink.session.VehicleSession`): the vehicle's session,
  fed by the reader (heartbeat, arming, parameters, command queue, streams, the newest sample);
* this module: what the loop calls. As with the serial link, the loop never touches the socket:
  ``read()`` and ``send()`` only touch memory.

The wrench goes out as MANUAL_CONTROL (:func:`gcs.link.mavlink.conventions.manual_control`): the
loop's thruster commands are turned back into the wrench they apply, T f (the allocation's
``tau_applied``), normalised by the vehicle file's axis maxima.

Link health: ``ok`` is False while no HEARTBEAT came from the vehicle for
:data:`HEARTBEAT_LOST_S`; the failsafe monitor adds the 3-period ATTITUDE timeout (the vehicle's
sensor rate on this link is the control rate, which the station asks for).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gcs.link import WAITING, ArmsTheStation, Deferred
from gcs.link.mavlink import conventions as ardusub
from gcs.link.mavlink.authority import GAIN_INC, gain_button, presses_to_full
from gcs.link.mavlink.conventions import MavMessage, mav
from gcs.link.mavlink.session import (
    COMMAND_TIMEOUT_S,
    COMMAND_TRIES,
    FOREIGN_LIST_S,
    HEARTBEAT_LOST_S,
    LIST_SLOWDOWN,
    PARAM_QUIET_S,
    PARAM_READS_IN_FLIGHT,
    STREAMS_SETTLE_S,
    WATCHED_PARAMS,
    ArmRequest,
    VehicleSession,
)
from gcs.link.mavlink.transport import HEARTBEAT_S, Manual, MavlinkLinkError, plausible_header
from gcs.link.mavlink.url import MavlinkUrl
from gcs.shared.errors import Conflict
from sim.sensors import SensorSample
from sim.vehicle import Vehicle, forces_from_commands

if TYPE_CHECKING:
    from gcs.control.allocation import Allocation
    from gcs.link.mavlink.mixer import MotorMap

__all__ = [
    "ARM_TIMEOUT_S", "COMMAND_TIMEOUT_S", "COMMAND_TRIES", "FOREIGN_LIST_S", "HEARTBEAT_LOST_S", "HEARTBEAT_S",
    "LATENCY_EVERY_S", "LATENCY_KEEP", "LIST_SLOWDOWN", "PARAM_QUIET_S", "PARAM_READS_IN_FLIGHT",
    "PREARM_TEXTS_S", "STREAMS_SETTLE_S", "WATCHED_PARAMS", "ArmRequest", "MavlinkLink", "MavlinkLinkError",
    "plausible_header",
]

log = logging.getLogger(__name__)

ARM_TIMEOUT_S = 2.0  # within the server's wait for the loop's answer (3 s)
LATENCY_KEEP = 20_000  # samples kept for the percentiles (5 min at 50 Hz and more)
LATENCY_EVERY_S = 1.0  # how stale the status's latency percentiles may be
#: a refused arm's PreArm texts follow its COMMAND_ACK (the firmware queues them): wait this long for them
PREARM_TEXTS_S = 0.3


class MavlinkLink(VehicleSession):
    kind = "mavlink"
    simulated = False

    def __init__(self, url: MavlinkUrl, vehicle: Vehicle, *, rate_hz: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(url, vehicle, rate_hz=rate_hz, clock=clock)
        self.T = vehicle.thruster_matrix()
        self.lo, self.hi = vehicle.thruster_limits()
        from gcs.control.allocation import Allocator

        self.axis_max = Allocator(vehicle).axis_max
        # counters
        self.manual_sent = 0
        self.manual_invalid = 0
        self._latency: deque[float] = deque(maxlen=LATENCY_KEEP)
        self._latency_view: tuple[float, dict[str, Any]] | None = None  # (when, percentiles) last computed
        self.stale_periods = 0  # MANUAL_CONTROL sent from a sample already used
        self._last_used_rx: float | None = None
        self._read_rx: float | None = None
        self.motor_map: MotorMap | None
        try:
            from gcs.link.mavlink.mixer import MotorMap

            self.motor_map = MotorMap(vehicle)
        except ValueError:
            self.motor_map = None  # a frame other than the vectored one: no mixer model
        self._buttons: deque[int] = deque()  # button masks for the next MANUAL_CONTROLs
        self.authority_request: dict[str, Any] | None = None
        #: (commands, their normalised wrench) of the last predict()
        self._normalised: tuple[object, NDArray[np.float64]] | None = None

    # --- the link interface ------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        return (self._conn is not None and self.target is not None
                and self.clock() - self._hb_rx < HEARTBEAT_LOST_S)

    def read(self) -> SensorSample | None:
        """The newest sample (ATTITUDE with the newest depth); never waits."""
        if not self.ok:
            return None
        with self._lock:
            self._read_rx = self._latest_rx
            return self._latest

    def last_arrival(self) -> float | None:
        """When (station clock) the newest ATTITUDE arrived: the loop ticks just after it."""
        return None if self._latest_rx is None else self._latest_rx

    def send(self, commands: ArrayLike | None) -> None:
        """The wrench the loop's thruster commands apply, as the next MANUAL_CONTROL."""
        c = np.asarray(commands, dtype=float)
        if c.shape != (6,) or not np.all(np.isfinite(c)):
            self.manual_invalid += 1
            c, commands = np.zeros(6), None  # neutral, never what predict() made of them
        x, y, z, r = self.authority.manual_control(self._normalise(commands, c))
        with self._lock:
            self._manual = (x, y, z, r, self._read_rx)
            self._lock.notify()

    def _normalise(self, commands: object, c: NDArray[np.float64]) -> NDArray[np.float64]:
        """The wrench the thruster commands apply, as fractions of each axis' maximum; the one
        :meth:`predict` computed this tick for the same commands is taken, not computed again."""
        cached = self._normalised
        if commands is not None and cached is not None and cached[0] is commands:
            return cached[1]
        return ardusub.normalised(self.T @ forces_from_commands(c, self.lo, self.hi), self.axis_max)

    def neutral(self) -> None:
        with self._lock:
            self._manual = (*ardusub.NEUTRAL, None)
            self._lock.notify()

    # --- arming and modes (called on the loop's thread; they only queue) ---------------------
    def attach(self, report: Callable[[str], None]) -> None:
        """What the vehicle does on its own that the station must follow, told by name."""
        self.report = report

    def arming(self, flight: ArmsTheStation, *, arm: bool, accept_vehicle_failsafes: bool = False) -> Deferred | None:
        """Arm or disarm the vehicle; answered by its COMMAND_ACK. On an accepted arm the
        station arms too; a refusal is a Conflict (409) with the vehicle's answer."""
        if self.target is None:
            if not arm:
                return None  # nothing to tell; the station is disarmed already (never refused)
            raise Conflict(f"no vehicle on {self.url} yet: nothing to arm")
        if arm:
            problems = self.arm_problems(accept_vehicle_failsafes=accept_vehicle_failsafes)
            if problems:
                raise Conflict("arming refused before asking the vehicle: " + "; ".join(problems))
        req = self.request_arming(arm)

        def poll() -> object:
            if not req.done:
                if self.clock() - req.sent_at <= ARM_TIMEOUT_S:
                    return WAITING
                req.result, req.why = mav.MAV_RESULT_FAILED, f"no COMMAND_ACK within {ARM_TIMEOUT_S:g} s"
            if req.result != mav.MAV_RESULT_ACCEPTED and req.acked_at is not None \
                    and self.clock() - req.acked_at < PREARM_TEXTS_S:
                return WAITING  # the PreArm texts follow the ACK
            if req.result != mav.MAV_RESULT_ACCEPTED and req.acked_at is not None:
                req.why = "; ".join(self._texts_since)
            if req.result != mav.MAV_RESULT_ACCEPTED:
                what = "arm" if arm else "disarm"
                raise Conflict(f"the vehicle refused to {what}: {req.answer()}"
                                      + ("" if arm else "; the station sends neutral"))
            if arm:
                flight.core.arm()
            return None

        return Deferred(poll)

    def request_full_authority(self) -> dict[str, Any]:
        """Bring the vehicle to pilot gain 1, on the pilot's explicit choice: JS_GAIN_MAX = 1 if
        lower and JS_GAIN_DEFAULT = 1 (the gain the vehicle boots with), then the gain_inc button
        (the one whose BTNn_FUNCTION is 42) pressed until the gain is JS_GAIN_MAX. Each press is
        one MANUAL_CONTROL with the button's bit, then one without: the firmware acts on the
        edge. Done when the vehicle reports PilotGain 1. Refused while the vehicle is armed (the
        gain would jump under the station's wrench)."""
        if self.target is None or self._param_state != "done":
            raise Conflict("no vehicle parameters yet: the gain's parameters are not known")
        if self.vehicle_armed:
            raise Conflict("the vehicle is armed: change its pilot gain while it is disarmed")
        p = dict(self.params)
        writes = {}
        if p.get("JS_GAIN_MAX", 1.0) < 1.0:
            writes["JS_GAIN_MAX"] = 1.0
        if p.get("JS_GAIN_DEFAULT", 0.5) != 1.0:
            writes["JS_GAIN_DEFAULT"] = 1.0
        for name, value in writes.items():
            self._queue(mav.MAVLink_param_set_message(self.target, self.target_component, name.encode(), value,
                                                      mav.MAV_PARAM_TYPE_REAL32))
        button = gain_button(p, GAIN_INC)
        gain = self.authority.gain if self.authority.gain is not None else 0.5
        presses = 0 if button is None else presses_to_full(gain, {**p, **writes})
        with self._lock:
            # two neutral messages first: the parameter writes go out before the first press
            self._buttons.extend([0, 0] + [1 << button, 0] * presses if button is not None else [])
        self.authority_request = {"writes": writes, "button": button, "presses": presses,
                                  "from_gain": gain, "asked_at": round(self.clock(), 3)}
        self.notes.append(("vehicle_authority_requested", "info",
                           f"bringing the vehicle to pilot gain 1: writes {writes or 'nothing'}, "
                           + (f"{presses} press(es) of button {button} (gain_inc)" if button is not None
                              else "no button has gain_inc (BTNn_FUNCTION = 42): the gain changes at the next boot")))
        return self.authority_request

    def depth_held_by_vehicle(self) -> str | None:
        if self.mode in ("ALT_HOLD", "SURFACE"):
            return (f"the vehicle is in {self.mode}: its own autopilot holds depth; "
                    "set the vehicle mode to MANUAL (PUT /api/v1/vehicle/mode) to use the station's auto-depth")
        return None

    def request_mode(self, name: str) -> None:
        """SET_MODE with ArduSub's custom mode number (the HEARTBEAT then shows the mode)."""
        num = ardusub.MODE_NUMBERS[name]
        if self.target is None:
            return
        self._queue(mav.MAVLink_set_mode_message(self.target, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, num))

    # --- life cycle --------------------------------------------------------------------------
    def close(self) -> None:
        """Neutral and disarm are written before the connection closes (station exit, SIGTERM)."""
        if self.target is not None:
            self.neutral()
            self._queue(self._command_msg(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0))
        super().close()

    # --- the pilot's input, as the writer writes it ------------------------------------------
    def _manual_message(self, manual: Manual) -> MavMessage | None:
        if self.target is None:
            return None
        with self._lock:
            buttons = self._buttons.popleft() if self._buttons else 0
        return mav.MAVLink_manual_control_message(self.target, *manual[:4], buttons)

    def _manual_written(self, manual: Manual) -> None:
        self.manual_sent += 1
        self._account(manual[4])

    def _account(self, rx: float | None) -> None:
        """Latency of one MANUAL_CONTROL: from its ATTITUDE's arrival to now (it has left).
        Counted once the streams run at the control rate (STREAMS_SETTLE_S after their setup)."""
        if rx is None or self.streams_ready_at is None or rx < self.streams_ready_at + STREAMS_SETTLE_S:
            return
        if rx == self._last_used_rx:
            self.stale_periods += 1
            return
        self._last_used_rx = rx
        self._latency.append(self.clock() - rx)

    # --- the link's own conditions (alarms), read on the loop's thread each tick ---------------
    def conditions(self, station_armed: bool) -> dict[str, tuple[bool, str, str, str | None]]:
        now = self.clock()
        out: dict[str, tuple[bool, str, str, str | None]] = {}
        why = self.streams.overridden() if self.target is not None else None
        out["streams_overridden"] = (why is not None, "warning", why or "", None)
        why = self.drivers.alarm(now)
        out["other_driver"] = (why is not None, "warning", why or "", None)
        why = self.depth.check(now) if self.target is not None else None
        out["depth_disagreement"] = (why is not None, "critical", why or "", "depth_off")
        elsewhere = self.vehicle_armed and not station_armed and self.target is not None \
            and (self.arm_request is None or not self.arm_request.arm or self.arm_request.done)
        out["vehicle_armed_elsewhere"] = (elsewhere, "critical",
                                          "the vehicle armed itself or was armed by another ground station while "
                                          "the station is disarmed: the station sends neutral; disarm it, or arm "
                                          "the station" if elsewhere else "", None)
        a = self.authority
        held = a.refusal("depth") if (a.input_hold or a.roll_pitch) else None
        out["vehicle_input_hold"] = (held is not None, "critical", held or "", "auto_off")
        low = a.refusal("depth") if a.gain is not None and not held else None
        out["vehicle_authority"] = (low is not None, "warning", low or "", "auto_off")
        holds = self.holds()
        mode_heading = holds["heading"] == "vehicle"
        out["vehicle_holds_heading"] = (mode_heading, "info",
                                        f"the vehicle's {self.mode} holds its heading: the station's auto-heading is "
                                        "off" if mode_heading else "", "heading_off")
        return out

    def sample_period_s(self) -> float:
        return self.streams.sample_period_s()

    def predict(self, alloc: Allocation) -> Allocation:
        """What the vehicle applies of the loop's allocation (the telemetry reports this): the
        MANUAL_CONTROL the commands become, within the authority the gain leaves, through
        ArduSub's own mixer (``output_armed_stabilizing_vectored``: each motor clipped on its own,
        forward thrust cut under heave by MOT_FV_CPLNG_K). The commands themselves go to
        :meth:`send` unchanged. A frame the mixer model does not know: the allocation as it is."""
        if self.motor_map is None:
            return alloc
        from gcs.control.allocation import Allocation
        from gcs.link.mavlink.mixer import MotorInputs, vectored

        n = self._normalise(None, alloc.commands)
        self._normalised = (alloc.commands, n)  # send() gets the same commands this tick
        frac = np.asarray(self.authority.fraction())
        reached = np.clip(n, -frac, frac)
        inputs = MotorInputs(roll=0.0, pitch=0.0, yaw=reached[3], thr01=0.5 - 0.5 * reached[2],
                             forward=reached[0], lateral=reached[1])
        # MOT_n_DIRECTION makes each motor push the way its factor says on a vehicle set up
        # right: the prediction takes the frame as built, only the coupling from the parameters
        out = vectored(inputs, {"MOT_FV_CPLNG_K": self.params.get("MOT_FV_CPLNG_K", 1.0)})
        forces = self.motor_map.thruster_forces(out)
        sat = np.zeros(6, dtype=bool)
        sat[self.motor_map.index] = np.abs(out) >= 1.0 - 1e-9
        if np.any(np.abs(n - reached) > 1e-9):  # beyond the gain's authority: the stick is full
            sat |= np.abs(alloc.commands) > 0.0
        return Allocation(forces=forces, commands=alloc.commands, tau_applied=self.T @ forces, saturated=sat)

    def holds(self) -> dict[str, str]:
        """Which loop holds which axis: the vehicle's own mode, or the station (its auto modes)."""
        vehicle_depth = self.mode in ("ALT_HOLD", "SURFACE")
        vehicle_heading = self.mode in ("ALT_HOLD", "STABILIZE", "SURFACE")
        return {"depth": "vehicle" if vehicle_depth else "station", "heading": "vehicle" if vehicle_heading
                else "station", "attitude": "vehicle" if self.mode in ("ALT_HOLD", "STABILIZE") else "none"}

    def heading_held_by_vehicle(self) -> str | None:
        if self.holds()["heading"] == "vehicle":
            return (f"the vehicle is in {self.mode}: its own autopilot holds heading (the pilot's yaw is a rate "
                    "there); set the vehicle mode to MANUAL to use the station's auto-heading")
        return None

    def auto_refusal(self, axis: str) -> str | None:
        """Why the station's auto mode on ``axis`` may not engage on this vehicle now."""
        return self.authority.refusal(axis)

    # --- views -------------------------------------------------------------------------------
    def latency(self) -> dict[str, Any]:
        """Percentiles of the kept latencies, recomputed at most every LATENCY_EVERY_S: the status
        that shows them is built on the loop's thread four times a second, and sorting 20,000
        samples each time would cost it about 1.6 ms."""
        now = self.clock()
        cached = self._latency_view
        if cached is not None and now - cached[0] < LATENCY_EVERY_S:
            return cached[1]
        a = np.fromiter(self._latency, float, len(self._latency)) * 1e3
        pct = (lambda q: round(float(np.percentile(a, q)), 3)) if a.size else (lambda q: None)
        view = {"n": int(a.size), "p50_ms": pct(50), "p99_ms": pct(99),
                "max_ms": round(float(a.max()), 3) if a.size else None}
        self._latency_view = (now, view)
        return view

    def health(self) -> dict[str, Any]:
        conn = self._conn
        parser = conn.mav if conn is not None else None
        now = self.clock()
        frame = self.params.get("FRAME_CONFIG")
        with self._lock:
            n_att, latest = self.attitude_msgs, self._latest
        return {
            "url": str(self.url),
            "connected": conn is not None,
            "problem": self.problem,
            "system_id": self.target,
            "autopilot": None if self.autopilot is None else mav.enums["MAV_AUTOPILOT"][self.autopilot].name,
            "firmware": self.firmware,
            "frame": None if frame is None else ardusub.FRAMES.get(int(frame), str(int(frame))),
            "mode": self.mode,
            "vehicle_armed": self.vehicle_armed,
            "params": {"received": len(self.params), "count": self.param_count, "state": self._param_state,
                       **{k: self.params[k] for k in WATCHED_PARAMS if k in self.params}},
            "streams": {"method": self.stream_method, "acks": dict(self.stream_acks)},
            "depth_source": self.depth_source,
            "surface_pressure_pa": self.depth.surface_pressure_pa,
            "surface_from": self.depth.surface_from,
            "water_baro": self.depth.instance,
            "depth_disagreement_m": None if not math.isfinite(self.depth.disagreement_m)
            else round(self.depth.disagreement_m, 3),
            "holds": self.holds(),
            "authority": self.authority.view(),
            "authority_request": self.authority_request,
            "measured_streams": self.streams.view(),
            "sample_period_ms": round(1e3 * self.streams.sample_period_s(), 1),
            "stream_reasserts": self.streams.total_overrides,
            "other_drivers": self.drivers.view(now),
            "station_sysid": self.own[0],
            "param_lists_asked": self.param_lists_asked,
            "foreign_param_lists": self.foreign_lists,
            "autopilot_depth_m": (self.depth.autopilot_depth_m if math.isfinite(self.depth.autopilot_depth_m)
                                  else None),
            "heartbeat_age_s": None if math.isinf(self._hb_rx) else round(now - self._hb_rx, 3),
            "attitude_msgs": n_att,
            "attitude_t": None if latest is None else latest.t,
            "attitude_gap_max_ms": round(1e3 * self.attitude_gap[0], 1), "attitude_gap_at_t": self.attitude_gap[1],
            "manual_control_sent": self.manual_sent,
            "stale_periods": self.stale_periods,
            "latency": self.latency(),
            "other_systems": {str(k): v for k, v in self.others.items()},
            "parser": None if parser is None else {
                "packets": parser.total_packets_received, "bytes": parser.total_bytes_received,
                "errors": parser.total_receive_errors},
            "seq_lost": 0 if conn is None else conn.mav_loss,
            "datagrams_cut": self.datagrams_cut,
            "rescans": self.rescans,
            "unverified": self.unverified,
            "connects": self.connects,
            "losses": self.losses,
            "io_realtime": self.io_realtime,
        }
