"""Commands as messages: applied by the loop at the start of a tick, whole or not at all, and
recorded because they were published, whatever their class."""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from typing import ClassVar

import pytest

from gcs.flight import commands as cmd
from gcs.flight.failsafe import FailsafeConfig
from gcs.recording import schemas
from gcs.server.station import Station
from gcs.shared.clock import SteppedClock
from sim.errors import RangeError
from tests.recording_files import read_dive


@dataclass(frozen=True)
class Dive(cmd.Command):
    """A command the recorder has never heard of."""

    name: ClassVar[str] = "dive_to"
    depth_m: float = 0.0

    def apply(self, f):
        f.core.set_setpoint(depth_m=self.depth_m)


def tick(st, clock, n=1):
    for _ in range(n):
        clock.advance(st.loop.period_s)
        st.loop.tick()


def test_a_new_command_is_recorded_without_touching_the_recorder(tmp_path):
    clock = SteppedClock()
    st = Station("l2rov", clock=clock, recordings=tmp_path)
    replies = []
    tick(st, clock, 2)
    st.flight.submit(cmd.Arm(), "api", replies.append)
    st.flight.submit(cmd.SetModes(auto_depth=True), "api", replies.append)
    st.flight.submit(Dive(depth_m=0.35), "api", replies.append)
    st.flight.submit(Dive(depth_m=250.0), "api", replies.append)  # refused: below the pool's floor
    assert replies == [] and not st.core.armed, "nothing applies before the next tick"
    tick(st, clock)
    assert [r[0] for r in replies] == ["ok", "ok", "ok", "error"]
    assert replies[2][2]["setpoint"]["depth_m"] == 0.35  # the state right after it
    _, kind, field, value, allowed, message = replies[3]
    # the simulated pool's floor at 1.2 m less the 0.1 m a target keeps above it
    assert (kind, field, value, allowed) == ("range", "depth_m", 250.0, "[0.0, 1.1] m")
    assert "below the floor at 1.2 m" in message
    tel = st.last_telemetry
    assert tel.armed and tel.auto_depth and tel.depth_ref_m == 0.35  # all three, in the same tick
    tick(st, clock, 3)
    st.flight.submit(cmd.Disarm(), "api")
    tick(st, clock, 2)
    asyncio.run(st.stop())
    (path,) = tmp_path.glob("*.mcap")
    recorded = [(m["command"], m["args"], m["source"]) for _, _, m in read_dive(path)["messages"][schemas.COMMANDS]]
    assert recorded == [("arm", {}, "api"), ("set_modes", {"auto_depth": True, "auto_heading": None}, "api"),
                        ("dive_to", {"depth_m": 0.35}, "api"), ("disarm", {}, "api")]


def test_a_refused_command_changes_nothing_at_all(l2rov):
    clock = SteppedClock()
    st = Station(l2rov, clock=clock)
    tick(st, clock, 2)
    before = st.flight.state()
    out = []
    # the depth is valid, the heading is not: neither is applied
    st.flight.submit(cmd.SetSetpoint(depth_m=0.5, yaw_deg=400.0), "api", out.append)
    # a trajectory is checked where it is made (the server), before it reaches the loop
    with pytest.raises(RangeError) as e:
        cmd.SetTrajectory(depth_m=[[0, 0.2], [5, 0.4]], yaw_deg=[[0, 0], [0, 5]])
    assert (e.value.field, e.value.value) == ("yaw_deg", [[0, 0], [0, 5]])
    tick(st, clock)
    assert [r[:4] for r in out] == [("error", "range", "yaw_deg", 400.0)]
    assert st.flight.state()["setpoint"] == before["setpoint"]
    assert st.flight.state()["trajectory"]["depth_m"] is None


def test_failsafe_actions_are_commands_with_their_source(l2rov):
    clock = SteppedClock()
    st = Station(l2rov, clock=clock, failsafe=FailsafeConfig(pilot_lost_s=0.5, pilot_lost_action="disarm"))
    seen = []
    st.bus.subscribe("command", seen.append)
    st.lease.connect("ws-1", "pilot")
    tick(st, clock)
    st.flight.submit(cmd.Arm(), "api")
    tick(st, clock, 2)
    st.lease.release("ws-1")
    tick(st, clock, 12)
    # the link coming up re-holds, the pilot's absence disarms: both through the command path
    assert [(c.name, c.source) for c in seen] == [("rehold", "failsafe"), ("arm", "api"), ("disarm", "failsafe")]
    assert not st.core.armed
