"""Axes, rotations and key frames shared by the exporters.

The engine is z-up; glTF and BVH are y-up: a point (x, y, z) becomes (x, z, -y), a rotation
−90° about x. Quaternions here are w-first, as the engine's."""

from __future__ import annotations

import numpy as np

__all__ = [
    "Z_TO_Y",
    "Z_TO_Y_QUAT",
    "key_frames",
    "quat_conj",
    "quat_mul",
    "quat_rotate",
    "quat_to_matrix",
    "relative_poses",
]

Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
Z_TO_Y_QUAT = np.array([np.sqrt(0.5), -np.sqrt(0.5), 0.0, 0.0])  # −90° about x


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a ⊗ b over the leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors `v` (..., 3) by unit quaternions `q` (..., 4)."""
    u, w = q[..., 1:], q[..., :1]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def relative_poses(
    parent_pos: np.ndarray, parent_quat: np.ndarray, pos: np.ndarray, quat: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Child poses in their parents' frames: parent⁻¹ · child."""
    inv = quat_conj(parent_quat)
    return quat_rotate(inv, pos - parent_pos), quat_mul(inv, quat)


def key_frames(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the recorded samples nearest to every 1/fps from the first, the last
    sample always among them, each once: key times land on recorded samples exactly."""
    span = float(t[-1] - t[0])
    wanted = t[0] + np.arange(int(np.floor(span * fps + 1e-9)) + 1) / fps
    idx = np.clip(np.searchsorted(t, wanted), 0, len(t) - 1)
    lower = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[lower] - wanted) <= np.abs(t[idx] - wanted), lower, idx)
    return np.unique(np.append(idx, len(t) - 1))
