"""The viser scene of the 3D view: every node built once, then moved and recoloured per sample.

Building and drawing live together because drawing only assigns to the handles that building
made (viser sends a message per assignment); the thread that decides *when* to draw is
:mod:`gcs.view3d.thread`, and the frame conversions live in :mod:`gcs.view3d.frames`.

viser facts the drawing relies on (viser 1.1.1): handle attributes (``position``, ``wxyz``,
``color``, ``points`` ...) are plain assignments that queue a message; they are thread-safe and
unchanged values are not re-sent. ``color`` on box/cylinder handles is *not* converted on
assignment, so it must be given as three ints in 0..255.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import viser

from gcs.view3d.frames import ned_to_viser_pose, ned_vec, quat_from_z_to
from gcs.view3d.geometry import ViewGeometry

#: Thruster colour at zero effort: a neutral grey, so an idle vehicle reads as idle.
EFFORT_ZERO_RGB: tuple[int, int, int] = (128, 128, 128)
#: Colour at effort +1 (full thrust along the thruster's direction).
EFFORT_POSITIVE_RGB: tuple[int, int, int] = (220, 60, 40)
#: Colour at effort -1 (full thrust against the thruster's direction).
EFFORT_NEGATIVE_RGB: tuple[int, int, int] = (40, 110, 230)

_HULL_RGB = (250, 200, 40)
_GHOST_RGB = (120, 230, 140)
_TRAIL_RGB = (255, 140, 0)
_WATER_RGB = (60, 140, 220)
_THRUSTER_RADIUS_M = 0.035
_THRUSTER_LENGTH_M = 0.08
#: Length of a thrust-vector line at effort 1; long enough to poke out of the hull.
_THRUST_VECTOR_M = 0.3


def effort_color(effort: float) -> tuple[int, int, int]:
    """Colour for a thruster effort in [-1, 1], as 0..255 RGB ints.

    Grey at 0, blending linearly to :data:`EFFORT_POSITIVE_RGB` at +1 and
    :data:`EFFORT_NEGATIVE_RGB` at -1. Values beyond +-1 are clipped so a saturated thruster
    shows the end colour rather than an overflowed one; NaN shows as grey because the effort is
    unknown. Ints, because viser's ``color`` handle attribute sends the value as given.
    """
    e = float(effort)
    if math.isnan(e):
        return EFFORT_ZERO_RGB
    e = min(1.0, max(-1.0, e))
    target = EFFORT_POSITIVE_RGB if e >= 0 else EFFORT_NEGATIVE_RGB
    a = abs(e)
    return tuple(  # type: ignore[return-value]
        int(round(z + a * (t - z))) for z, t in zip(EFFORT_ZERO_RGB, target, strict=True)
    )


def sample_float(sample: dict, key: str, default: float = 0.0) -> float:
    """A finite float from the sample; missing, None or non-finite values give ``default``."""
    v = sample.get(key, default)
    try:
        f = float(v)
    except (TypeError, ValueError):
        return default
    return f if math.isfinite(f) else default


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
        self._trail: deque[tuple[float, float, float]] = deque(maxlen=int(trail_length))
        self._build()

    def _build(self) -> None:
        """Create every node once; updates afterwards only move and recolour them."""
        g = self.geometry
        scene = self.server.scene
        # The conversion in ned_to_viser_pose assumes a z-up world; say so explicitly rather
        # than rely on viser's default.
        scene.set_up_direction("+z")
        self.server.initial_camera.position = (-2.2, 2.0, 1.2)
        self.server.initial_camera.look_at = (0.0, 0.0, -0.5)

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
            color=_WATER_RGB,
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
                plane_color=(90, 110, 130),
                plane_opacity=0.35,
                position=(0.0, 0.0, -float(g.floor_depth_m)),
            )
        # Compass hints: +x is north, -y is east in this world.
        scene.add_label("/pool/north", "N", position=(hx, 0.0, 0.02))
        scene.add_label("/pool/east", "E", position=(0.0, -hy, 0.02))

        # The vehicle: a frame carrying the hull and thrusters as children, so one pose update
        # moves them all.
        self.vehicle = scene.add_frame("/vehicle", axes_length=0.25, axes_radius=0.01)
        # Translucent because the thrusters sit inside the frame's envelope.
        self.hull = scene.add_box(
            "/vehicle/hull", color=_HULL_RGB, dimensions=g.hull_size_m, opacity=0.3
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
                    radius=_THRUSTER_RADIUS_M,
                    height=_THRUSTER_LENGTH_M,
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
        # Thrust vectors: a line per thruster, length proportional to signed effort, so the
        # sign is visible as direction as well as colour. Zero length draws nothing.
        self.thrust_vectors = scene.add_line_segments(
            "/vehicle/thrust_vectors",
            points=np.stack([start, start], axis=1) if n else np.zeros((1, 2, 3)),
            colors=np.full((max(n, 1), 2, 3), EFFORT_ZERO_RGB, dtype=np.uint8),
            thickness=0.012,
        )

        # Ghost: where the controllers are asked to put the vehicle (depth and heading).
        self.ghost = scene.add_frame("/ghost", show_axes=False)
        self.ghost_hull = scene.add_box(
            "/ghost/hull",
            color=_GHOST_RGB,
            dimensions=g.hull_size_m,
            wireframe=True,
            opacity=0.5,
        )

        # The trail starts hidden with one degenerate segment: viser needs an (N, 2, 3) array
        # and there is no path to draw until two positions are known.
        self.trail = scene.add_line_segments(
            "/trail",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=_TRAIL_RGB,
            thickness=0.01,
            visible=False,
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

        trail_changed = False
        if not self._trail or math.dist(self._trail[-1], pos) >= self._trail_min_step:
            self._trail.append(pos)
            trail_changed = len(self._trail) >= 2

        # One atomic group, so a browser never shows the hull moved but thrusters stale.
        with self.server.atomic():
            self.vehicle.position = pos
            self.vehicle.wxyz = wxyz
            self.ghost.position = ghost_pos
            self.ghost.wxyz = ghost_wxyz
            for handle, rgb in zip(self.thrusters, colors, strict=True):
                handle.color = rgb
            if n:
                end = self._vec_start + self._vec_dir * (effort[:, None] * _THRUST_VECTOR_M)
                self.thrust_vectors.points = np.stack([self._vec_start, end], axis=1)
                seg_colors = np.asarray(colors, dtype=np.uint8)[:, None, :]
                self.thrust_vectors.colors = np.repeat(seg_colors, 2, axis=1)
            if trail_changed:
                pts = np.asarray(self._trail, dtype=np.float32)
                self.trail.points = np.stack([pts[:-1], pts[1:]], axis=1)
                self.trail.visible = True
