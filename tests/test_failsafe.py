"""Each failsafe triggered from the simulator on a stepped clock, with its timing and action.

The station is the real one (core, loop tick, failsafes, alarms, events) over the simulator
link; the test owns the clock and ticks the loop itself, so "after exactly 3 periods" is an
exact statement about ticks. Faults come from :class:`gcs.devices.board.Faults`, the same injector the
virtual vehicle uses.
"""

import asyncio
import math
import threading
import time
from collections import deque

import numpy as np
import pytest

from gcs.control.reference import Setpoint
from gcs.devices.board import NO_FAULTS, Faults
from gcs.flight.core import StationCore
from gcs.flight.failsafe import FailsafeConfig, FailsafeMonitor, LoopWatchdog, Vitals
from gcs.flight.loop import ControlLoop
from gcs.link.sim_link import SimLink
from gcs.server.station import Station
from gcs.shared.clock import SteppedClock, WallClock
from sim.environment import Environment
from sim.errors import RangeError

DT = 0.05
HEAVE_MAX_N = 3 * 21.6  # three vertical thrusters


class FaultyLink:
    """The simulator link with vehicle-side faults, a switch to go silent, and a record of
    what was sent."""

    kind = "sim"
    simulated = True

    def __init__(self, vehicle, faults=NO_FAULTS, edit=None, **sim_kw):
        self.inner = SimLink(vehicle, DT, **sim_kw)
        self.faults = faults
        self.edit = edit
        self.ok = True
        self.silent = False  # True: read() keeps returning the last sample (no new frame)
        self.none = False  # True: read() returns None
        self.sent: list[np.ndarray] = []
        self.neutrals: list[str] = []  # thread names that called neutral()
        self._last = None
        self.problem = None
        self.notes = deque()

    def health(self):
        return {}

    @property
    def environment(self):
        return self.inner.environment

    def set_environment(self, env):
        self.inner.set_environment(env)

    def read(self):
        if self.none:
            return None
        if not self.silent:
            s = self.faults.apply(self.inner.read())
            self._last = self.edit(s) if self.edit else s
        return self._last

    def send(self, commands):
        self.sent.append(np.array(commands, dtype=float))
        self.inner.send(commands)

    def neutral(self):
        self.neutrals.append(threading.current_thread().name)
        self.inner.neutral()

    def close(self):
        pass

    @property
    def sim(self):
        return self.inner.sim


def make(vehicle, faults=NO_FAULTS, edit=None, initial_depth_m=0.0, **config):
    clock = SteppedClock()
    link = FaultyLink(vehicle, faults, edit, initial_depth_m=initial_depth_m, noise=False)
    st = Station(vehicle, link=link, clock=clock, failsafe=FailsafeConfig(**config))
    return st, clock, link


def tick(st, clock, n=1):
    """n control periods: the clock jumps to each deadline, then the loop ticks."""
    tel = None
    for _ in range(n):
        clock.advance(DT)
        tel = st.loop.tick()
    return tel


def codes(st):
    return [e["code"] for e in st.events]


def alarm(st, code):
    return next((a for a in st.alarms.active() if a.code == code), None)


# --- vehicle link lost ---------------------------------------------------------------------


@pytest.mark.parametrize("how", ["silent", "none"])
def test_link_lost_after_exactly_three_periods_then_resumes_holding_the_present_depth(l2rov, how):
    st, clock, link = make(l2rov, initial_depth_m=0.4)
    tick(st, clock, 10)
    st.core.arm()
    st.core.set_modes(auto_depth=True, auto_heading=True)
    tick(st, clock, 10)
    assert st.status()["link"] == {"kind": "sim", "ok": True}
    setattr(link, how, True)
    t_last = clock.now()  # the newest frame arrived at the previous tick
    for k in (1, 2):
        tick(st, clock)
        assert "link_lost" not in st.alarms, f"lost after {k} periods"
        assert st.status()["link"]["ok"] is True
    n_sent = len(link.sent)
    tick(st, clock)  # the third period without a new frame
    assert alarm(st, "link_lost").severity == "critical"
    assert st.status()["link"]["ok"] is False
    lost = next(e for e in st.events if e["code"] == "link_lost")
    assert lost["station_time"] == pytest.approx(t_last + 3 * DT, abs=1e-9)
    assert np.all(link.sent[n_sent] == 0.0), "neutral while the link is down"
    # suspended, not forgotten
    tick(st, clock, 20)
    assert all(np.all(c == 0.0) for c in link.sent[n_sent:])
    assert st.core.auto_depth and st.core.auto_heading
    assert st.status()["failsafe"]["suspended"] == {"auto_depth": True, "auto_heading": True}
    # the vehicle rose meanwhile (positive buoyancy, no thrust); on return it holds that depth
    link.inner.sim.step(np.zeros(6), 2.0)
    setattr(link, how, False)
    tel = tick(st, clock)
    assert "link_lost" not in st.alarms and "link_restored" in codes(st)
    assert tel.depth_ref_m == pytest.approx(tel.depth_m, abs=1e-9)
    assert tel.depth_m < 0.35
    assert tel.auto_depth and tel.auto_heading


def test_a_link_that_reports_itself_down_is_lost_at_once(l2rov):
    st, clock, link = make(l2rov)
    tick(st, clock, 5)
    link.ok = False
    link.problem = "serial port /dev/x lost: the device went away"
    tick(st, clock)
    a = alarm(st, "link_lost")
    assert a and "the device went away" in a.message


# --- pilot input stale ---------------------------------------------------------------------


def test_stale_pilot_input_is_neutral_at_once_and_raises_an_alarm(l2rov):
    st, clock, link = make(l2rov, initial_depth_m=0.5)
    tick(st, clock, 20)  # t = 1.00
    st.core.arm()
    st.core.set_pilot_input(clock.now() + 0.02, surge=1.0, yaw=0.5)  # input at t = 1.02
    tel = tick(st, clock, 10)  # t = 1.50: 0.48 s old, still live
    assert tel.tau_surge_n > 0 and tel.tau_yaw_nm > 0
    assert "pilot_input_stale" not in st.alarms
    tel = tick(st, clock)  # t = 1.55: 0.53 s old
    assert tel.tau_surge_n == 0.0 and tel.tau_yaw_nm == 0.0
    assert np.all(link.sent[-1] == 0.0), "the last command is never held"
    assert alarm(st, "pilot_input_stale")
    assert codes(st).count("pilot_input_stale") == 1
    st.core.set_pilot_input(clock.now(), surge=0.0)  # an explicit neutral is not stale
    tick(st, clock, 20)
    assert "pilot_input_stale" not in st.alarms


# --- no pilot connected --------------------------------------------------------------------


@pytest.mark.parametrize("action", ["hold", "warn", "surface", "disarm"])
def test_pilot_gone_for_exactly_five_seconds_takes_the_configured_action(l2rov, action):
    st, clock, link = make(l2rov, initial_depth_m=0.6, pilot_lost_action=action)
    link.inner.set_environment(Environment(buoyancy_n=-l2rov.net_buoyancy_n))  # stays at 0.6 m
    st.lease.connect("ws-1", "pilot ws-1")
    tick(st, clock, 4)
    st.core.arm()
    tick(st, clock, 4)
    st.lease.release("ws-1")
    tick(st, clock)
    t_gone = clock.now()  # the first tick without a pilot starts the count
    tick(st, clock, 99)  # t_gone + 4.95 s
    assert "pilot_lost" not in codes(st)
    assert st.core.armed and not st.core.auto_depth
    tel = tick(st, clock)  # t_gone + 5.00 s
    ev = next(e for e in st.events if e["code"] == "pilot_lost")
    assert ev["station_time"] == pytest.approx(t_gone + 5.0, abs=1e-9)
    assert alarm(st, "pilot_lost")
    if action == "hold":
        assert tel.auto_depth and tel.auto_heading
        assert tel.depth_ref_m == pytest.approx(st.core.depth_filter.z, abs=0.01)
    elif action == "warn":
        assert st.core.armed and not tel.auto_depth and not tel.auto_heading
    elif action == "surface":
        assert st.core.surfacing and tel.tau_heave_n == pytest.approx(-0.5 * HEAVE_MAX_N)
    else:
        assert not st.core.armed and np.all(link.sent[-1] == 0.0)
    st.lease.connect("ws-2", "pilot ws-2")
    tick(st, clock)
    assert "pilot_lost" not in st.alarms and "pilot_back" in codes(st)


def test_pilot_gone_needs_a_pilot_seen_first_and_the_vehicle_armed(l2rov):
    st, clock, _ = make(l2rov)
    st.core.arm()
    tick(st, clock, 200)  # nobody ever held control: nothing happens
    assert "pilot_lost" not in codes(st)
    st.lease.connect("a", "pilot a")
    tick(st, clock)
    st.lease.release("a")
    st.core.disarm()
    tick(st, clock, 200)  # disarmed: the timer does not run
    st.core.arm()
    tick(st, clock, 100)
    assert "pilot_lost" not in codes(st)
    tick(st, clock)  # 5 s after arming without a pilot
    assert "pilot_lost" in codes(st)


# --- leak, hull and battery ----------------------------------------------------------------


def test_leak_surfaces_with_a_steady_upward_thrust(l2rov):
    st, clock, link = make(l2rov, Faults(leak_after_s=1.0), initial_depth_m=0.8)
    tick(st, clock, 2)
    st.core.arm()
    st.core.set_modes(auto_depth=True, auto_heading=True)
    st.core.set_pilot_input(clock.now() + 1.0, heave=1.0)  # the pilot pushes down: overridden
    while not (tel := tick(st, clock)).t >= 1.0 - 1e-9:
        assert not st.core.surfacing
    # this tick ran on the first sample with the leak flag
    assert alarm(st, "leak").severity == "critical"
    assert {"leak", "surfacing"} <= set(codes(st))
    assert st.core.surfacing and not tel.auto_depth and tel.auto_heading
    assert tel.tau_heave_n == pytest.approx(-0.5 * HEAVE_MAX_N)
    cmd = link.sent[-1]
    assert np.all(cmd[:3] < 0.0), "all three vertical thrusters push up"
    depths = [tick(st, clock).depth_m for _ in range(200)]  # 10 s
    assert depths[-1] < 0.1 < depths[0]
    assert tick(st, clock).tau_heave_n == pytest.approx(0.0, abs=1e-9)  # buoyancy does the rest
    st.core.disarm()
    tick(st, clock)
    assert not st.core.surfacing


def test_battery_sag_warns_after_the_hold_time_and_can_surface(l2rov):
    # 48 V falling 2 V/s: below 42 V from t = 3 s; the action follows 1 s later
    st, clock, link = make(l2rov, Faults(battery_sag_vps=2.0), battery_action="surface")
    tick(st, clock, 2)
    st.core.arm()
    crossed = None
    while "battery_low" not in codes(st):
        tick(st, clock)
        if crossed is None and link._last.battery_v < 42.0:
            crossed = clock.now()
    ev = next(e for e in st.events if e["code"] == "battery_low")
    assert ev["station_time"] == pytest.approx(crossed + 1.0, abs=1e-9)
    assert alarm(st, "battery_low").severity == "critical"
    assert st.core.surfacing


@pytest.mark.parametrize("field, value, code, action", [
    ("internal_pressure_pa", 120_000.0, "internal_pressure_high", "surface"),
    ("internal_temp_c", 70.0, "internal_temp_high", "warn"),
])
def test_hull_thresholds_take_their_default_action(l2rov, field, value, code, action):
    import dataclasses

    hot = {"on": False}
    st, clock, _ = make(l2rov, edit=lambda s: dataclasses.replace(s, **{field: value}) if hot["on"] else s)
    st.core.arm()
    tick(st, clock, 5)
    hot["on"] = True
    t0 = clock.now() + DT
    tick(st, clock, 20)  # 0.95 s past the threshold
    assert code not in st.alarms
    tick(st, clock)
    ev = next(e for e in st.events if e["code"] == code)
    assert ev["station_time"] == pytest.approx(t0 + 1.0, abs=1e-9)
    assert st.core.surfacing is (action == "surface")
    hot["on"] = False
    tick(st, clock, 21)
    assert code not in st.alarms


# --- depth sensor stale --------------------------------------------------------------------


def test_depth_sensor_stale_disengages_auto_depth_after_three_periods(l2rov):
    st, clock, link = make(l2rov, Faults(depth_fails_after_s=1.0), initial_depth_m=0.5)
    tick(st, clock)
    st.core.arm()
    st.core.set_modes(auto_depth=True, auto_heading=True)
    while True:
        tick(st, clock)
        if math.isnan(link._last.depth_m):
            break
        t_good = clock.now()
    assert st.core.auto_depth
    tel = tick(st, clock)  # two periods since the last valid depth
    assert st.core.auto_depth and "depth_stale" not in st.alarms
    assert tel.depth_m == pytest.approx(0.5, abs=0.01)  # the last valid depth, held
    tel = tick(st, clock)  # three periods
    assert clock.now() == pytest.approx(t_good + 3 * DT, abs=1e-9)
    assert not st.core.auto_depth and not tel.auto_depth
    assert st.core.auto_heading, "the heading loop does not need the depth sensor"
    assert alarm(st, "depth_stale")
    assert "auto_depth_off" in codes(st)
    st.core.set_modes(auto_depth=True)  # re-engaging does not stick while the sensor is out
    tick(st, clock)
    assert not st.core.auto_depth
    assert all(math.isfinite(v) for v in tel.to_dict().values() if isinstance(v, float))


# --- maximum depth -------------------------------------------------------------------------


def test_max_depth_is_refused_for_setpoints_and_trajectories_and_clamped(l2rov):
    st, clock, _ = make(l2rov, max_depth_m=0.8, initial_depth_m=0.85)
    assert st.status()["max_depth_m"] == 0.8
    with pytest.raises(RangeError, match=r"depth_m = 1.0 is outside the allowed range \[0.0, 0.8\] m"):
        st.core.set_setpoint(depth_m=1.0)
    with pytest.raises(RangeError, match=r"depth_m\[1\]\[1\] = 0.9 is outside"):
        st.core.set_trajectory(depth_m=[[0, 0.5], [5, 0.9]])
    tick(st, clock)
    st.core.arm()
    st.core.set_modes(auto_depth=True)
    st.core.depth_ref = Setpoint(5.0)  # even a reference that got past the checks
    tel = tick(st, clock)
    assert tel.depth_ref_m == 0.8
    assert tel.tau_heave_n < 0.0, "pushes up towards the limit, never down past it"
    st.core.set_modes(auto_depth=False)
    st.core.set_pilot_input(clock.now(), heave=1.0)  # manual descent below the limit
    tel = tick(st, clock)
    assert tel.tau_heave_n == 0.0
    assert alarm(st, "max_depth")


def test_max_depth_beyond_the_vehicle_rating_is_refused(l2rov):
    with pytest.raises(RangeError, match=r"max_depth_m = 150 is outside the allowed range \(0, 100\] m"):
        Station(l2rov, clock=SteppedClock(), failsafe=FailsafeConfig(max_depth_m=150))
    with pytest.raises(RangeError, match="max_depth_m"):
        StationCore(l2rov, max_depth_m=101.0)


def test_config_names_what_it_refuses():
    with pytest.raises(RangeError, match="pilot_lost_action = 'panic' is not an action; allowed: hold, warn"):
        FailsafeConfig(pilot_lost_action="panic")
    with pytest.raises(RangeError, match=r"link_lost_periods = 0 is outside the allowed range"):
        FailsafeConfig(link_lost_periods=0)


# --- control-loop stall --------------------------------------------------------------------


class _Loop:
    last_tick_clock = -math.inf


def test_watchdog_sends_neutral_after_exactly_three_periods_of_stall():
    loop, link = _Loop(), FaultyLink.__new__(FaultyLink)
    link.neutrals = []
    link.inner = type("I", (), {"neutral": lambda self: None})()
    wd = LoopWatchdog(loop, link, stall_s=3 * DT)
    assert not wd.check(100.0), "no tick yet: the loop has not started"
    loop.last_tick_clock = 100.0
    assert not wd.check(100.0 + 3 * DT - 1e-6)
    assert wd.check(100.0 + 3 * DT) and len(link.neutrals) == 1
    assert wd.check(100.0 + 4 * DT) and len(link.neutrals) == 1
    assert wd.check(100.0 + 6 * DT) and len(link.neutrals) == 2  # repeated while it lasts
    loop.last_tick_clock = 100.0 + 6 * DT
    assert not wd.check(100.0 + 6 * DT + 0.01)
    assert wd.stalls == 1


def test_watchdog_thread_sends_neutral_while_the_event_loop_is_blocked(l2rov):
    link = FaultyLink(l2rov)
    st = Station(l2rov, link=link, clock=WallClock())
    blocked = {}

    def block(tel):
        if tel.seq == 5:
            blocked["at"] = time.monotonic()
            time.sleep(0.4)  # a blocking call on the event loop: nothing else runs

    st.loop.subscribe(block)

    async def fly():
        await st.start()
        while "loop_stall" not in codes(st):
            await asyncio.sleep(0.01)
        await st.stop()

    asyncio.run(asyncio.wait_for(fly(), 10))
    wd = st.failsafes.watchdog
    assert link.neutrals[0] == "loop-watchdog"
    # one stall, seen only after the 3 periods of the threshold; its length is the benchmark's
    assert wd.stalls == 1 and wd.longest_stall_s >= 3 * DT
    assert alarm(st, "loop_stall").severity == "critical"


def test_monitor_is_pure_and_needs_no_station(l2rov):
    """The monitor alone, fed by hand: what a unit test of a new failsafe looks like."""
    from gcs.flight.core import PilotInput
    from sim.sensors import SensorSample

    m = FailsafeMonitor(FailsafeConfig(), DT)
    v = Vitals(armed=True, auto_depth=True, auto_heading=False, surfacing=False,
               pilot=PilotInput(), pilot_connected=False)
    s = SensorSample(t=0.0, pressure_pa=0.0, depth_m=0.3, roll=0.0, pitch=0.0, yaw=0.0,
                     p=0.0, q=0.0, r=0.0, leak=True)
    d = m.update(0.0, s, v)
    assert d.sample is s and "surface" in d.actions and d.alarms["leak"][0]
    d = m.update(0.05, s, v)
    assert "surface" in d.actions  # level-triggered until the core reports surfacing
    d = m.update(0.2, s, v)
    assert d.sample is None and d.alarms["link_lost"][0]


def test_loop_without_a_guard_still_ticks(l2rov):
    loop = ControlLoop(StationCore(l2rov), SimLink(l2rov, DT), SteppedClock())
    assert loop.tick() is not None
