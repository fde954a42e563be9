"""One telemetry sample as Foxglove's well-known messages: where the vehicle is, what it looks like,
and what happened.

The same messages go to the live bridge (:mod:`gcs.server.foxglove`) and into each dive's MCAP
(:mod:`gcs.recording.writer`), built with the Foxglove SDK's own message types (protobuf-encoded,
their schemas carried with them), so a dive dropped into Foxglove and the live station look the
same.

Frames. Foxglove's 3D panel draws a z-up world; the station works in NED. So the frame tree is

* ``world`` (z up, Foxglove's display frame) -> ``ned``: a fixed half-turn about x (north stays
  x, east is -y, down is -z), the same map the viser view uses;
* ``ned`` -> ``vehicle``: the estimated pose, body axes forward, starboard, down;
* ``ned`` -> ``reference``: where the controllers are asked to put the vehicle (the depth and
  heading references), drawn as a ghost.

Everything below is given in its own NED or body frame and crosses to z-up only in that one
transform, so nothing here knows about the flip.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from foxglove import messages as fm

from gcs.scene.attitude import ned_quaternion, shortest_rotation
from gcs.scene.geometry import ViewGeometry
from gcs.scene.style import (
    ARROW_RGB,
    ARROW_SATURATED_RGB,
    BUOYANCY_RGB,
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

WORLD, NED, VEHICLE, REFERENCE = "world", "ned", "vehicle", "reference"
#: The topics of the scene, live and recorded.
TRANSFORMS_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
LOG_TOPIC = "/log"
#: How often the pool is in the scene (it never moves).
POOL_PERIOD_S = 1.0
_HEAD_M = 0.05
#: An entity's lifetime: until the next message replaces it.
FOREVER = fm.Duration(sec=0, nsec=0)
#: ``world -> ned``: the half-turn about x, (w, x, y, z).
NED_IN_WORLD = (0.0, 1.0, 0.0, 0.0)
_LEVELS = {"info": fm.LogLevel.Info, "warning": fm.LogLevel.Warning, "critical": fm.LogLevel.Error}


def stamp(t_s: float) -> fm.Timestamp:
    """A Foxglove timestamp of ``t_s`` seconds (the station's clock of the message)."""
    sec = math.floor(t_s)
    return fm.Timestamp(sec=int(sec), nsec=min(999_999_999, int(round((t_s - sec) * 1e9))))


def _quat(q: tuple[float, float, float, float]) -> fm.Quaternion:
    w, x, y, z = q
    return fm.Quaternion(x=x, y=y, z=z, w=w)


def _color(rgb: Sequence[float], a: float = 1.0) -> fm.Color:
    """An 0..255 RGB colour (:mod:`gcs.scene.style`) as Foxglove's 0..1 RGBA."""
    return fm.Color(r=rgb[0] / 255, g=rgb[1] / 255, b=rgb[2] / 255, a=a)


def _vec(v: Sequence[float]) -> fm.Vector3:
    return fm.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose(p: Sequence[float] = (0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0)) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])), orientation=_quat(q))


def transforms(sample: dict, t_s: float) -> fm.FrameTransforms:
    """The frame tree at one sample: ``world -> ned`` (fixed), ``ned -> vehicle`` and
    ``ned -> reference``. Missing or non-finite values count as 0 (a reference missing: the
    vehicle's own depth and heading)."""
    ts = stamp(t_s)
    x, y = sample_float(sample, "x_m"), sample_float(sample, "y_m")
    depth = sample_float(sample, "depth_m")
    yaw = math.radians(sample_float(sample, "yaw_deg"))
    attitude = ned_quaternion(math.radians(sample_float(sample, "roll_deg")),
                              math.radians(sample_float(sample, "pitch_deg")), yaw)
    ref_yaw = math.radians(sample_float(sample, "yaw_ref_deg", math.degrees(yaw)))
    ref = (x, y, sample_float(sample, "depth_ref_m", depth))
    return fm.FrameTransforms(transforms=[
        fm.FrameTransform(timestamp=ts, parent_frame_id=WORLD, child_frame_id=NED,
                          translation=fm.Vector3(x=0.0, y=0.0, z=0.0), rotation=_quat(NED_IN_WORLD)),
        fm.FrameTransform(timestamp=ts, parent_frame_id=NED, child_frame_id=VEHICLE,
                          translation=fm.Vector3(x=x, y=y, z=depth), rotation=_quat(attitude)),
        fm.FrameTransform(timestamp=ts, parent_frame_id=NED, child_frame_id=REFERENCE,
                          translation=fm.Vector3(x=ref[0], y=ref[1], z=ref[2]),
                          rotation=_quat(ned_quaternion(0.0, 0.0, ref_yaw))),
    ])


def thrust_efforts(sample: dict, geometry: ViewGeometry) -> list[float]:
    """Each thruster's signed effort, its force over its forward limit, in [-1, 1] (a missing or
    non-finite force: 0)."""
    raw = sample.get("thrust_n") or ()
    out = []
    for i, limit in enumerate(geometry.thruster_limits_n):
        f = 0.0
        if i < len(raw):
            try:
                f = float(raw[i])
            except (TypeError, ValueError):
                f = 0.0
        f = f if math.isfinite(f) else 0.0
        out.append(max(-1.0, min(1.0, f / limit)))
    return out


def _vehicle(geometry: ViewGeometry, efforts: list[float], ts: fm.Timestamp) -> fm.SceneEntity:
    """The hull (translucent), the buoyancy block on top, each thruster coloured by its effort,
    and an arrow per working thruster along its thrust, THRUST_VECTOR_M long at effort 1, red
    at its limit."""
    block_size, block_centre = geometry.buoyancy_block()
    cubes = [
        fm.CubePrimitive(pose=_pose(), size=_vec(geometry.hull_size_m), color=_color(HULL_RGB, HULL_OPACITY)),
        fm.CubePrimitive(pose=_pose(block_centre), size=fm.Vector3(x=block_size[0], y=block_size[1], z=block_size[2]),
                         color=_color(BUOYANCY_RGB, 0.85)),
    ]
    cylinders, arrows = [], []
    for p, d, e in zip(geometry.thruster_positions_m, geometry.thruster_directions, efforts, strict=True):
        cylinders.append(fm.CylinderPrimitive(
            pose=_pose(p, shortest_rotation((0.0, 0.0, 1.0), d)),
            size=fm.Vector3(x=2 * THRUSTER_RADIUS_M, y=2 * THRUSTER_RADIUS_M, z=THRUSTER_LENGTH_M),
            bottom_scale=1.0, top_scale=1.0, color=_color(effort_color(e))))
        length = abs(e) * THRUST_VECTOR_M
        if length < 1e-6:
            continue
        along = tuple(c if e > 0 else -c for c in d)
        saturated = abs(e) >= 1.0 - SATURATION_TOL
        head = min(_HEAD_M, length)
        arrows.append(fm.ArrowPrimitive(
            pose=_pose(p, shortest_rotation((1.0, 0.0, 0.0), along)), shaft_length=length - head,
            shaft_diameter=0.016, head_length=head, head_diameter=0.044,
            color=_color(ARROW_SATURATED_RGB if saturated else ARROW_RGB)))
    return fm.SceneEntity(timestamp=ts, frame_id=VEHICLE, id="vehicle", frame_locked=True, lifetime=FOREVER,
                          cubes=cubes, cylinders=cylinders, arrows=arrows,
                          metadata=[fm.KeyValuePair(key="saturated", value=str(any(
                              abs(e) >= 1.0 - SATURATION_TOL for e in efforts)).lower())])


def _reference(geometry: ViewGeometry, ts: fm.Timestamp) -> fm.SceneEntity:
    """The ghost: the hull where the references put it, with an arrow along its heading."""
    length = geometry.hull_size_m[0]
    return fm.SceneEntity(
        timestamp=ts, frame_id=REFERENCE, id="reference", frame_locked=True, lifetime=FOREVER,
        cubes=[fm.CubePrimitive(pose=_pose(), size=_vec(geometry.hull_size_m),
                                color=_color(GHOST_RGB, GHOST_OPACITY))],
        arrows=[fm.ArrowPrimitive(pose=_pose(), shaft_length=0.5 * length + 0.1, shaft_diameter=0.012,
                                  head_length=_HEAD_M, head_diameter=0.04, color=_color(GHOST_RGB))])


def _pool(geometry: ViewGeometry, ts: fm.Timestamp) -> fm.SceneEntity:
    """The water surface, the floor (when known) and a depth scale at the pool's north-west
    corner, a tick and a label every SCALE_STEP_M, in the NED frame."""
    north, east = geometry.pool_size_m
    cubes = [fm.CubePrimitive(pose=_pose((0.0, 0.0, 0.0)), size=fm.Vector3(x=north, y=east, z=0.002),
                              color=_color(WATER_RGB, 0.2))]
    if geometry.floor_depth_m is not None:
        cubes.append(fm.CubePrimitive(pose=_pose((0.0, 0.0, float(geometry.floor_depth_m) + 0.01)),
                                      size=fm.Vector3(x=north, y=east, z=0.02),
                                      color=_color(FLOOR_RGB, 0.5)))
    bottom = geometry.floor_depth_m or 2.0
    x, y = 0.5 * north, -0.5 * east  # north edge, west side
    ticks = [i * SCALE_STEP_M for i in range(int(math.floor(bottom / SCALE_STEP_M + 1e-9)) + 1)]
    points = [fm.Point3(x=x, y=y, z=0.0), fm.Point3(x=x, y=y, z=bottom)]
    for d in ticks:
        points += [fm.Point3(x=x, y=y, z=d), fm.Point3(x=x, y=y + 0.06, z=d)]
    line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineList, pose=_pose(), thickness=0.006,
                            scale_invariant=False, points=points, color=_color(SCALE_RGB))
    texts = [fm.TextPrimitive(pose=_pose((x, y - 0.02, d)), billboard=True, font_size=14.0, scale_invariant=True,
                              color=_color(SCALE_RGB), text=f"{d:.2f} m") for d in ticks]
    texts += [fm.TextPrimitive(pose=_pose((0.5 * north, 0.0, -0.02)), billboard=True, font_size=16.0,
                               scale_invariant=True, color=_color(SCALE_RGB), text="N"),
              fm.TextPrimitive(pose=_pose((0.0, 0.5 * east, -0.02)), billboard=True, font_size=16.0,
                               scale_invariant=True, color=_color(SCALE_RGB), text="E")]
    return fm.SceneEntity(timestamp=ts, frame_id=NED, id="pool", frame_locked=True, lifetime=FOREVER, cubes=cubes,
                          lines=[line], texts=texts)


def scene(sample: dict, geometry: ViewGeometry, t_s: float, pool: bool = True) -> fm.SceneUpdate:
    """The scene at one sample: the vehicle and the reference ghost, and with ``pool`` the pool.
    Each entity replaces the one of the same id and stays until then, so the pool, which never
    moves, is sent only now and then (POOL_PERIOD_S: a third of a scene's cost) and a subscriber
    that joins late has it within that."""
    ts = stamp(t_s)
    entities = [_vehicle(geometry, thrust_efforts(sample, geometry), ts), _reference(geometry, ts)]
    if pool:
        entities.append(_pool(geometry, ts))
    return fm.SceneUpdate(entities=entities)


def log_entry(code: str, severity: str, message: str, t_s: float) -> fm.Log:
    """A station event as a Foxglove log line: info, warning, critical as Info, Warning, Error;
    the event's code is the line's name."""
    return fm.Log(timestamp=stamp(t_s), level=_LEVELS.get(severity, fm.LogLevel.Unknown), message=message,
                  name=code, file="", line=0)
