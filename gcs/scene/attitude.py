"""Attitude maths shared by every drawing of the vehicle, in the station's conventions.

Earth frame NED (x north, y east, z down), body frame x forward, y starboard, z down, attitude
as ZYX Euler angles (Fossen): ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body vectors into NED.
Quaternions are ``(w, x, y, z)``, Hamilton products.
"""

from __future__ import annotations

import math

Quaternion = tuple[float, float, float, float]


def ned_quaternion(roll: float, pitch: float, yaw: float) -> Quaternion:
    """The body-to-NED rotation of ZYX Euler angles (rad): ``q_z(yaw) q_y(pitch) q_x(roll)``."""
    hr, hp, hy = 0.5 * roll, 0.5 * pitch, 0.5 * yaw
    cr, sr = math.cos(hr), math.sin(hr)
    cp, sp = math.cos(hp), math.sin(hp)
    cy, sy = math.cos(hy), math.sin(hy)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def shortest_rotation(a: tuple[float, float, float], d: tuple[float, float, float]) -> Quaternion:
    """The shortest rotation taking unit vector ``a`` onto unit vector ``d``.

    ``q = (1 + a.d, a x d)``, normalised. Opposite vectors have no shortest rotation; any
    half-turn about an axis normal to ``a`` will do, and the one chosen is fixed (so a drawing
    does not flicker between two)."""
    ax, ay, az = a
    dx, dy, dz = d
    w = 1.0 + ax * dx + ay * dy + az * dz
    cx, cy, cz = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx
    if w < 1e-9:
        # a normal to a: a x e for the basis vector e least aligned with a
        basis = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        e = min(basis, key=lambda v: abs(v[0] * ax + v[1] * ay + v[2] * az))
        cx, cy, cz = ay * e[2] - az * e[1], az * e[0] - ax * e[2], ax * e[1] - ay * e[0]
        n = math.sqrt(cx * cx + cy * cy + cz * cz)
        return (0.0, cx / n, cy / n, cz / n)
    n = math.sqrt(w * w + cx * cx + cy * cy + cz * cz)
    return (w / n, cx / n, cy / n, cz / n)
