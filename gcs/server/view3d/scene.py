"""The viser scene of the 3D view: every node built once, then moved and recoloured per sample.

Building and drawing live together because drawing only assigns to the handles that building
made (viser sends a message per assignment); the thread that decides *when* to draw is
:mod:`gcs.server.view3d.thread`, and the frame conversions live in :mod:`gcs.server.view3d.frames`.

viser facts the drawing relies on (viser 1.1.1): handle attributes (``position``, ``wxyz``,
``color``, ``points`` ...) are plain assignments that queue a message; they are thread-safe and
unchanged values are not re-sent. ``color`` on box/cylinder handles is *not* converted on
assignment, so it must be given as three ints in 0..255.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Iterable

import numpy as np
import viser

from gcs.scene.geometry import ViewGeometry
from gcs.scene.style import (
    ARROW_RGB,
    ARROW_SATURATED_RGB,
    BUOYANCY_RGB,
    EFFORT_ZERO_RGB,
    FLOOR_RGB,
    GHOST_OPACITY,
    GHOST_RGB,
    HULL_OPACITY,
    HULL_RGB,
    SATURATION_TOL,
    SCALE_RGB,
    SCALE_STEP_M,
    THRUST_VECTOR_M,
    THRUSTER_LENGTH_M,
    THRUSTER_RADIUS_M,
    WATER_RGB,
    effort_color,
    sample_float,
)
from gcs.server.view3d.frames import ned_to_viser_pose, ned_vec, quat_from_z_to

#: The trail covers this much vehicle time.
TRAIL_S = 30.0
#: A jump forward in time longer than this (a replay seek) starts the trail afresh.
TRAIL_GAP_S = 2.0
#: The follow camera moves once the vehicle is this far from where it looks (m).
FOLLOW_DEADBAND_M = 0.02
#: Depth scale tick spacing (m).
#: Labels (compass, depth scale) at this multiple of viser's screen size: readable in the
#: dashboard's card, which is a few hundred pixels wide.
LABEL_SCALE = 1.6
_TRAIL_RGB = (255, 140, 0)
#: The light of the water: from above, and faint from the floor (a hemisphere light).
_LIGHT_SKY_RGB = (210, 230, 255)
_LIGHT_GROUND_RGB = (40, 60, 80)


class Scene:
    """The vehicle, its reference pose ("ghost"), its thrusters and thrust vectors, its trail
    and the pool, as viser scene handles.

    The handles are attributes (``water``, ``floor``, ``vehicle``, ``hull``, ``thrusters``,
    ``thrust_vectors``, ``ghost``, ``ghost_hull``, ``trail``) so the station can add overlays
    and tests can read back what was pushed.

    Args:
        server: the viser server to draw in.
        geometry: vehicle and pool geometry.
        trail_length: number of past positions kept in the trail.
        trail_min_step_m: a new trail point is added only after the vehicle moved this far, so
            a vehicle holding station does not flush its history with identical points.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        geometry: ViewGeometry,
        *,
        trail_length: int,
        trail_min_step_m: float,
    ) -> None:
        self.server = server
        self.geometry = geometry
        self._trail_min_step = float(trail_min_step_m)
        #: (vehicle time, viser position) of the last TRAIL_S, at most trail_length points
        self._trail: deque[tuple[float, tuple[float, float, float]]] = deque(maxlen=int(trail_length))
        #: The viewers whose camera follows the vehicle (viser client handles), asked for on
        #: every draw; the view keeps this list per viewer (gcs.server.view3d.view). None: nobody.
        self.followers: Callable[[], Iterable[viser.ClientHandle]] | None = None
        #: The vehicle's viser position as last drawn, for a viewer who turns following on
        #: between two samples.
        self.last_position: tuple[float, float, float] | None = None
        #: Held while cameras are written (the view shares it with its checkbox callbacks).
        self.camera_lock = threading.Lock()
        self._build()

    def _build(self) -> None:
        """Create every node once; updates afterwards only move and recolour them."""
        g = self.geometry
        scene = self.server.scene
        # The conversion in ned_to_viser_pose assumes a z-up world; say so explicitly rather
        # than rely on viser's default.
        scene.set_up_direction("+z")
        # viser's default lighting is an HDR environment map and cascaded shadows from its key
        # light. In a browser that draws WebGL in software they were most of the view's cost:
        # at the card's size and 10 frames a second, 0.9 core for the whole view with both, 0.5
        # without shadows, 0.4 without either (docs/dashboard.md). Light from the water's surface
        # and the default lights without shadows show the same scene for a fraction of it.
        scene.configure_environment_map(None)
        scene.configure_default_lights(True, cast_shadow=False)
        scene.add_light_hemisphere("/lights/water", sky_color=_LIGHT_SKY_RGB,
                                   ground_color=_LIGHT_GROUND_RGB, intensity=1.5, position=(0.0, 0.0, 1.0))
        # close enough that the vehicle fills a good part of a small card, from above and behind
        self.server.initial_camera.position = (-1.6, 1.3, 0.4)
        self.server.initial_camera.look_at = (0.0, 0.0, -0.45)

        north, east = g.pool_size_m
        # Water surface: a translucent double-sided quad at depth 0 (viser z = 0).
        hx, hy = 0.5 * north, 0.5 * east
        verts = np.array(
            [[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]], dtype=np.float32
        )
        faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
        self.water = scene.add_mesh_simple(
            "/pool/water_surface",
            verts,
            faces,
            color=WATER_RGB,
            opacity=0.25,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )
        self.floor = None
        if g.floor_depth_m is not None:
            self.floor = scene.add_grid(
                "/pool/floor",
                width=north,
                height=east,
                plane="xy",
                cell_size=0.25,
                section_size=1.0,
                plane_color=FLOOR_RGB,
                plane_opacity=0.35,
                position=(0.0, 0.0, -float(g.floor_depth_m)),
            )
        # Compass hints: +x is north, -y is east in this world.
        scene.add_label("/pool/north", "N", position=(hx, 0.0, 0.02), font_screen_scale=LABEL_SCALE)
        scene.add_label("/pool/east", "E", position=(0.0, -hy, 0.02), font_screen_scale=LABEL_SCALE)

        # The vehicle: a frame carrying the hull and thrusters as children, so one pose update
        # moves them all.
        self.vehicle = scene.add_frame("/vehicle", axes_length=0.25, axes_radius=0.01)
        # The frame as translucent faces and its outline, so it reads as a body and the
        # thrusters inside it stay visible; the buoyancy block as a solid slab on top (z up in
        # viser: the body's -z).
        self.hull = scene.add_box(
            "/vehicle/hull", color=HULL_RGB, dimensions=g.hull_size_m, wireframe=True
        )
        self.hull_faces = scene.add_box(
            "/vehicle/hull_faces", color=HULL_RGB, dimensions=g.hull_size_m, opacity=HULL_OPACITY
        )
        block_size, block_centre = g.buoyancy_block()
        self.buoyancy = scene.add_box(
            "/vehicle/buoyancy", color=BUOYANCY_RGB, dimensions=block_size,
            position=ned_vec(block_centre), opacity=0.85,
        )
        thrusters = []
        self._thruster_pos_v: list[tuple[float, float, float]] = []
        self._thruster_dir_v: list[tuple[float, float, float]] = []
        for i, (p, d) in enumerate(zip(g.thruster_positions_m, g.thruster_directions, strict=True)):
            pv, dv = ned_vec(p), ned_vec(d)
            self._thruster_pos_v.append(pv)
            self._thruster_dir_v.append(dv)
            thrusters.append(
                scene.add_cylinder(
                    f"/vehicle/thruster_{i}",
                    radius=THRUSTER_RADIUS_M,
                    height=THRUSTER_LENGTH_M,
                    color=EFFORT_ZERO_RGB,
                    position=pv,
                    wxyz=quat_from_z_to(dv),
                )
            )
        self.thrusters = tuple(thrusters)
        self._limits = np.asarray(g.thruster_limits_n, dtype=float)
        n = len(thrusters)
        start = np.asarray(self._thruster_pos_v, dtype=np.float32).reshape(n, 3)
        self._vec_start = start
        self._vec_dir = np.asarray(self._thruster_dir_v, dtype=np.float32).reshape(n, 3)
        # Thrust arrows: one per thruster from its position along its axis, length
        # proportional to its signed force, red when the thruster is at its limit. Zero
        # length draws nothing.
        self.thrust_vectors = scene.add_arrows(
            "/vehicle/thrust_vectors",
            points=np.stack([start, start], axis=1) if n else np.zeros((1, 2, 3), np.float32),
            colors=np.full((max(n, 1), 3), ARROW_RGB, dtype=np.uint8),
            shaft_radius=0.008, head_radius=0.022, head_length=0.05,
        )
        self.saturated = np.zeros(n, dtype=bool)

        # Ghost: where the controllers are asked to put the vehicle (depth and heading).
        self.ghost = scene.add_frame("/ghost", show_axes=False)
        self.ghost_hull = scene.add_box(
            "/ghost/hull",
            color=GHOST_RGB,
            dimensions=g.hull_size_m,
            opacity=GHOST_OPACITY,
        )
        self.ghost_nose = scene.add_arrows(
            "/ghost/heading",
            points=np.array([[[0.0, 0.0, 0.0], [0.5 * g.hull_size_m[0] + 0.15, 0.0, 0.0]]], np.float32),
            colors=np.array([GHOST_RGB], dtype=np.uint8),
            shaft_radius=0.006, head_radius=0.02, head_length=0.05,
        )
        self._build_depth_scale(hx, hy)

        # The trail starts hidden with one degenerate segment: viser needs an (N, 2, 3) array
        # and there is no path to draw until two positions are known.
        self.trail = scene.add_line_segments(
            "/trail",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=_TRAIL_RGB,
            thickness=0.01,
            visible=False,
        )

    def _build_depth_scale(self, hx: float, hy: float) -> None:
        """A vertical scale at the pool's north-west corner, from the surface to the floor (or
        2 m), a tick and a label every SCALE_STEP_M."""
        bottom = self.geometry.floor_depth_m or 2.0
        ticks = np.arange(0.0, bottom + 1e-9, SCALE_STEP_M)
        x, y = hx, hy  # north edge, west side (viser +y is west)
        segs = [[[x, y, 0.0], [x, y, -bottom]]]
        segs += [[[x, y, -d], [x, y - 0.06, -d]] for d in ticks]
        self.depth_scale = self.server.scene.add_line_segments(
            "/pool/depth_scale", points=np.asarray(segs, dtype=np.float32), colors=SCALE_RGB,
            thickness=0.006,
        )
        self.depth_labels = tuple(
            self.server.scene.add_label(f"/pool/depth_scale/{i}", f"{d:.2f} m",
                                        position=(x, y + 0.02, -d), anchor="center-left",
                                        font_screen_scale=LABEL_SCALE)
            for i, d in enumerate(ticks)
        )

    def render(self, sample: dict) -> None:
        """Write one sample into the scene handles (from one thread only: the view's pusher)."""
        x = sample_float(sample, "x_m")
        y = sample_float(sample, "y_m")
        depth = sample_float(sample, "depth_m")
        roll = math.radians(sample_float(sample, "roll_deg"))
        pitch = math.radians(sample_float(sample, "pitch_deg"))
        yaw = math.radians(sample_float(sample, "yaw_deg"))
        pos, wxyz = ned_to_viser_pose(x, y, depth, roll, pitch, yaw)
        ghost_pos, ghost_wxyz = ned_to_viser_pose(
            x,
            y,
            sample_float(sample, "depth_ref_m", depth),
            0.0,
            0.0,
            math.radians(sample_float(sample, "yaw_ref_deg", math.degrees(yaw))),
        )

        n = len(self.thrusters)
        thrust = np.zeros(n)
        raw = sample.get("thrust_n") or ()
        for i in range(min(n, len(raw))):
            try:
                f = float(raw[i])
            except (TypeError, ValueError):
                continue
            thrust[i] = f if math.isfinite(f) else 0.0
        effort = np.clip(thrust / self._limits, -1.0, 1.0)
        colors = [effort_color(e) for e in effort]
        self.saturated = np.abs(thrust) >= self._limits * (1.0 - SATURATION_TOL)
        arrow_rgb = np.where(self.saturated[:, None], ARROW_SATURATED_RGB, ARROW_RGB).astype(np.uint8)

        trail_changed = self._extend_trail(sample, pos)

        # One atomic group, so a browser never shows the hull moved but thrusters stale.
        with self.server.atomic():
            self.vehicle.position = pos
            self.vehicle.wxyz = wxyz
            self.ghost.position = ghost_pos
            self.ghost.wxyz = ghost_wxyz
            for handle, rgb in zip(self.thrusters, colors, strict=True):
                handle.color = rgb
            if n:
                end = self._vec_start + self._vec_dir * (effort[:, None] * THRUST_VECTOR_M)
                self.thrust_vectors.points = np.stack([self._vec_start, end], axis=1).astype(np.float32)
                self.thrust_vectors.colors = arrow_rgb
            if trail_changed:
                pts = np.asarray([p for _, p in self._trail], dtype=np.float32)
                if len(pts) >= 2:
                    self.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)
                self.trail.visible = len(pts) >= 2
        self.last_position = pos
        if self.followers is not None:
            with self.camera_lock:
                for client in self.followers():
                    follow_camera(client, pos)

    def _extend_trail(self, sample: dict, pos) -> bool:
        """Add ``pos`` to the trail of the last TRAIL_S of vehicle time; a step back in time
        or a jump forward (a replay rewound or sought, live again after replay) starts it
        afresh. Returns whether the trail changed."""
        t = sample_float(sample, "t", math.nan) if "t" in sample else math.nan
        changed = False
        if self._trail and math.isfinite(t) and math.isfinite(self._trail[-1][0]) and (
                t < self._trail[-1][0] or t - self._trail[-1][0] > TRAIL_GAP_S):
            self._trail.clear()
            changed = True
        if not self._trail or math.dist(self._trail[-1][1], pos) >= self._trail_min_step:
            self._trail.append((t, pos))
            changed = True
        if math.isfinite(t):
            while self._trail and math.isfinite(self._trail[0][0]) and self._trail[0][0] < t - TRAIL_S:
                self._trail.popleft()
                changed = True
        return changed


def follow_camera(client: viser.ClientHandle, pos) -> None:
    """Point one viewer's camera at the vehicle, keeping the offset from its point of view that
    the viewer chose (orbit and zoom stay theirs).

    Only the camera of ``client`` is written: each browser's camera is its own
    (``client.camera`` is per connection in viser), so one viewer following never moves
    another's picture. viser lists a client only once its camera has reported, so the camera
    read here is the browser's. The camera moves once the vehicle is FOLLOW_DEADBAND_M from
    where it looks, so sensor noise neither shakes the picture nor sends a message per draw.
    """
    cam = client.camera
    target = np.asarray(pos, dtype=float)
    look = np.asarray(cam.look_at, dtype=float)
    shift = target - look
    if float(np.linalg.norm(shift)) < FOLLOW_DEADBAND_M:
        return
    with client.atomic():
        cam.position = tuple(np.asarray(cam.position, dtype=float) + shift)
        cam.look_at = tuple(target)
