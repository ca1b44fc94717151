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

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit
from numpy.lib.stride_tricks import as_strided

from skitter.kernels import RECORD_KINDS, ROW_FIELDS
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
def _put(row: np.ndarray, at: int, src: np.ndarray) -> None:
    """`src` (K,) into `row` from column `at`, cast to `row`'s type."""
    for k in range(src.shape[0]):
        row[at + k] = src[k]


@njit(cache=True, nogil=True, inline="always")
def _put2(row: np.ndarray, at: int, src: np.ndarray) -> None:
    """`src` (K, C) into `row` from column `at`, row-major, cast to `row`'s type."""
    n = src.shape[1]
    for k in range(src.shape[0]):
        for j in range(n):
            row[at + k * n + j] = src[k, j]


@njit(cache=True, nogil=True, inline="always")
def _taken(row: np.ndarray, at: int, table: np.ndarray, ids: np.ndarray) -> None:
    """The rows `ids` (K,) of `table` into `row` from column `at`, row-major."""
    n = table.shape[1]
    for k in range(ids.shape[0]):
        for j in range(n):
            row[at + k * n + j] = table[ids[k], j]


@njit(cache=True, nogil=True, inline="always")
def _rows_of(row: np.ndarray, at: int, rows: int, columns: int) -> np.ndarray:
    """The columns of `row` from `at` as (`rows`, `columns`), a view (numba reshapes
    only arrays it knows contiguous)."""
    step = row.strides[0]
    return as_strided(row[at:], shape=(rows, columns), strides=(columns * step, step))


# Each field's place in `record_row`'s `at` (kernels/__init__.py `ROW_FIELDS`).
_AT = {name: k for k, name in enumerate(ROW_FIELDS)}
_T, _BODY_POS, _BODY_QUAT, _KIN_BODY_POS = (_AT[n] for n in ROW_FIELDS[:4])
_FOOT_POS, _KIN_FOOT_POS, _FOOT_ATTACHED, _FOOT_SURFACE = (_AT[n] for n in ROW_FIELDS[4:8])
_ANCHOR_POS, _SUPPORT_POS, _MOMENTUM, _ROOT_FORCE = (_AT[n] for n in ROW_FIELDS[8:12])
_GRIP_TORQUE, _WALKING, _COMMAND, _KIN_FORWARD = (_AT[n] for n in ROW_FIELDS[12:16])
_KIN_Q, _Q, _APPENDAGE_Q, _TRUNK_POS = (_AT[n] for n in ROW_FIELDS[16:20])
_SUPPORT_QUAT, _SCENERY_POS, _SCENERY_QUAT, _CLOTH_POS = (_AT[n] for n in ROW_FIELDS[20:24])
_PART_POS, _PART_QUAT, _KIN_PART_POS, _KIN_PART_QUAT = (_AT[n] for n in ROW_FIELDS[24:])


@njit(cache=True, nogil=True)
def record_row(
    floats: np.ndarray,
    singles: np.ndarray,
    flags: np.ndarray,
    small: np.ndarray,
    at: np.ndarray,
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
    """Row `i` of the record (recorder.py) from the tick's state, what the controller
    decided, and the engine's poses (the supports', the moving scenery's, the cloth's
    nodes, the creature's parts') and body velocities (the creature's momentum): into line
    `i` of the stacks of each dtype (`floats`, `singles`, `flags`, `small`:
    kernels/__init__.py `RECORD_KINDS`), each field (`ROW_FIELDS`, in that order) from
    its first column `at[k, 0]`, `at[k, 1]` columns wide. `poses` are `record_poses`'
    inputs but the engine's frames (`xpos`, `xquat`, these) and its rows
    (`KinematicDisplay.record_inputs`)."""
    f8, f4, rb, ri = floats[i], singles[i], flags[i], small[i]
    parts = at[_PART_POS, 1] // 3
    if parts:
        ids, base_pos, base_rot, chain, lengths, kin_pos, kin_rot, root, legs = poses
        record_poses(
            xpos, xquat, ids, base_pos, base_rot, chain, lengths, kin_pos, kin_rot, root, legs,
            _rows_of(f4, at[_PART_POS, 0], parts, 3), _rows_of(f4, at[_PART_QUAT, 0], parts, 4),
            _rows_of(f4, at[_KIN_PART_POS, 0], parts, 3),
            _rows_of(f4, at[_KIN_PART_QUAT, 0], parts, 4),
        )  # fmt: skip
    f8[at[_T, 0]] = time
    rb[at[_WALKING, 0]] = walking
    _put(f8, at[_BODY_POS, 0], root_pos)
    _put(f8, at[_BODY_QUAT, 0], root_quat)
    _put(f8, at[_KIN_BODY_POS, 0], kin_root_pos)
    _put2(f8, at[_FOOT_POS, 0], foot_pos)
    _put2(f8, at[_KIN_FOOT_POS, 0], kin_feet)
    _put(rb, at[_FOOT_ATTACHED, 0], planted)
    _put(ri, at[_FOOT_SURFACE, 0], surface)
    _put2(f8, at[_ANCHOR_POS, 0], anchors)
    _put2(f8, at[_SUPPORT_POS, 0], support_pos)
    pull = momentum(cvel, xipos, subtree_com, body_mass, creature_bodies, centre)
    _put(f8, at[_MOMENTUM, 0], pull)
    _put(f8, at[_ROOT_FORCE, 0], root_force)
    _put(f8, at[_GRIP_TORQUE, 0], grip_torque)
    _put(f8, at[_COMMAND, 0], command)
    forward = at[_KIN_FORWARD, 0]
    for k in range(3):
        f8[forward + k] = kin_root_rot[k, 0]
    _put2(f8, at[_KIN_Q, 0], kin_q)
    _put2(f8, at[_Q, 0], joint_q)
    _put(f8, at[_APPENDAGE_Q, 0], appendage_q)
    _put(f8, at[_TRUNK_POS, 0], root_pos)
    _put2(f8, at[_TRUNK_POS, 0] + 3, segment_pos)
    _taken(f4, at[_SUPPORT_QUAT, 0], xquat, support_bodies)
    _taken(f4, at[_SCENERY_POS, 0], xpos, scenery_bodies)
    _taken(f4, at[_SCENERY_QUAT, 0], xquat, scenery_bodies)
    _put2(f4, at[_CLOTH_POS, 0], cloth_nodes)


def example_stacks(n: int) -> list[np.ndarray]:
    """`record_row`'s stacks (kernels/__init__.py `RECORD_KINDS`), `n` ticks of a hundred
    columns each, and its `at`: every field at column 0, two parts wide."""
    at = np.zeros((len(ROW_FIELDS), 2), dtype=np.int64)
    at[_PART_POS, 1] = 6
    return [*(np.zeros((n, 100), dtype=kind) for kind in RECORD_KINDS), at]


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: one one-joint leg on one
    support, with no appendage, moving scenery or cloth, in two parts."""
    bodies = np.array([1], dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    cvel, xipos, com, mass = np.zeros((2, 6)), np.zeros((2, 3)), np.zeros((2, 3)), np.ones(2)
    if only != "record_row":
        momentum(cvel, xipos, com, mass, bodies, 1)
    if only != "momentum":
        row: Callable[..., Any] = record_row  # (the stacks' list is not typed by place)
        row(
            *example_stacks(2), 0, 0.0, True, np.zeros(3), np.zeros(4), np.zeros((1, 3)),
            np.zeros((1, 3)), np.zeros((1, 1)), np.zeros((0, 3)), np.zeros(3), np.eye(3),
            np.zeros((1, 3)), np.zeros(1, np.bool_), np.zeros((1, 3)), np.zeros(1, np.int64),
            np.zeros(3), np.zeros(3), np.zeros(3), np.zeros((1, 1)), np.zeros(0),
            np.zeros((2, 3)), np.zeros((2, 4)), bodies, none, np.zeros((0, 3)), cvel, xipos,
            com, mass, bodies, 1, example_record_inputs(),
        )  # fmt: skip
