"""A creature's state read from the engine, compiled: every array of a control tick's
`DynamicState` gathered from the engine's own arrays in one call (`MujocoCreature.read_state`).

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
) -> tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray,
]:  # fmt: skip
    """The root's position (3,), w-first quaternion (4,), linear velocity (3,), up (3,),
    frame (3, 3: `xmat[root_body]`) and angular velocity in that frame (3,);
    the legs' joint angles (L, J: `joint_qpos` (L, J), -1 in a slot a leg does not have,
    which reads 0); the feet (L, 3: `foot_sites`); the supports' reference points (S, 3:
    the sites, then the bodies); the trunk segments' joints behind the root (B-1, 3)."""
    r, v = root_qpos, root_dof
    root_pos = qpos[r : r + 3].copy()
    root_quat = qpos[r + 3 : r + 7].copy()
    root_vel = qvel[v : v + 3].copy()
    root_frame = xmat[root_body].copy().reshape(3, 3)
    root_spin = qvel[v + 3 : v + 6].copy()
    w, x, y, z = qpos[r + 3], qpos[r + 4], qpos[r + 5], qpos[r + 6]
    root_up = np.empty(3)
    root_up[0] = 2 * (x * z + w * y)
    root_up[1] = 2 * (y * z - w * x)
    root_up[2] = 1 - 2 * (x * x + y * y)
    legs, joints = joint_qpos.shape
    joint_q = np.zeros((legs, joints))
    for leg in range(legs):
        for k in range(joints):
            if joint_qpos[leg, k] >= 0:
                joint_q[leg, k] = qpos[joint_qpos[leg, k]]
    feet = np.empty((foot_sites.shape[0], 3))
    for i in range(foot_sites.shape[0]):
        feet[i] = site_xpos[foot_sites[i]]
    n_sites = support_sites.shape[0]
    supports = np.empty((n_sites + support_bodies.shape[0], 3))
    for i in range(n_sites):
        supports[i] = site_xpos[support_sites[i]]
    for i in range(support_bodies.shape[0]):
        supports[n_sites + i] = xpos[support_bodies[i]]
    segments = np.empty((segment_bodies.shape[0], 3))
    for i in range(segment_bodies.shape[0]):
        segments[i] = xpos[segment_bodies[i]]
    return (
        root_pos, root_quat, root_vel, root_up, root_frame, root_spin, joint_q, feet, supports,
        segments,
    )  # fmt: skip


def warm_up(only: str | None = None) -> None:
    """Build it for the argument types every call passes: a free root and one one-joint
    leg, one support site and no support body or segment."""
    index = np.zeros(1, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    qpos = np.array([0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 0.2])
    read_state(
        qpos, np.zeros(7), np.zeros((2, 3)), np.zeros((2, 9)), np.zeros((1, 3)), 1, 0, 0,
        np.full((1, 1), 7, dtype=np.int64), index, index, none, none,
    )  # fmt: skip
