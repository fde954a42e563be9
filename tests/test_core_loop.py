"""The control tick and the loop on a stepped clock: exact deadlines, staleness, bumpless modes."""

import asyncio
import math

import numpy as np
import pytest

from gcs.flight.core import CommandError, StationCore
from gcs.flight.loop import ControlLoop
from gcs.link.sim_link import SimLink
from gcs.server.hub import TelemetryHub
from gcs.shared.clock import SteppedClock
from sim.sensors import SensorSample


def sample(t=0.0, depth=0.5, yaw=0.0):
    return SensorSample(t=t, pressure_pa=0.0, depth_m=depth, roll=0.0, pitch=0.0, yaw=yaw,
                        p=0.0, q=0.0, r=0.0)


def test_pilot_input_goes_neutral_after_half_a_second(l2rov):
    core = StationCore(l2rov)
    core.arm()
    core.set_pilot_input(now=10.0, heave=1.0, yaw=-0.5)
    _, tel = core.tick(sample(0.0), now=10.49)
    assert tel.tau_heave_n == pytest.approx(64.8)  # three vertical thrusters at 21.6 N
    assert tel.tau_yaw_nm == pytest.approx(-0.5 * 8.64)
    _, tel = core.tick(sample(0.05), now=10.51)
    assert tel.tau_heave_n == 0.0 and tel.tau_yaw_nm == 0.0


def test_disarmed_means_zero_commands(l2rov):
    core = StationCore(l2rov)
    core.set_modes(auto_depth=True, auto_heading=True)
    core.set_pilot_input(now=0.0, surge=1.0)
    cmd, tel = core.tick(sample(0.0, depth=0.3), now=0.0)
    assert np.all(cmd == 0.0) and tel.thrust_n == (0.0,) * 6


def test_engaging_auto_depth_holds_the_present_depth(l2rov):
    core = StationCore(l2rov)
    core.arm()
    core.tick(sample(0.0, depth=0.42, yaw=math.radians(33)), now=0.0)
    core.set_modes(auto_depth=True, auto_heading=True)
    _, tel = core.tick(sample(0.05, depth=0.42, yaw=math.radians(33)), now=0.05)
    assert tel.depth_ref_m == pytest.approx(0.42)
    assert tel.yaw_ref_deg == pytest.approx(33.0)
    # on target and at rest, NLPD+ gives only the buoyancy compensation: +9 N down
    assert tel.tau_heave_n == pytest.approx(9.0, abs=1e-9)


def test_trajectory_starting_later_moves_from_the_present_reference(l2rov):
    core = StationCore(l2rov)
    core.tick(sample(100.0, depth=0.3), now=0.0)
    core.set_setpoint(depth_m=0.3)
    core.set_trajectory(depth_m=[[4.0, 0.7]])
    assert core.depth_ref.sample(100.0).pos == pytest.approx(0.3)
    assert core.depth_ref.sample(102.0).pos == pytest.approx(0.5)
    assert core.depth_ref.sample(104.0).pos == pytest.approx(0.7)
    assert core.trajectory_active()


def test_commands_are_validated_before_anything_changes(l2rov):
    core = StationCore(l2rov)
    core.set_setpoint(depth_m=0.4)
    deeper = r"depth_m\[1\]\[1\] = 120.0 is outside the allowed range \[0.0, 100.0\] m: deeper than"
    with pytest.raises(CommandError, match=deeper):
        core.set_trajectory(depth_m=[[0, 0.5], [5, 120]], yaw_deg=[[0, 10]])
    assert core.depth_ref.sample(0).pos == 0.4 and core.yaw_ref.sample(0).pos == 0.0
    with pytest.raises(CommandError, match="heave = 1.5 is outside the allowed range"):
        core.set_pilot_input(now=0.0, heave=1.5)


def run(coro):
    return asyncio.run(coro)


def test_loop_keeps_exact_deadlines_without_drift(l2rov):
    clock = SteppedClock(start=1000.0)
    core = StationCore(l2rov)
    loop = ControlLoop(core, SimLink(l2rov, 0.02), clock, rate_hz=50.0)
    stamps = []
    loop.subscribe(lambda tel: stamps.append(clock.now()))
    run(loop.run(max_ticks=500))
    expected = 1000.0 + 0.02 * np.arange(1, 501)
    assert np.allclose(stamps, expected, atol=1e-9, rtol=0)
    assert loop.stats.overruns == 0 and max(loop.stats.jitter_s) == 0.0


def test_time_scale_runs_the_world_faster(l2rov):
    clock = SteppedClock()
    core = StationCore(l2rov)
    loop = ControlLoop(core, SimLink(l2rov, 0.05), clock, rate_hz=20.0, time_scale=10.0)
    run(loop.run(max_ticks=200))
    assert clock.now() == pytest.approx(1.0)  # 200 ticks of 5 ms wall
    assert core.t == pytest.approx(199 * 0.05)  # the last tick read the sample at 9.95 s


def test_overruns_are_counted_and_the_schedule_recovers(l2rov):
    clock = SteppedClock()
    core = StationCore(l2rov)
    loop = ControlLoop(core, SimLink(l2rov, 0.05), clock, rate_hz=20.0)
    n = {"k": 0}

    def slow(tel):
        n["k"] += 1
        if n["k"] == 10:
            clock.advance(0.12)  # this tick takes 120 ms: the next two deadlines pass

    loop.subscribe(slow)
    stamps = []
    loop.subscribe(lambda tel: stamps.append(clock.now()))
    run(loop.run(max_ticks=20))
    assert loop.stats.overruns == 1
    assert loop.stats.missed == 1
    # after the late tick the loop does not try to catch up with a burst: it is back on the
    # original 50 ms grid
    later = np.array(stamps[11:])
    assert np.allclose((later / 0.05) - np.round(later / 0.05), 0, atol=1e-9)


def test_rate_outside_range_is_refused(l2rov):
    with pytest.raises(ValueError, match=r"rate = 5 is outside the allowed range \[10, 100\] Hz"):
        ControlLoop(StationCore(l2rov), SimLink(l2rov, 0.2), SteppedClock(), rate_hz=5)


def test_hub_drops_oldest_for_a_full_queue_and_decimates():
    async def go():
        hub = TelemetryHub(maxsize=3)
        slow = hub.subscribe()
        fast = hub.subscribe()
        fast.min_interval_s = 0.2
        for k in range(10):
            hub.publish(k * 0.05, f"m{k}")
        got = [slow.queue.get_nowait() for _ in range(slow.queue.qsize())]
        dec = [fast.queue.get_nowait() for _ in range(fast.queue.qsize())]
        return got, slow.dropped, dec

    got, dropped, dec = run(go())
    assert got == ["m7", "m8", "m9"] and dropped == 7
    assert dec == ["m0", "m4", "m8"]


def test_telemetry_dict_carries_every_field_once(l2rov):
    import dataclasses

    from gcs.shared.telemetry import FIELDS

    _, tel = StationCore(l2rov).tick(sample(0.0, depth=0.3), now=0.0)
    d = tel.to_dict()
    assert list(d) == list(FIELDS)
    expected = dataclasses.asdict(tel)
    expected["thrust_n"] = list(tel.thrust_n)
    assert d == expected and isinstance(d["thrust_n"], list)
