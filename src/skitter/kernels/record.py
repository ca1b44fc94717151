"""A control tick's recorded row, compiled: every per-tick array of the run's record written
in one call (`Recorder.observe`), and the creature's momentum, which the row holds, from
the engine's body velocities (`momentum`, `MujocoCreature.creature_momentum`). The parts'
poses and their kinematic copies' are written in the same call, by kernels/display.py
`record_poses` (its own call cost as much again as its work).

The numpy reference is `Recorder.add` (copies, so equal to the bit) with the momentum from
the engine's own subtree velocities (`mj_subtreeVel`): the same sum over the creature's
bodies, m v at each body's centre of mass, in another order, so equal within rounding;
and `KinematicDisplay.record` for the poses.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from skitter.kernels.display import RecordInputs, example_record_inputs, record_poses

__all__ = ["momentum", "record_row", "warm_up"]


@njit(cache=True, nogil=True)
def momentum(
    cvel: np.ndarray,
    xipos: np.ndarray,
    subtree_com: np.ndarray,
    body_mass: np.ndarray,
    bodies: np.ndarray,
    centre: int,
) -> np.ndarray:
    """Linear momentum (3,) of `bodies`: each body's mass times the velocity of its centre of
    mass, from the engine's com-based velocities `cvel` (nbody, 6: angular, then linear, at
    the tree's centre of mass, `subtree_com[centre]`)."""
    c = subtree_com[centre]
    out = np.zeros(3)
    for b in bodies:
        w0, w1, w2 = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        d0, d1, d2 = xipos[b, 0] - c[0], xipos[b, 1] - c[1], xipos[b, 2] - c[2]
        m = body_mass[b]
        out[0] += m * (cvel[b, 3] - (d1 * w2 - d2 * w1))
        out[1] += m * (cvel[b, 4] - (d2 * w0 - d0 * w2))
        out[2] += m * (cvel[b, 5] - (d0 * w1 - d1 * w0))
    return out


@njit(cache=True, nogil=True, inline="always")
def _rows(dest: np.ndarray, i: int, src: np.ndarray) -> None:
    """Row `i` of `dest` (n, K, C) from `src` (K, C), cast to `dest`'s type."""
    for k in range(src.shape[0]):
        for j in range(src.shape[1]):
            dest[i, k, j] = src[k, j]


@njit(cache=True, nogil=True, inline="always")
def _row(dest: np.ndarray, i: int, src: np.ndarray) -> None:
    """Row `i` of `dest` (n, K) from `src` (K,), cast to `dest`'s type."""
    for k in range(src.shape[0]):
        dest[i, k] = src[k]


@njit(cache=True, nogil=True, inline="always")
def _taken(dest: np.ndarray, i: int, table: np.ndarray, ids: np.ndarray) -> None:
    """Row `i` of `dest` (n, K, C) from the rows `ids` (K,) of `table`."""
    for k in range(ids.shape[0]):
        for j in range(dest.shape[2]):
            dest[i, k, j] = table[ids[k], j]


@njit(cache=True, nogil=True)
def record_row(
    rows: tuple,
    i: int,
    time: float,
    walking: bool,
    root_pos: np.ndarray,
    root_quat: np.ndarray,
    foot_pos: np.ndarray,
    support_pos: np.ndarray,
    joint_q: np.ndarray,
    segment_pos: np.ndarray,
    kin_root_pos: np.ndarray,
    kin_root_rot: np.ndarray,
    kin_feet: np.ndarray,
    planted: np.ndarray,
    anchors: np.ndarray,
    surface: np.ndarray,
    root_force: np.ndarray,
    grip_torque: np.ndarray,
    command: np.ndarray,
    kin_q: np.ndarray,
    appendage_q: np.ndarray,
    xpos: np.ndarray,
    xquat: np.ndarray,
    support_bodies: np.ndarray,
    scenery_bodies: np.ndarray,
    cloth_nodes: np.ndarray,
    cvel: np.ndarray,
    xipos: np.ndarray,
    subtree_com: np.ndarray,
    body_mass: np.ndarray,
    creature_bodies: np.ndarray,
    centre: int,
    poses: RecordInputs,
) -> None:
    """Row `i` of `rows` (recorder.py `ROW_FIELDS`, in that order) from the tick's state,
    what the controller decided, and the engine's poses (the supports', the moving scenery's,
    the cloth's nodes, the creature's parts') and body velocities (the creature's
    momentum). `poses` are `record_poses`' inputs but the engine's frames (`xpos`,
    `xquat`, these) and its rows (`KinematicDisplay.record_inputs`)."""
    (
        t, body_pos, body_quat, kin_body_pos, foot_rows, kin_foot_pos, foot_attached,
        foot_surface, anchor_pos, support_rows, momentum_rows, root_force_rows, grip_rows,
        walking_rows, command_rows, kin_forward, kin_q_rows, q_rows, appendage_rows,
        trunk_pos, support_quat, scenery_pos, scenery_quat, cloth_pos, part_pos, part_quat,
        kin_part_pos, kin_part_quat,
    ) = rows  # fmt: skip
    if part_pos.shape[1]:
        parts, base_pos, base_rot, chain, lengths, kin_pos, kin_rot, root, legs = poses
        record_poses(
            xpos, xquat, parts, base_pos, base_rot, chain, lengths, kin_pos, kin_rot, root,
            legs, part_pos[i], part_quat[i], kin_part_pos[i], kin_part_quat[i],
        )  # fmt: skip
    t[i] = time
    walking_rows[i] = walking
    _row(body_pos, i, root_pos)
    _row(body_quat, i, root_quat)
    _row(kin_body_pos, i, kin_root_pos)
    _rows(foot_rows, i, foot_pos)
    _rows(kin_foot_pos, i, kin_feet)
    _row(foot_attached, i, planted)
    _row(foot_surface, i, surface)
    _rows(anchor_pos, i, anchors)
    _rows(support_rows, i, support_pos)
    _row(momentum_rows, i, momentum(cvel, xipos, subtree_com, body_mass, creature_bodies, centre))
    _row(root_force_rows, i, root_force)
    _row(grip_rows, i, grip_torque)
    _row(command_rows, i, command)
    for k in range(3):
        kin_forward[i, k] = kin_root_rot[k, 0]
    _rows(kin_q_rows, i, kin_q)
    _rows(q_rows, i, joint_q)
    _row(appendage_rows, i, appendage_q)
    for k in range(3):
        trunk_pos[i, 0, k] = root_pos[k]
    for s in range(segment_pos.shape[0]):
        for k in range(3):
            trunk_pos[i, s + 1, k] = segment_pos[s, k]
    _taken(support_quat, i, xquat, support_bodies)
    _taken(scenery_pos, i, xpos, scenery_bodies)
    _taken(scenery_quat, i, xquat, scenery_bodies)
    _rows(cloth_pos, i, cloth_nodes)


def example_rows(n: int, legs: int, joints: int) -> tuple[np.ndarray, ...]:
    """Rows of every field's type (recorder.py `ROW_FIELDS`): `n` ticks, one support, one
    segment and none of the rest's."""
    f8, f4 = np.float64, np.float32
    return (
        np.zeros(n), np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3)),
        np.zeros((n, legs, 3)), np.zeros((n, legs, 3)), np.zeros((n, legs), np.bool_),
        np.zeros((n, legs), np.int16), np.zeros((n, legs, 3)), np.zeros((n, 1, 3)),
        np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, np.bool_),
        np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, legs, joints), f8),
        np.zeros((n, legs, joints), f8), np.zeros((n, 0)), np.zeros((n, 1, 3)),
        np.zeros((n, 1, 4), f4), np.zeros((n, 0, 3), f4), np.zeros((n, 0, 4), f4),
        np.zeros((n, 0, 3), f4), np.zeros((n, 2, 3), f4), np.zeros((n, 2, 4), f4),
        np.zeros((n, 2, 3), f4), np.zeros((n, 2, 4), f4),
    )  # fmt: skip


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: one one-joint leg on one
    support, with no appendage, moving scenery or cloth, in two parts."""
    bodies = np.array([1], dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    cvel, xipos, com, mass = np.zeros((2, 6)), np.zeros((2, 3)), np.zeros((2, 3)), np.ones(2)
    if only != "record_row":
        momentum(cvel, xipos, com, mass, bodies, 1)
    if only != "momentum":
        record_row(
            example_rows(2, 1, 1), 0, 0.0, True, np.zeros(3), np.zeros(4), np.zeros((1, 3)),
            np.zeros((1, 3)), np.zeros((1, 1)), np.zeros((0, 3)), np.zeros(3), np.eye(3),
            np.zeros((1, 3)), np.zeros(1, np.bool_), np.zeros((1, 3)), np.zeros(1, np.int64),
            np.zeros(3), np.zeros(3), np.zeros(3), np.zeros((1, 1)), np.zeros(0),
            np.zeros((2, 3)), np.zeros((2, 4)), bodies, none, np.zeros((0, 3)), cvel, xipos,
            com, mass, bodies, 1, example_record_inputs(),
        )  # fmt: skip
