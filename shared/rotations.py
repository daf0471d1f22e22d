"""Rotations, defined once: quaternions (x, y, z, w), Euler angles (roll, pitch, yaw) intrinsic Z-Y-X.

``R_WB = Rz(yaw) Ry(pitch) Rx(roll)`` takes body-frame vectors into the world frame (z up). The
tilt helpers work on plain tuples because the gait calls them per foot at the control rate, where
four scalar products are faster than a numpy call.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Rows3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def quat_to_matrix(q_xyzw: tuple[float, float, float, float] | FloatArray) -> FloatArray:
    """(3, 3) rotation matrix R (B -> W) of a unit quaternion ordered (x, y, z, w)."""
    x, y, z, w = (float(c) for c in q_xyzw)
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0.0 else 0.0
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def rpy_zyx(quat_xyzw: tuple[float, ...]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad], intrinsic Z-Y-X, of a unit quaternion (x, y, z, w)."""
    x, y, z, w = quat_xyzw
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rpy_to_matrix(rpy: npt.ArrayLike) -> FloatArray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(m: FloatArray) -> FloatArray:
    """Inverse of :func:`rpy_to_matrix` (pitch in [-π/2, π/2])."""
    pitch = math.asin(max(-1.0, min(1.0, -float(m[2, 0]))))
    roll = math.atan2(float(m[2, 1]), float(m[2, 2]))
    yaw = math.atan2(float(m[1, 0]), float(m[0, 0]))
    return np.array([roll, pitch, yaw])


def rpy_to_quat_xyzw(rpy: npt.ArrayLike) -> FloatArray:
    """Quaternion (x, y, z, w) of Rz(yaw) Ry(pitch) Rx(roll), w >= 0."""
    r, p, y = (0.5 * float(v) for v in np.asarray(rpy, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    q = np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )
    return q if q[3] >= 0 else -q


def wrap_angle(a: float) -> float:
    """Angle in [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def tilt_matrix(roll_rad: float, pitch_rad: float) -> Rows3:
    """Rows of the rotation ``Ry(pitch) Rx(roll)`` taking B vectors into the yaw frame H.

    H shares B's origin and heading but is level (z along gravity up); with Z-Y-X Euler angles
    ``R_WB = Rz(yaw) Ry(pitch) Rx(roll)``, so ``p_H = tilt @ p_B`` and ``p_B = tilt.T @ p_H``.
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    return ((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr))


def to_level(tilt: Rows3, p: tuple[float, float, float] | list[float]) -> list[float]:
    """``tilt @ p``: a point in B expressed in H."""
    x, y, z = p
    return [r[0] * x + r[1] * y + r[2] * z for r in tilt]


def to_body(tilt: Rows3, p: tuple[float, float, float] | list[float]) -> list[float]:
    """``tilt.T @ p``: a point in H expressed in B."""
    x, y, z = p
    (a, b, c), (d, e, f), (g, h, i) = tilt
    return [a * x + d * y + g * z, b * x + e * y + h * z, c * x + f * y + i * z]
