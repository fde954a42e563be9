"""Frame maths for the 3D view: NED/FRD vectors and poses into viser's z-up world, and the
quaternions the scene's nodes need.

The station works in Fossen/SNAME conventions: earth frame NED (x north, y east, z down), body
frame x forward, y starboard, z down, attitude as ZYX Euler angles. viser's world is z-up, so
everything crosses :func:`ned_to_viser_pose` (for poses) or :func:`ned_vec` (for body-frame
vectors such as thruster positions) exactly once, and nothing else in the view knows about the
flip. Pure functions of numbers, so they are tested without a server.
"""

from __future__ import annotations

from typing import Any

from gcs.scene.attitude import ned_quaternion, shortest_rotation


def ned_vec(v: Any) -> tuple[float, float, float]:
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
    w, qx, qy, qz = ned_quaternion(roll, pitch, yaw)
    return ned_vec((x, y, z)), (w, qx, -qy, -qz)


def quat_from_z_to(d: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """Shortest rotation taking +z onto unit vector ``d``; viser cylinders lie along local z."""
    return shortest_rotation((0.0, 0.0, 1.0), d)
