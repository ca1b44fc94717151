"""A creature's state read from the engine, compiled: every array of a control tick's
`DynamicState` gathered from the engine's own arrays in one call (`MujocoCreature.read_state`),
written into one flat slab in the order of `DynamicState`'s arrays (a returned array would be
boxed anew at every call).

The numpy reference is `MujocoCreature.read_state_reference`, which this mirrors: copies
and gathers, and the root's up from its quaternion by the same products in the same order,
so the two are equal to the bit. The root's angular velocity is handed out as the free
joint's (in the root's frame) with a copy of that frame: `DynamicState.root_angvel` turns
it into the world's by numpy's product (BLAS's rounding), only where it is read (the grip).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["read_state", "warm_up"]


@njit(cache=True, nogil=True)
def read_state(
    qpos: np.ndarray,
    qvel: np.ndarray,
    xpos: np.ndarray,
    xmat: np.ndarray,
    site_xpos: np.ndarray,
    root_body: int,
    root_qpos: int,
    root_dof: int,
    joint_qpos: np.ndarray,
    foot_sites: np.ndarray,
    support_sites: np.ndarray,
    support_bodies: np.ndarray,
    segment_bodies: np.ndarray,
    out: np.ndarray,
) -> int:
    """Into `out`, in order: the root's position (3,), w-first quaternion (4,), linear
    velocity (3,), up (3,), frame (3, 3: `xmat[root_body]`, row-major) and angular velocity
    in that frame (3,); the legs' joint angles (L, J: `joint_qpos` (L, J), -1 in a slot a
    leg does not have, which reads 0); the feet (L, 3: `foot_sites`); the supports'
    reference points (S, 3: the sites, then the bodies); the trunk segments' joints behind
    the root (B-1, 3). Returns how many values it wrote."""
    r, v = root_qpos, root_dof
    for i in range(3):
        out[i] = qpos[r + i]  # position
        out[7 + i] = qvel[v + i]  # linear velocity
        out[22 + i] = qvel[v + 3 + i]  # angular velocity, root frame
    for i in range(4):
        out[3 + i] = qpos[r + 3 + i]
    w, x, y, z = qpos[r + 3], qpos[r + 4], qpos[r + 5], qpos[r + 6]
    out[10] = 2 * (x * z + w * y)
    out[11] = 2 * (y * z - w * x)
    out[12] = 1 - 2 * (x * x + y * y)
    for i in range(9):
        out[13 + i] = xmat[root_body, i]
    at = 25
    legs, joints = joint_qpos.shape
    for leg in range(legs):
        for k in range(joints):
            slot = joint_qpos[leg, k]
            out[at] = qpos[slot] if slot >= 0 else 0.0
            at += 1
    at = _gather(out, at, site_xpos, foot_sites)
    at = _gather(out, at, site_xpos, support_sites)
    at = _gather(out, at, xpos, support_bodies)
    return _gather(out, at, xpos, segment_bodies)


@njit(cache=True, nogil=True, inline="always")
def _gather(out: np.ndarray, at: int, points: np.ndarray, rows: np.ndarray) -> int:
    """Rows `rows` of `points` (N, 3) into `out` from `at`; the offset after them."""
    for i in range(rows.shape[0]):
        for j in range(3):
            out[at] = points[rows[i], j]
            at += 1
    return at


def warm_up(only: str | None = None) -> None:
    """Build it for the argument types every call passes: a free root and one one-joint
    leg, one support site and no support body or segment."""
    index = np.zeros(1, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    qpos = np.array([0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 0.2])
    read_state(
        qpos, np.zeros(7), np.zeros((2, 3)), np.zeros((2, 9)), np.zeros((1, 3)), 1, 0, 0,
        np.full((1, 1), 7, dtype=np.int64), index, index, none, none, np.zeros(32),
    )  # fmt: skip
