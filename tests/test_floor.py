"""Depth targets above the known floor, and the warning for a vehicle pushing on it."""

from __future__ import annotations

import math

import pytest

from gcs.flight import commands as cmd
from gcs.flight.core import CommandError, StationCore
from gcs.flight.failsafe.floor import FloorContact
from gcs.server.station import Station
from gcs.shared.clock import SteppedClock


def test_targets_stop_a_margin_above_the_floor_and_the_limit_is_named(l2rov):
    core = StationCore(l2rov, max_depth_m=2.0)
    core.set_setpoint(depth_m=1.9)  # no floor known (a real vehicle): the depth limit only
    with pytest.raises(CommandError, match=r"depth_m = 2.5 is outside the allowed range \[0.0, 2.0\] m: deeper "
                                           r"than the station's depth limit \(--max-depth"):
        core.set_setpoint(depth_m=2.5)
    core.floor_depth_m = 1.2  # the simulated pool: 1.2 - 0.1 = 1.1 m at most
    assert core.deepest_target_m == pytest.approx(1.1)
    core.set_setpoint(depth_m=1.1)
    with pytest.raises(CommandError) as info:
        core.set_setpoint(depth_m=2.0)
    e = info.value
    assert (e.field, e.value, e.allowed) == ("depth_m", 2.0, "[0.0, 1.1] m")
    assert str(e) == ("depth_m = 2.0 is outside the allowed range [0.0, 1.1] m: below the floor at 1.2 m "
                      "(targets stay 0.1 m above it)")
    assert core.depth_ref.sample(0).pos == 1.1  # the refused target changed nothing
    with pytest.raises(CommandError, match=r"depth_m\[1\]\[1\] = 1.15 is outside .* below the floor"):
        core.set_trajectory(depth_m=[[0, 0.5], [5, 1.15]])
    with pytest.raises(CommandError, match=r"not a finite number"):
        core.set_setpoint(depth_m=math.nan)


def test_floor_contact_needs_the_floor_the_push_and_a_second():
    f = FloorContact()
    # 1.19 m on a 1.2 m floor (within 3 cm), 20 N down: a warning after 1 s of vehicle time
    assert [f.update(t, 1.19, 20.0, 1.2, True) for t in (0.0, 0.5, 0.95, 1.0)] == [False, False, False, True]
    assert f.message(1.2) == "pushing on the floor at 1.2 m: 20 N down"
    assert f.update(1.05, 1.19, 1.5, 1.2, True) is False  # 1.5 N: resting, not pushing; cleared at once
    assert f.update(2.0, 1.19, 20.0, 1.2, True) is False  # the second starts again
    assert f.update(3.0, 1.16, 20.0, 1.2, True) is False  # 4 cm above it: not on it
    assert f.update(3.0, 1.19, 20.0, None, True) is False  # no known floor
    assert f.update(3.0, 1.19, 20.0, 1.2, False) is False  # disarmed: nothing pushes


def test_a_vehicle_driven_onto_the_pool_floor_raises_floor_contact(tmp_path):
    """The simulator's pool (floor at 1.2 m): heave held full down on the stick for 8 s puts the
    vehicle on the floor pushing; the warning rises (with its event) and clears when the stick
    is let go."""
    clock = SteppedClock()
    st = Station("l2rov", clock=clock, recordings=tmp_path, initial_depth_m=1.0)
    loop = st.flight.loop

    def ticks(n):
        for _ in range(n):
            clock.advance(loop.period_s)
            st.flight.loop.tick()

    ticks(2)
    st.flight.apply_now(cmd.Arm(), source="test")
    for _ in range(160):  # 8 s at 20 Hz, the stick fresh every tick
        st.flight.apply_now(cmd.PilotInput(heave=1.0), source="test")
        ticks(1)
    assert st.last_telemetry.depth_m > 1.17
    assert "floor_contact" in st.flight.alarms
    ev = [e for e in st.events if e["code"] == "floor_contact"]
    assert len(ev) == 1 and ev[0]["message"].startswith("pushing on the floor at 1.2 m: ")
    for _ in range(20):
        st.flight.apply_now(cmd.PilotInput(heave=0.0), source="test")
        ticks(1)
    assert "floor_contact" not in st.flight.alarms
