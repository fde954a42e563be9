"""The 3D view of the vehicle, served by viser from inside the station's process.

The station's control loop hands the view one telemetry-like sample per tick through
:meth:`VehicleView.update`. That call only swaps a reference, so the loop never waits on a
browser, on viser's message buffers or on numpy work for the scene. A daemon thread wakes at
most ``rate_hz`` times a second, takes the newest sample (older ones are simply dropped, as a
display only needs the present) and writes it into viser's scene handles.

Frames. The station works in Fossen/SNAME conventions: earth frame NED (x north, y east,
z down), body frame x forward, y starboard, z down, attitude as ZYX Euler angles. viser's world
is z-up, so everything crosses :func:`ned_to_viser_pose` (for poses) or :func:`_ned_vec` (for
body-frame vectors such as thruster positions) exactly once, and nothing else in this module
knows about the flip.

viser behaviours this module relies on (viser 1.1.1):

* ``ViserServer(host, port)`` binds in its constructor. If ``port`` is taken it silently tries
  ``port + 1``, ``port + 2`` ... (up to 1000 attempts), and ``server.get_port()`` returns the
  port actually bound (``port=0`` lets the OS choose). The environment variable
  ``_VISER_PORT_OVERRIDE`` replaces the requested port.
* The constructor waits without a timeout for the server thread to bind. If no bind ever
  succeeds (for instance an unresolvable host name) it never returns, so the host is resolved
  here first to turn that hang into an immediate error.
* The web client is served over plain HTTP on the same port as the websocket: ``GET /`` is
  viser's single-file ``index.html``.
* Handle attributes (``position``, ``wxyz``, ``color``, ``points`` ...) are plain assignments
  that queue a message; they are thread-safe and unchanged values are not re-sent. ``color``
  on box/cylinder handles is *not* converted on assignment, so it must be given as three ints
  in 0..255.
* Messages queued after ``server.stop()`` trigger a warning, so :meth:`VehicleView.close`
  stops the pusher thread before it stops the server.
"""

from __future__ import annotations

import atexit
import logging
import math
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

__all__ = [
    "EFFORT_NEGATIVE_RGB",
    "EFFORT_POSITIVE_RGB",
    "EFFORT_ZERO_RGB",
    "VehicleView",
    "ViewGeometry",
    "effort_color",
    "ned_to_viser_pose",
]

log = logging.getLogger(__name__)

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


@dataclass(frozen=True)
class ViewGeometry:
    """What the view needs to know about the vehicle and the pool, in the body frame.

    Kept separate from the simulator's vehicle description so that the view can draw a real
    vehicle too; the station builds it from whichever vehicle file it loaded.
    """

    #: Hull length, width, height (m), along body x, y, z.
    hull_size_m: tuple[float, float, float]
    #: Thruster positions in the body frame (x forward, y starboard, z down), m.
    thruster_positions_m: tuple[tuple[float, float, float], ...]
    #: Unit vectors along which each thruster pushes for a positive command, body frame.
    thruster_directions: tuple[tuple[float, float, float], ...]
    #: Force (N) that counts as effort 1 for each thruster.
    thruster_limits_n: tuple[float, ...]
    #: Pool floor depth (m, positive down); ``None`` draws no floor.
    floor_depth_m: float | None = 1.2
    #: Pool extent north x east (m), centred on the NED origin.
    pool_size_m: tuple[float, float] = (3.0, 2.0)

    def __post_init__(self) -> None:
        """Reject inconsistent geometry at construction, not as a broken scene later."""
        n = len(self.thruster_positions_m)
        if len(self.thruster_directions) != n or len(self.thruster_limits_n) != n:
            raise ValueError(
                "thruster_positions_m, thruster_directions and thruster_limits_n must have "
                f"the same length (got {n}, {len(self.thruster_directions)}, "
                f"{len(self.thruster_limits_n)})"
            )
        if len(self.hull_size_m) != 3 or any(not s > 0 for s in self.hull_size_m):
            raise ValueError(f"hull_size_m must be three positive lengths, got {self.hull_size_m}")
        for limit in self.thruster_limits_n:
            if not limit > 0:
                raise ValueError(f"thruster limits must be positive, got {self.thruster_limits_n}")
        for d in self.thruster_directions:
            if len(d) != 3 or not math.isclose(math.hypot(*d), 1.0, rel_tol=1e-3):
                raise ValueError(f"thruster direction {d} is not a unit vector")


def _ned_vec(v: Any) -> tuple[float, float, float]:
    """Map a vector from NED/FRD axes to viser axes: (x, y, z) -> (x, -y, -z)."""
    return (float(v[0]), -float(v[1]), -float(v[2]))


def ned_to_viser_pose(
    x: float, y: float, z: float, roll: float, pitch: float, yaw: float
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """Convert a NED pose to a viser (z-up) position and ``wxyz`` quaternion.

    Inputs: ``x`` north, ``y`` east, ``z`` down (m); ``roll``, ``pitch``, ``yaw`` in radians,
    ZYX Euler angles as in Fossen, i.e. ``R_ned = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` maps body
    (forward, starboard, down) vectors into NED.

    The viser world is taken as (x, y, z) = (north, -east, -down) and the vehicle's viser body
    frame as (forward, port, up). Both are obtained by the same map ``T = diag(1, -1, -1)``,
    which is a proper rotation (180 degrees about x), not a mirror, so nothing is drawn
    left-right swapped. Then ``position = T p`` and ``R_viser = T R_ned T``. Conjugating a
    quaternion by the 180-degree x-rotation negates its y and z components, so
    ``wxyz_viser = (w, x, -y, -z)`` of the NED quaternion.

    Checks that follow: depth 0.5 m gives viser z = -0.5; yaw +90 degrees points the nose
    east, which is viser -y; positive pitch raises the nose (+z in viser); positive roll dips
    the starboard side.
    """
    hr, hp, hy = 0.5 * roll, 0.5 * pitch, 0.5 * yaw
    cr, sr = math.cos(hr), math.sin(hr)
    cp, sp = math.cos(hp), math.sin(hp)
    cy, sy = math.cos(hy), math.sin(hy)
    # q = q_z(yaw) * q_y(pitch) * q_x(roll), Hamilton product, NED frame.
    w = cr * cp * cy + sr * sp * sy
    qx = sr * cp * cy - cr * sp * sy
    qy = cr * sp * cy + sr * cp * sy
    qz = cr * cp * sy - sr * sp * cy
    return _ned_vec((x, y, z)), (w, qx, -qy, -qz)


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


def _quat_from_z_to(d: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """Shortest rotation taking +z onto unit vector ``d``; viser cylinders lie along local z."""
    dx, dy, dz = d
    # q = (1 + z.d, z x d), normalised; z x d = (-dy, dx, 0).
    w = 1.0 + dz
    if w < 1e-9:  # d is -z: any half-turn about a horizontal axis will do.
        return (0.0, 1.0, 0.0, 0.0)
    n = math.sqrt(w * w + dx * dx + dy * dy)
    return (w / n, -dy / n, dx / n, 0.0)


def _num(sample: dict, key: str, default: float = 0.0) -> float:
    """A finite float from the sample; missing, None or non-finite values give ``default``."""
    v = sample.get(key, default)
    try:
        f = float(v)
    except (TypeError, ValueError):
        return default
    return f if math.isfinite(f) else default


class VehicleView:
    """A viser server showing the vehicle, its reference pose, its thrusters and its trail.

    ``update`` is safe to call from the control loop at any rate; the scene follows at up to
    ``rate_hz``. Scene handles are exposed (``vehicle``, ``hull``, ``ghost``, ``thrusters``,
    ``thrust_vectors``, ``trail``, ``server``) so the station can add GUI or overlays, and so
    tests can read back what was pushed.

    Args:
        geometry: vehicle and pool geometry.
        host: address to bind; the default keeps the view local to the station's machine.
        port: requested port. viser moves to the next free port if it is taken; read
            :attr:`port` for the one actually used.
        rate_hz: maximum scene update rate.
        trail_length: number of past positions kept in the trail.
        trail_min_step_m: a new trail point is added only after the vehicle moved this far, so
            a vehicle holding station does not flush its history with identical points.
    """

    def __init__(
        self,
        geometry: ViewGeometry,
        host: str = "127.0.0.1",
        port: int = 8080,
        rate_hz: float = 20.0,
        *,
        trail_length: int = 400,
        trail_min_step_m: float = 0.005,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        if trail_length < 2:
            raise ValueError(f"trail_length must be at least 2, got {trail_length}")
        if not 0 <= port <= 65535:
            raise ValueError(f"port must be in 0..65535, got {port}")
        # viser's constructor blocks forever if it can never bind; an unresolvable host is the
        # likely cause, so fail fast here instead.
        try:
            socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except socket.gaierror as e:
            raise ValueError(f"cannot resolve host {host!r} for the 3D view: {e}") from e

        self.geometry = geometry
        self.rate_hz = float(rate_hz)
        self._period = 1.0 / self.rate_hz
        self._trail_min_step = float(trail_min_step_m)
        self._trail: deque[tuple[float, float, float]] = deque(maxlen=int(trail_length))

        self.server = viser.ViserServer(host=host, port=port, label="Vehicle 3D", verbose=False)
        #: The port viser actually bound; may differ from the one requested.
        self.port: int = self.server.get_port()
        self.host = host
        try:
            # The view sits in a small frame of a dark dashboard: dark, with its (empty)
            # control panel collapsed out of the way.
            self.server.gui.configure_theme(dark_mode=True, show_share_button=False)
            self.server.gui.main_panel.minimize()
            self._build_scene()
        except BaseException:
            self.server.stop()
            raise

        # The only state shared with the caller: a reference swapped by update().
        self._latest: dict | None = None
        self._closed = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="view3d-pusher", daemon=True)
        self._thread.start()
        # viser registers its own stop() with atexit; registering after it means this runs
        # first (LIFO), so at interpreter exit the pusher is stopped before the server and
        # never writes into a stopped server.
        atexit.register(self.close)

    # ------------------------------------------------------------------ scene construction

    def _build_scene(self) -> None:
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
            pv, dv = _ned_vec(p), _ned_vec(d)
            self._thruster_pos_v.append(pv)
            self._thruster_dir_v.append(dv)
            thrusters.append(
                scene.add_cylinder(
                    f"/vehicle/thruster_{i}",
                    radius=_THRUSTER_RADIUS_M,
                    height=_THRUSTER_LENGTH_M,
                    color=EFFORT_ZERO_RGB,
                    position=pv,
                    wxyz=_quat_from_z_to(dv),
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

    # ------------------------------------------------------------------ caller side

    def update(self, sample: dict) -> None:
        """Remember ``sample`` as the newest state; returns immediately.

        The dict is shallow-copied (a handful of keys) so the caller may reuse or mutate its
        own dict, and so the pusher can tell a new sample from the one it already drew by
        identity alone. No lock is taken: rebinding an attribute is atomic in CPython.
        """
        if not self._closed:
            self._latest = dict(sample)

    def close(self) -> None:
        """Stop the pusher thread, then the viser server (which frees the port). Idempotent."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        self._stop.set()
        # A render takes milliseconds; the timeout only guards against a wedged viser call.
        self._thread.join(timeout=5.0)
        self.server.stop()

    def __enter__(self) -> VehicleView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ pusher thread

    def _run(self) -> None:
        """Draw the newest sample, at most once per period.

        Each iteration starts at least one period after the previous one started, so the
        scene is never written more often than ``rate_hz``; a render slower than the period
        just lowers the rate, it never queues up work. A failing render is logged and the loop
        carries on: a bad sample must not take the view down for the rest of the run.
        """
        drawn: dict | None = None
        failures = 0
        while not self._stop.is_set():
            t0 = time.monotonic()
            sample = self._latest
            if sample is not None and sample is not drawn:
                drawn = sample
                try:
                    self._render(sample)
                except Exception:
                    failures += 1
                    # Full traceback the first time, then only occasionally: the loop runs
                    # at rate_hz and a persistent fault would otherwise flood the log.
                    if failures == 1 or failures % 100 == 0:
                        log.exception("3D view: failed to draw a sample (%d failures)", failures)
            remaining = self._period - (time.monotonic() - t0)
            if remaining > 0:
                self._stop.wait(remaining)

    def _render(self, sample: dict) -> None:
        """Write one sample into the scene handles (pusher thread only)."""
        x = _num(sample, "x_m")
        y = _num(sample, "y_m")
        depth = _num(sample, "depth_m")
        roll = math.radians(_num(sample, "roll_deg"))
        pitch = math.radians(_num(sample, "pitch_deg"))
        yaw = math.radians(_num(sample, "yaw_deg"))
        pos, wxyz = ned_to_viser_pose(x, y, depth, roll, pitch, yaw)
        ghost_pos, ghost_wxyz = ned_to_viser_pose(
            x,
            y,
            _num(sample, "depth_ref_m", depth),
            0.0,
            0.0,
            math.radians(_num(sample, "yaw_ref_deg", math.degrees(yaw))),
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
