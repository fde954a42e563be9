"""A trajectory is checked and built where it is received, not on the control loop.

The largest legal ``POST /trajectory`` (about 20,000 waypoints under the API's body limit) used to
be checked waypoint by waypoint on the loop's own thread (about 10 µs each: 200 ms, ten missed
periods at 50 Hz). Now the command turns it into arrays where it is made, and what the loop does
with it never walks the waypoints in Python.
"""

import json
import pickle

import numpy as np
import pytest

from gcs.control import reference
from gcs.flight import commands as cmd
from gcs.flight.core import CommandError, StationCore
from gcs.offline.bench.loop import largest_trajectory
from sim.errors import RangeError


def test_the_loop_takes_the_largest_legal_trajectory_without_a_pass_over_its_waypoints(l2rov, monkeypatch):
    body, n = largest_trajectory()
    assert n > 15_000
    pts = json.loads(body)["depth_m"]
    c = cmd.SetTrajectory(depth_m=pts)  # the server's side: checked into an (n, 2) array
    assert isinstance(c.depth_m, np.ndarray) and c.depth_m.shape == (n, 2)
    crossed = pickle.loads(pickle.dumps(c))  # to the control process: the array as it is
    assert isinstance(crossed.depth_m, np.ndarray) and np.array_equal(crossed.depth_m, c.depth_m)

    def per_waypoint(*a, **k):
        raise AssertionError("the loop walked the waypoints")

    core = StationCore(l2rov)
    core.set_setpoint(depth_m=0.3)
    monkeypatch.setattr(reference, "waypoint_array", per_waypoint)
    monkeypatch.setattr(reference.MinJerkTrajectory, "__init__", per_waypoint)
    core.set_trajectory(depth_m=crossed.depth_m)
    ref = core.depth_ref
    # it starts from the present reference (0.3 m at t = 0) and passes through the waypoints
    assert ref.sample(0.0).pos == pytest.approx(0.3) and ref.duration == pytest.approx(pts[-1][0])
    assert ref.sample(pts[100][0]).pos == pytest.approx(pts[100][1])
    # published by the loop as the array itself (no list of twenty thousand built there), and
    # recorded as it was sent once the server makes it JSON
    assert crossed.args()["depth_m"] is crossed.depth_m
    from gcs.recording.schemas import jsonable

    assert jsonable(crossed.args())["depth_m"] == [[float(t), float(v)] for t, v in pts]


def test_a_wrong_waypoint_is_named_where_the_trajectory_is_received():
    with pytest.raises(RangeError, match=r"depth_m\[2\]\[1\] = nan is not a finite number"):
        cmd.SetTrajectory(depth_m=[[0, 0.1], [1, 0.2], [2, float("nan")]])
    with pytest.raises(RangeError, match=r"depth_m\[1\]\.t = 0 must be greater than the previous time 0"):
        cmd.SetTrajectory(depth_m=[[0, 0.1], [0, 0.2]])


def test_the_depth_limit_is_checked_on_the_loop_in_one_step(l2rov):
    core = StationCore(l2rov, max_depth_m=1.0)
    c = cmd.SetTrajectory(depth_m=[[0, 0.5], [5, 0.9], [9, 1.2], [12, 0.8]])
    with pytest.raises(CommandError, match=r"depth_m\[2\]\[1\] = 1.2 is outside the allowed range \[0.0, 1.0\] m"):
        core.set_trajectory(depth_m=c.depth_m)


def test_a_model_overlay_is_laid_over_the_vehicle_where_the_command_is_made(l2rov, monkeypatch):
    from types import SimpleNamespace

    from gcs.identify import command as idc

    overlay = {"heave": {"inertia": {"value": 31.5}, "net_buoyancy": {"value": 2.0}},
               "yaw": {"time_constant": {"value": 0.12}}}
    c = pickle.loads(pickle.dumps(cmd.SetModel.over(l2rov, overlay)))  # built, then crossed over
    with pytest.raises(RangeError) as bad:  # an overlay that does not fit is refused there too
        cmd.SetModel.over(l2rov, {"heave": {"mass": {"value": 1.0}}})
    assert bad.value.field.startswith("heave")

    def again(*a, **k):
        raise AssertionError("the loop built the model")

    monkeypatch.setattr(idc, "apply_overlay", again)
    monkeypatch.setattr(idc, "model_state", again)
    core = StationCore(l2rov)
    f = SimpleNamespace(core=core, vehicle=l2rov)
    c.apply(f)
    # the overlay's heave inertia is the model's M[2, 2]; the yaw time constant leads its feed-forward
    assert core.model.M[2, 2] == pytest.approx(31.5)
    assert core.ff_lead_s[5] == pytest.approx(0.12) and core.ff_lead_s[2] == 0.0
    assert f.model_view["parameters"]["heave"]["inertia"]["value"] == pytest.approx(31.5)
    assert f.model_overlay == overlay and c.args() == {"overlay": overlay}
