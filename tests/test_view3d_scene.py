"""The 3D view's scene: drawn from the vehicle file, thrust arrows, the 30 s trail, the depth
scale, the rate cap, and the follow camera with a real browser connected to viser (each
viewer's own; tests/test_view3d_access.py has two viewers through the station's relay)."""

from __future__ import annotations

import math
import socket
import time

import numpy as np
import pytest

from gcs.scene.style import ARROW_RGB, ARROW_SATURATED_RGB, SCALE_STEP_M
from gcs.server.view3d import VehicleView, ViewGeometry, ned_to_viser_pose
from gcs.server.view3d.scene import TRAIL_S


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(pred, what: str, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


@pytest.fixture
def view(l2rov):
    v = VehicleView(ViewGeometry.from_vehicle(l2rov, 1.2), port=free_port(), rate_hz=30.0)
    try:
        yield v
    finally:
        v.close()


def test_the_geometry_is_the_vehicle_file(l2rov):
    g = ViewGeometry.from_vehicle(l2rov, 1.2)
    assert g.hull_size_m == (0.75, 0.55, 0.45)
    assert g.thruster_positions_m[0] == (0.30, 0.0, 0.0) and g.thruster_directions[3] == (1.0, 0.0, 0.0)
    assert g.thruster_limits_n == (21.6,) * 6
    size, centre = g.buoyancy_block()
    # the top quarter of a 0.45 m hull: 0.1125 m thick, centred 0.16875 m above the origin (z down)
    assert size == pytest.approx((0.75, 0.55, 0.1125)) and centre == pytest.approx((0.0, 0.0, -0.16875))


def test_the_scene_shows_the_buoyancy_block_and_a_depth_scale_to_the_floor(view):
    assert np.allclose(view.buoyancy.position, (0.0, 0.0, 0.16875))
    ticks = view.scene.depth_labels
    assert len(ticks) == 5 and SCALE_STEP_M == 0.25  # 0, 0.25, 0.5, 0.75, 1.0 m above a 1.2 m floor
    assert [lab.text for lab in ticks[:3]] == ["0.00 m", "0.25 m", "0.50 m"]
    assert np.isclose(view.depth_scale.points[0][1][2], -1.2)  # the pole reaches the floor


def test_thrust_arrows_scale_with_force_and_turn_red_at_the_limit(view):
    forces = [0.0, 10.8, -10.8, 21.6, -21.6, 5.0]
    view.update({"t": 1.0, "depth_m": 0.5, "thrust_n": forces})
    wait_for(lambda: view.scene.saturated.any(), "the arrows drawn")
    pts = view.thrust_vectors.points
    # T2 (index 1) pushes down (+z body) at half its 21.6 N: 0.15 m along viser -z
    assert np.allclose(pts[1, 1] - pts[1, 0], (0, 0, -0.15), atol=1e-6)
    assert np.allclose(pts[4, 1] - pts[4, 0], (-0.3, 0, 0), atol=1e-6)  # T5 full reverse surge
    assert list(view.scene.saturated) == [False, False, False, True, True, False]
    colours = [tuple(int(c) for c in rgb) for rgb in view.thrust_vectors.colors]
    assert colours == [ARROW_RGB] * 3 + [ARROW_SATURATED_RGB] * 2 + [ARROW_RGB]


def test_the_trail_keeps_thirty_seconds_and_restarts_when_time_goes_back(view):
    for i in range(0, 41):
        view.update({"t": float(i), "depth_m": 0.02 * i})
        wait_for(lambda i=i: np.isclose(view.vehicle.position[2], -0.02 * i), f"sample {i}")
    kept = [t for t, _ in view.scene._trail]
    assert kept[0] == 40.0 - TRAIL_S and kept[-1] == 40.0 and len(kept) == 31
    assert np.allclose(view.trail.points[0, 0], (0, 0, -0.02 * 10), atol=1e-6)
    view.update({"t": 5.0, "depth_m": 0.3})  # a replay rewound
    wait_for(lambda: np.isclose(view.vehicle.position[2], -0.3), "the rewound sample")
    assert [t for t, _ in view.scene._trail] == [5.0] and not view.trail.visible


def test_the_ghost_is_at_the_target_depth_and_heading(view):
    view.update({"t": 1.0, "depth_m": 0.2, "yaw_deg": 0.0, "depth_ref_m": 0.7, "yaw_ref_deg": 45.0})
    pos, wxyz = ned_to_viser_pose(0, 0, 0.7, 0, 0, math.radians(45))
    wait_for(lambda: np.allclose(view.ghost.position, pos), "the ghost")
    assert np.allclose(view.ghost.wxyz, wxyz) or np.allclose(view.ghost.wxyz, -np.asarray(wxyz))


def test_the_view_refuses_more_than_thirty_updates_a_second(l2rov):
    with pytest.raises(ValueError, match=r"rate_hz must be in \(0, 30\]"):
        VehicleView(ViewGeometry.from_vehicle(l2rov, 1.2), port=free_port(), rate_hz=50.0)


@pytest.mark.browser
def test_the_camera_follows_the_vehicle_in_a_browser(view, browser):
    ctx = browser.new_context(viewport={"width": 800, "height": 600})
    page = ctx.new_page()
    try:
        page.goto(f"http://127.0.0.1:{view.port}/")
        wait_for(lambda: len(view.server.get_clients()) == 1, "the browser connecting to viser")
        client = next(iter(view.server.get_clients().values()))
        wait_for(lambda: client.camera.update_timestamp > 0, "the browser's camera")
        wait_for(lambda: view.follow_box(client.client_id) is not None, "the viewer's own checkbox")
        box = view.follow_box(client.client_id)
        assert box.value is False  # off until this viewer asks for it
        view.update({"t": 0.5, "depth_m": 0.6})
        wait_for(lambda: np.isclose(view.vehicle.position[2], -0.6), "the vehicle drawn")
        assert not np.allclose(client.camera.look_at, (0, 0, -0.6), atol=1e-3), "followed unasked"
        box.value = True
        view.update({"t": 1.0, "depth_m": 0.1})
        wait_for(lambda: np.allclose(client.camera.look_at, (0, 0, -0.1), atol=1e-3), "camera on the vehicle")
        p0 = np.asarray(client.camera.position, dtype=float)
        view.update({"t": 2.0, "depth_m": 0.9})
        wait_for(lambda: np.allclose(client.camera.look_at, (0, 0, -0.9), atol=1e-3), "camera follows")
        # the camera kept its angle and distance: it moved by the vehicle's displacement
        assert np.allclose(np.asarray(client.camera.position) - p0, (0, 0, -0.8), atol=1e-3)
        box.value = False
        view.update({"t": 3.0, "depth_m": 0.4})
        wait_for(lambda: np.isclose(view.vehicle.position[2], -0.4), "the vehicle drawn")
        assert np.allclose(client.camera.look_at, (0, 0, -0.9), atol=1e-3), "no longer following"
    finally:
        ctx.close()
