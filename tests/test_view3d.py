"""Tests for the viser 3D view: the frame conversion, the effort colours, and a real server."""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable, Iterator

import httpx
import numpy as np
import pytest
from viser import transforms as vtf

from gcs.server.view3d import (
    EFFORT_NEGATIVE_RGB,
    EFFORT_POSITIVE_RGB,
    EFFORT_ZERO_RGB,
    VehicleView,
    ViewGeometry,
    effort_color,
    ned_to_viser_pose,
)

LIMIT_N = 21.6

# L2ROV, as in sim/vehicles/l2rov.toml.
L2ROV = ViewGeometry(
    hull_size_m=(0.75, 0.55, 0.45),
    thruster_positions_m=(
        (0.30, 0.0, 0.0),
        (-0.15, -0.22, 0.0),
        (-0.15, 0.22, 0.0),
        (0.0, -0.20, 0.0),
        (0.0, 0.20, 0.0),
        (0.0, 0.0, 0.0),
    ),
    thruster_directions=(
        (0.0, 0.0, 1.0),
        (0.0, 0.0, 1.0),
        (0.0, 0.0, 1.0),
        (1.0, 0.0, 0.0),
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
    ),
    thruster_limits_n=(LIMIT_N,) * 6,
)

S45 = math.sqrt(0.5)


def rotate(wxyz, v) -> np.ndarray:
    """Rotate ``v`` with viser's own quaternion code, so the test checks what viser will draw."""
    return vtf.SO3(np.asarray(wxyz, dtype=float)) @ np.asarray(v, dtype=float)


def same_rotation(q1, q2) -> bool:
    """Quaternions q and -q are the same rotation."""
    a, b = np.asarray(q1), np.asarray(q2)
    return bool(np.allclose(a, b, atol=1e-9) or np.allclose(a, -b, atol=1e-9))


def wait_for(pred: Callable[[], bool], timeout: float = 3.0, what: str = "condition") -> None:
    """Poll ``pred`` until true; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.005)


def sample(**kw) -> dict:
    s = {
        "depth_m": 0.0,
        "yaw_deg": 0.0,
        "roll_deg": 0.0,
        "pitch_deg": 0.0,
        "depth_ref_m": 0.0,
        "yaw_ref_deg": 0.0,
        "thrust_n": [0.0] * 6,
    }
    s.update(kw)
    return s


# --------------------------------------------------------------------------- ned_to_viser_pose


def test_identity_pose():
    pos, wxyz = ned_to_viser_pose(0, 0, 0, 0, 0, 0)
    assert pos == (0.0, 0.0, 0.0)
    assert np.allclose(wxyz, (1, 0, 0, 0))


def test_position_mapping():
    # Depth 0.5 m is 0.5 m below the surface: viser z = -0.5. East maps to -y.
    pos, _ = ned_to_viser_pose(0, 0, 0.5, 0, 0, 0)
    assert np.allclose(pos, (0, 0, -0.5))
    pos, _ = ned_to_viser_pose(1.0, 2.0, 0.5, 0, 0, 0)
    assert np.allclose(pos, (1.0, -2.0, -0.5))


def test_yaw_90_points_nose_east():
    _, wxyz = ned_to_viser_pose(0, 0, 0, 0, 0, math.radians(90))
    # Hand-worked: NED quaternion (cos45, 0, 0, sin45); y and z negate in viser.
    assert np.allclose(wxyz, (S45, 0, 0, -S45))
    # East is viser -y.
    assert np.allclose(rotate(wxyz, (1, 0, 0)), (0, -1, 0), atol=1e-12)


def test_yaw_minus_90_points_nose_west():
    _, wxyz = ned_to_viser_pose(0, 0, 0, 0, 0, math.radians(-90))
    assert np.allclose(rotate(wxyz, (1, 0, 0)), (0, 1, 0), atol=1e-12)


def test_positive_pitch_raises_nose():
    _, wxyz = ned_to_viser_pose(0, 0, 0, 0, math.radians(30), 0)
    c, s = math.cos(math.radians(15)), math.sin(math.radians(15))
    assert np.allclose(wxyz, (c, 0, -s, 0))
    nose = rotate(wxyz, (1, 0, 0))
    assert np.allclose(nose, (math.cos(math.radians(30)), 0, 0.5))
    assert nose[2] > 0


def test_positive_roll_dips_starboard():
    # Body starboard (+y FRD) is viser-body -y; roll +90 deg must send it straight down.
    _, wxyz = ned_to_viser_pose(0, 0, 0, math.radians(90), 0, 0)
    assert np.allclose(wxyz, (S45, S45, 0, 0))
    assert np.allclose(rotate(wxyz, (0, -1, 0)), (0, 0, -1), atol=1e-12)


def test_yaw_then_pitch_order_is_zyx():
    # R = Rz(90) Ry(30): nose NED (0, cos30, -sin30) -> viser (0, -cos30, +sin30).
    _, wxyz = ned_to_viser_pose(0, 0, 0, 0, math.radians(30), math.radians(90))
    c30 = math.cos(math.radians(30))
    assert np.allclose(rotate(wxyz, (1, 0, 0)), (0, -c30, 0.5), atol=1e-12)
    # Had the order been XYZ (pitch about the world axis after yaw), the nose would have
    # tilted sideways instead; the body y axis stays horizontal under ZYX with zero roll.
    assert abs(rotate(wxyz, (0, -1, 0))[2]) < 1e-12


def test_pose_quaternion_is_unit_and_matches_matrix():
    roll, pitch, yaw = 0.3, -0.4, 2.5
    _, wxyz = ned_to_viser_pose(0, 0, 0, roll, pitch, yaw)
    assert math.isclose(float(np.linalg.norm(wxyz)), 1.0)
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    t = np.diag([1.0, -1.0, -1.0])
    expected = t @ (rz @ ry @ rx) @ t
    assert np.allclose(vtf.SO3(np.asarray(wxyz)).as_matrix(), expected)


# --------------------------------------------------------------------------- effort_color


def test_effort_color_zero_is_grey():
    assert effort_color(0.0) == EFFORT_ZERO_RGB == (128, 128, 128)


def test_effort_color_ends():
    assert effort_color(1.0) == EFFORT_POSITIVE_RGB
    assert effort_color(-1.0) == EFFORT_NEGATIVE_RGB
    assert EFFORT_POSITIVE_RGB != EFFORT_NEGATIVE_RGB


def test_effort_color_halfway():
    # Hand-worked midpoints of grey (128,128,128) and the end colours.
    assert EFFORT_POSITIVE_RGB == (220, 60, 40)
    assert EFFORT_NEGATIVE_RGB == (40, 110, 230)
    assert effort_color(0.5) == (174, 94, 84)
    assert effort_color(-0.5) == (84, 119, 179)


def test_effort_color_clipped():
    assert effort_color(2.0) == EFFORT_POSITIVE_RGB
    assert effort_color(-2.0) == EFFORT_NEGATIVE_RGB
    assert effort_color(float("inf")) == EFFORT_POSITIVE_RGB
    assert effort_color(float("nan")) == EFFORT_ZERO_RGB


def test_effort_color_is_ints():
    for e in (-2, -1, -0.37, 0, 0.123, 1, 2):
        rgb = effort_color(e)
        assert len(rgb) == 3
        assert all(type(c) is int and 0 <= c <= 255 for c in rgb)


# --------------------------------------------------------------------------- geometry checks


def test_geometry_rejects_mismatched_thrusters():
    with pytest.raises(ValueError):
        ViewGeometry(
            hull_size_m=(0.75, 0.55, 0.45),
            thruster_positions_m=((0, 0, 0),),
            thruster_directions=((1, 0, 0), (0, 1, 0)),
            thruster_limits_n=(10.0,),
        )
    with pytest.raises(ValueError):
        ViewGeometry(
            hull_size_m=(0.75, 0.55, 0.45),
            thruster_positions_m=((0, 0, 0),),
            thruster_directions=((2, 0, 0),),
            thruster_limits_n=(10.0,),
        )


# --------------------------------------------------------------------------- live server


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def view() -> Iterator[VehicleView]:
    v = VehicleView(L2ROV, port=_free_port(), rate_hz=30.0, trail_length=5)
    try:
        yield v
    finally:
        v.close()


def test_serves_client_html(view):
    r = httpx.get(f"http://127.0.0.1:{view.port}/", timeout=5.0)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert "<title>Viser</title>" in r.text


def test_busy_port_moves_to_next_and_reports_it():
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        busy = held.getsockname()[1]
        v = VehicleView(L2ROV, port=busy)
        try:
            assert v.port != busy
            r = httpx.get(f"http://127.0.0.1:{v.port}/", timeout=5.0)
            assert r.status_code == 200
            assert "<title>Viser</title>" in r.text
        finally:
            v.close()


def test_unresolvable_host_fails_fast():
    # viser itself would retry 1000 times and then wait forever.
    with pytest.raises(ValueError):
        VehicleView(L2ROV, host="no-such-host.invalid", port=_free_port())


def test_update_reaches_the_scene(view):
    efforts = (0.0, 0.5, -0.5, 1.0, -1.0, 2.0)
    s = sample(
        depth_m=0.5,
        yaw_deg=90.0,
        depth_ref_m=0.8,
        yaw_ref_deg=45.0,
        thrust_n=[e * LIMIT_N for e in efforts],
    )
    view.update(s)
    pos, wxyz = ned_to_viser_pose(0, 0, 0.5, 0, 0, math.radians(90))
    wait_for(lambda: np.allclose(view.vehicle.position, pos), what="vehicle position")
    assert np.allclose(view.vehicle.position, (0, 0, -0.5))
    assert same_rotation(view.vehicle.wxyz, wxyz)
    assert np.allclose(rotate(view.vehicle.wxyz, (1, 0, 0)), (0, -1, 0), atol=1e-6)

    gpos, gwxyz = ned_to_viser_pose(0, 0, 0.8, 0, 0, math.radians(45))
    assert np.allclose(view.ghost.position, gpos)
    assert same_rotation(view.ghost.wxyz, gwxyz)

    assert [h.color for h in view.thrusters] == [effort_color(e) for e in efforts]
    assert view.thrusters[5].color == EFFORT_POSITIVE_RGB  # 2x the limit is clipped

    # Thrust vectors scale with signed effort: T1 (index 0) idle, T2 pushing down at half.
    vec = view.thrust_vectors.points
    assert np.allclose(vec[0, 0], vec[0, 1])
    assert np.allclose(vec[1, 1] - vec[1, 0], (0, 0, -0.15), atol=1e-6)  # body down = -z


def test_trail_grows_and_is_bounded(view):
    assert not view.trail.visible
    for i in range(1, 4):
        view.update(sample(depth_m=0.1 * i))
        wait_for(lambda i=i: np.isclose(view.vehicle.position[2], -0.1 * i), what=f"sample {i}")
    # Three positions -> two segments, ending at the newest position.
    wait_for(lambda: view.trail.points.shape == (2, 2, 3), what="trail of 3 points")
    assert view.trail.visible
    assert np.allclose(view.trail.points[-1, 1], (0, 0, -0.3), atol=1e-6)

    for i in range(4, 10):
        view.update(sample(depth_m=0.1 * i))
        wait_for(lambda i=i: np.isclose(view.vehicle.position[2], -0.1 * i), what=f"sample {i}")
    # trail_length=5 keeps the last five positions: four segments, 0.5 .. 0.9 m.
    wait_for(lambda: view.trail.points.shape == (4, 2, 3), what="bounded trail")
    assert np.allclose(view.trail.points[0, 0], (0, 0, -0.5), atol=1e-6)
    assert np.allclose(view.trail.points[-1, 1], (0, 0, -0.9), atol=1e-6)


def test_update_returns_while_a_draw_is_blocked_and_only_the_newest_is_drawn(view, monkeypatch):
    entered = threading.Event()
    release = threading.Event()
    finished = threading.Event()
    drawn: list[float] = []
    original = view.pusher.draw

    def blocked_draw(s):
        entered.set()
        # Bounded only so that an update() that does wait fails the test instead of hanging it.
        release.wait(5.0)
        drawn.append(s["depth_m"])
        original(s)
        finished.set()

    monkeypatch.setattr(view.pusher, "draw", blocked_draw)
    view.update(sample(depth_m=0.2))
    assert entered.wait(3.0), "pusher never picked up the first sample"

    # The pusher is now stuck inside a draw that only this thread can release, so an update()
    # that waited for it would only come back after the draw had run out its wait and finished.
    for depth in (0.3, 0.4, 0.5, 0.6, 0.7):
        view.update(sample(depth_m=depth))
    assert not finished.is_set(), "update() waited for the draw in progress"
    assert view.pusher.latest["depth_m"] == 0.7  # stored, not yet drawn
    assert not np.isclose(view.vehicle.position[2], -0.7)

    release.set()
    wait_for(lambda: np.isclose(view.vehicle.position[2], -0.7), what="newest sample drawn")
    # What arrived while the pusher was busy is coalesced into the newest sample: one draw.
    assert drawn == [0.2, 0.7]


def test_update_copies_the_callers_dict(view):
    s = sample(depth_m=0.4)
    view.update(s)
    s["depth_m"] = 99.0  # the caller reuses its dict
    wait_for(lambda: np.isclose(view.vehicle.position[2], -0.4), what="copied sample")
    assert not np.isclose(view.vehicle.position[2], -99.0)


def test_pushes_no_faster_than_rate(view, monkeypatch):
    starts: list[float] = []
    original = view.pusher.draw

    def timed(s):
        starts.append(time.monotonic())
        original(s)

    monkeypatch.setattr(view.pusher, "draw", timed)
    deadline = time.monotonic() + 3.0
    i = 0
    while len(starts) < 5 and time.monotonic() < deadline:
        i += 1
        view.update(sample(depth_m=0.001 * i))  # a fresh sample on every call
        time.sleep(0.001)
    assert len(starts) >= 5
    gaps = np.diff(starts)
    # rate_hz=30 in the fixture: starts are at least 33 ms apart (small clock slack).
    assert gaps.min() >= 1 / 30 - 0.002, gaps


def test_garbage_fields_fall_back_to_defaults(view):
    view.update(sample(depth_m=0.3))
    wait_for(lambda: np.isclose(view.vehicle.position[2], -0.3), what="first sample")
    view.update({"thrust_n": ["x", None, float("nan")], "depth_m": None, "yaw_deg": "north"})
    wait_for(lambda: np.isclose(view.vehicle.position[2], 0.0), what="defaults drawn")
    assert same_rotation(view.vehicle.wxyz, (1, 0, 0, 0))
    assert all(h.color == EFFORT_ZERO_RGB for h in view.thrusters)


def test_failing_render_does_not_kill_the_pusher(view, monkeypatch, caplog):
    original = view.pusher.draw
    calls = []

    def flaky(s):
        calls.append(s)
        if len(calls) == 1:
            raise RuntimeError("injected")
        original(s)

    monkeypatch.setattr(view.pusher, "draw", flaky)
    view.update(sample(depth_m=0.1))
    wait_for(lambda: len(calls) >= 1, what="first render")
    view.update(sample(depth_m=0.6))
    wait_for(lambda: np.isclose(view.vehicle.position[2], -0.6), what="recovery")
    assert view.pusher.thread.is_alive()
    assert "injected" in caplog.text


def test_close_stops_thread_and_frees_port():
    v = VehicleView(L2ROV, port=_free_port())
    port = v.port
    assert httpx.get(f"http://127.0.0.1:{port}/", timeout=5.0).status_code == 200
    v.close()
    assert not v.pusher.thread.is_alive()
    with pytest.raises(httpx.ConnectError):
        httpx.get(f"http://127.0.0.1:{port}/", timeout=2.0)
    # The port can be listened on again (SO_REUSEADDR only skips TIME_WAIT leftovers;
    # it would still fail if viser were listening).
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen()
    v.close()  # idempotent
    v.update(sample())  # ignored after close


def test_the_vehicle_is_a_body_and_the_labels_are_readable(view):
    """The hull is drawn as translucent faces with its outline (a wireframe alone read as an
    empty box in a small card), the labels at 1.6 times viser's size, and the first camera close
    enough that the 0.75 m hull spans a good part of the view."""
    from gcs.scene.style import HULL_OPACITY
    from gcs.server.view3d.scene import LABEL_SCALE

    s = view.scene
    assert s.hull.wireframe is True and s.hull_faces.wireframe is False
    assert s.hull_faces.opacity == HULL_OPACITY == 0.35
    assert tuple(s.hull_faces.dimensions) == tuple(s.hull.dimensions) == (0.75, 0.55, 0.45)
    assert all(lbl.font_screen_scale == LABEL_SCALE == 1.6 for lbl in s.depth_labels)
    cam = np.asarray(view.server.initial_camera.position)
    target = np.asarray(view.server.initial_camera.look_at)
    # |(-1.6, 1.3, 0.85)| = 2.23 m from what it looks at (it was |(-2.2, 2.0, 1.7)| = 3.42 m):
    # the 0.75 m hull subtends 2·atan(0.375/2.23) = 19° of the view, not 12.5°
    assert np.linalg.norm(cam - target) == pytest.approx(2.23, abs=0.005)
