"""Small vectorised rotation helpers (numpy only). Quaternions are w-first."""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "axis_angle_matrices",
    "clamp",
    "cross",
    "frame_from_forward_up",
    "matrix_to_quat",
    "normalize",
    "plane_axes",
    "quat_to_matrix",
    "unit",
]


_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def clamp(x: np.ndarray, lo: np.ndarray | float, hi: np.ndarray | float) -> np.ndarray:
    """np.clip as two ufuncs: np.clip's Python-level wrappers cost more than its work on
    the few numbers of a control tick."""
    return np.minimum(np.maximum(x, lo), hi)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis; np.cross is slow on the small arrays used here."""
    return a[..., _I1] * b[..., _I2] - a[..., _I2] * b[..., _I1]


def plane_axes(direction: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Axes (2, 3) of the plane normal to unit `up`: `direction` in it and, counter-clockwise
    about `up`, its left."""
    e1 = direction - direction.dot(up) * up
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(up, e1)])


def normalize(v: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Unit vectors along the last axis; zero vectors stay zero."""
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return v / np.maximum(n, eps)


def axis_angle_matrices(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) for unit `axes` (..., 3) and `angles` (...)."""
    x, y, z = axes[..., 0], axes[..., 1], axes[..., 2]
    c, s = np.cos(angles), np.sin(angles)
    t = 1.0 - c
    R = np.empty((*angles.shape, 3, 3))
    R[..., 0, 0] = c + x * x * t
    R[..., 0, 1] = x * y * t - z * s
    R[..., 0, 2] = x * z * t + y * s
    R[..., 1, 0] = y * x * t + z * s
    R[..., 1, 1] = c + y * y * t
    R[..., 1, 2] = y * z * t - x * s
    R[..., 2, 0] = z * x * t - y * s
    R[..., 2, 1] = z * y * t + x * s
    R[..., 2, 2] = c + z * z * t
    return R


def unit(v: np.ndarray) -> np.ndarray:
    """One 3-vector made unit length (cheaper than `normalize` for a single vector)."""
    return v / max(math.sqrt(float(v @ v)), 1e-12)


def frame_from_forward_up(forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) with columns (forward, left, up); forward is made orthogonal
    to up. For one frame: the controller builds two every tick."""
    z = unit(up)
    x = unit(forward - float(forward @ z) * z)
    R = np.empty((3, 3))
    R[:, 0] = x
    R[:, 1] = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
    R[:, 2] = z
    return R


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion (4,), w-first, of one rotation matrix, in plain floats (fast for one)."""
    m00, m01, m02 = float(R[0, 0]), float(R[0, 1]), float(R[0, 2])
    m10, m11, m12 = float(R[1, 0]), float(R[1, 1]), float(R[1, 2])
    m20, m21, m22 = float(R[2, 0]), float(R[2, 1]), float(R[2, 2])
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * (tr + 1.0) ** 0.5
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * (1.0 + m00 - m11 - m22) ** 0.5
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * (1.0 + m11 - m00 - m22) ** 0.5
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * (1.0 + m22 - m00 - m11) ** 0.5
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    out = np.array(q)
    out /= np.sqrt((out * out).sum())
    return -out if out[0] < 0 else out


def quat_up(q: np.ndarray) -> np.ndarray:
    """The local z axis in the world (..., 3) of unit w-first quaternions (..., 4): the up
    of a free joint's body read from its quaternion (unnormalised, as the engine keeps it)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of w-first quaternions (..., 4)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty((*q.shape[:-1], 3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R
