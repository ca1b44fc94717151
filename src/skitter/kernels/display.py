"""The kinematic copy's leg segments, compiled: where each segment starts and how it turns
(`KinematicDisplay._pose`, when the copy is drawn), and every tick's recorded poses of
the creature's parts and of their kinematic copies (`record_poses`), for export; and the
copies of the appendages' segments (`chain_poses`, `Appendages.copy_poses`).

The numpy references are `KinematicDisplay._segments`, `KinematicDisplay._record` and
`Appendages.copy_poses_reference`, which these mirror: the chain's points taken into the
world by each leg's base, each capsule's shortest turn from +x onto its segment, a
frame's turn (the root's, an appendage segment's) as `geometry.matrix_to_quat`. Only
rounding differs (numpy's products of frames are BLAS's); the copy is only seen, so
nothing physical depends on it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "RecordInputs",
    "chain_poses",
    "example_record_inputs",
    "frame_quats",
    "leg_segments",
    "record_poses",
    "warm_up",
]


@njit(cache=True, nogil=True)
def leg_segments(
    base_pos: np.ndarray, base_rot: np.ndarray, chain: np.ndarray, lengths: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each leg segment's world start (L, J, 3) and its w-first turn from +x onto the
    segment (L, J, 4), from the legs' bases (L, 3), (L, 3, 3) and their chain's points in
    the leg frames (L, J+1, 3); a padding link (length 0) keeps the turn along +x."""
    L, J1, _ = chain.shape
    J = J1 - 1
    points = np.empty((L, J1, 3))
    for leg in range(L):
        for k in range(J1):
            for i in range(3):
                points[leg, k, i] = base_pos[leg, i] + (
                    chain[leg, k, 0] * base_rot[leg, i, 0]
                    + chain[leg, k, 1] * base_rot[leg, i, 1]
                    + chain[leg, k, 2] * base_rot[leg, i, 2]
                )
    starts = np.empty((L, J, 3))
    quats = np.empty((L, J, 4))
    for leg in range(L):
        for k in range(J):
            starts[leg, k] = points[leg, k]
            d0, d1, d2 = 1.0, 0.0, 0.0
            if lengths[leg, k] > 0.0:
                d0 = (points[leg, k + 1, 0] - points[leg, k, 0]) / lengths[leg, k]
                d1 = (points[leg, k + 1, 1] - points[leg, k, 1]) / lengths[leg, k]
                d2 = (points[leg, k + 1, 2] - points[leg, k, 2]) / lengths[leg, k]
            # q = (1 + dx, 0, -dz, dy) / sqrt(2 + 2 dx); straight back along -x: about z.
            w = 1.0 + d0
            scale = math.sqrt(max(2.0 * w, 1e-18))
            q0, q2, q3 = w / scale, -d2 / scale, d1 / scale
            if q0 < 1e-9:
                quats[leg, k, 0], quats[leg, k, 1] = 0.0, 0.0
                quats[leg, k, 2], quats[leg, k, 3] = 0.0, 1.0
            else:
                quats[leg, k, 0], quats[leg, k, 1] = q0, 0.0
                quats[leg, k, 2], quats[leg, k, 3] = q2, q3
    return starts, quats


@njit(cache=True, nogil=True)
def _matrix_quat(R: np.ndarray, out: np.ndarray) -> None:
    """`geometry.matrix_to_quat` of `R` (3, 3) into `out` (4,), w-first and w >= 0."""
    m00, m01, m02 = R[0, 0], R[0, 1], R[0, 2]
    m10, m11, m12 = R[1, 0], R[1, 1], R[1, 2]
    m20, m21, m22 = R[2, 0], R[2, 1], R[2, 2]
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q0, q1, q2, q3 = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q0, q1, q2, q3 = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q0, q1, q2, q3 = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q0, q1, q2, q3 = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    sign = -1.0 if q0 / norm < 0.0 else 1.0
    out[0], out[1] = sign * (q0 / norm), sign * (q1 / norm)
    out[2], out[3] = sign * (q2 / norm), sign * (q3 / norm)


@njit(cache=True, nogil=True)
def frame_quats(frames: np.ndarray) -> np.ndarray:
    """`geometry.matrix_to_quat` of each frame (N, 3, 3): (N, 4), w-first and w >= 0 (the
    trunk segments' copies, `TrunkTrain.copy_poses`)."""
    out = np.empty((frames.shape[0], 4))
    for i in range(frames.shape[0]):
        _matrix_quat(frames[i], out[i])
    return out


@njit(cache=True, nogil=True)
def record_poses(
    xpos: np.ndarray,
    xquat: np.ndarray,
    parts: np.ndarray,
    base_pos: np.ndarray,
    base_rot: np.ndarray,
    chain: np.ndarray,
    lengths: np.ndarray,
    root_pos: np.ndarray,
    root_rot: np.ndarray,
    root_row: int,
    segment_rows: np.ndarray,
    part_pos: np.ndarray,
    part_quat: np.ndarray,
    kin_pos: np.ndarray,
    kin_quat: np.ndarray,
) -> None:
    """One tick's recorded poses, written into its rows (single precision): each part's
    (`parts`, engine body ids) from the engine's frames `xpos`, `xquat`; the kinematic
    copy's, NaN where a part has none, from the kinematic root (`root_row`: its part row)
    and each leg segment (`segment_rows`, (L, J): part rows, -1 for padding). Appendage
    and trunk copies are the caller's to write."""
    for i in range(parts.shape[0]):
        b = parts[i]
        for c in range(3):
            part_pos[i, c] = xpos[b, c]
        for c in range(4):
            part_quat[i, c] = xquat[b, c]
    kin_pos[:] = np.nan
    kin_quat[:] = np.nan
    quat = np.empty(4)
    if root_row >= 0:
        _matrix_quat(root_rot, quat)
        for c in range(3):
            kin_pos[root_row, c] = root_pos[c]
        for c in range(4):
            kin_quat[root_row, c] = quat[c]
    starts, quats = leg_segments(base_pos, base_rot, chain, lengths)
    L, J = segment_rows.shape
    for leg in range(L):
        for k in range(J):
            r = segment_rows[leg, k]
            if r >= 0:
                for c in range(3):
                    kin_pos[r, c] = starts[leg, k, c]
                for c in range(4):
                    kin_quat[r, c] = quats[leg, k, c]


@njit(cache=True, nogil=True)
def chain_poses(
    root_pos: np.ndarray,
    root_rot: np.ndarray,
    attach: np.ndarray,
    frame: np.ndarray,
    axes: np.ndarray,
    lengths: np.ndarray,
    q: np.ndarray,
    real: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Each real segment's world start (A, 3) and w-first turn (A, 4) of chains hung from
    the root at `root_pos`, `root_rot` (`attach` (C, 3) and `frame` (C, 3, 3) in its frame)
    at the angles `q` (C, J) about `axes` (C, J, 3), with `lengths` (C, J); `real` (C, J)
    marks the segments that exist, in order: `LegChains.bases` and `forward`, then
    `geometry.matrix_to_quat` of each segment's frame."""
    C, J = q.shape
    count = 0
    for c in range(C):
        for k in range(J):
            count += real[c, k]
    starts = np.empty((count, 3))
    quats = np.empty((count, 4))
    R = np.empty((3, 3))
    turned = np.empty((3, 3))
    turn = np.empty((3, 3))
    point = np.empty(3)
    n = 0
    for c in range(C):
        for i in range(3):
            point[i] = root_pos[i] + (
                attach[c, 0] * root_rot[i, 0]
                + attach[c, 1] * root_rot[i, 1]
                + attach[c, 2] * root_rot[i, 2]
            )
            for j in range(3):
                R[i, j] = (
                    root_rot[i, 0] * frame[c, 0, j]
                    + root_rot[i, 1] * frame[c, 1, j]
                    + root_rot[i, 2] * frame[c, 2, j]
                )
        for k in range(J):
            x, y, z = axes[c, k, 0], axes[c, k, 1], axes[c, k, 2]
            co, si = math.cos(q[c, k]), math.sin(q[c, k])
            t = 1.0 - co
            # geometry.axis_angle_matrices, term by term.
            turn[0, 0] = co + x * x * t
            turn[0, 1] = x * y * t - z * si
            turn[0, 2] = x * z * t + y * si
            turn[1, 0] = y * x * t + z * si
            turn[1, 1] = co + y * y * t
            turn[1, 2] = y * z * t - x * si
            turn[2, 0] = z * x * t - y * si
            turn[2, 1] = z * y * t + x * si
            turn[2, 2] = co + z * z * t
            for i in range(3):
                for j in range(3):
                    turned[i, j] = (
                        R[i, 0] * turn[0, j] + R[i, 1] * turn[1, j] + R[i, 2] * turn[2, j]
                    )
            R[:, :] = turned
            if real[c, k]:
                for i in range(3):
                    starts[n, i] = point[i]
                _matrix_quat(R, quats[n])
                n += 1
            for i in range(3):
                point[i] = point[i] + R[i, 0] * lengths[c, k]
    return starts, quats


RecordInputs = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int,
    np.ndarray,
]  # fmt: skip


def example_record_inputs() -> RecordInputs:
    """`record_poses`' inputs but the engine's frames and its rows, of the types every call
    passes: a root and one one-link leg, in parts 1 and 2 of 3 bodies (kernels/record.py
    passes them on too)."""
    return (
        np.array([1, 2]), np.zeros((1, 3)), np.eye(3)[None], np.zeros((1, 2, 3)),
        np.ones((1, 1)), np.zeros(3), np.eye(3), 0, np.array([[1]]),
    )  # fmt: skip


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: one one-link leg. Only `only`
    where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("leg_segments", "chain_poses", "record_poses", "frame_quats")
    if every or only == "frame_quats":
        frame_quats(np.tile(np.eye(3), (2, 1, 1)))
    if every or only == "leg_segments":
        leg_segments(np.zeros((1, 3)), np.eye(3)[None], np.zeros((1, 2, 3)), np.ones((1, 1)))
    if every or only == "chain_poses":
        chain_poses(
            np.zeros(3), np.eye(3), np.zeros((1, 3)), np.eye(3)[None],
            np.ones((1, 2, 3)) / 3**0.5, np.ones((1, 2)), np.zeros((1, 2)),
            np.ones((1, 2), dtype=np.bool_),
        )  # fmt: skip
    if every or only == "record_poses":
        rows = np.zeros((2, 3), np.float32), np.zeros((2, 4), np.float32)
        record_poses(
            np.zeros((3, 3)), np.zeros((3, 4)), *example_record_inputs(), *rows,
            *(np.zeros_like(r) for r in rows),
        )  # fmt: skip
