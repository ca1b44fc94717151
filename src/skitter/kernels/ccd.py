"""CCD inverse kinematics, compiled: `LegChains.solve_local_reference` as loops over legs
and joints (`LegChains.solve_local_compiled` calls it).

The numpy reference is `LegChains.solve_local_reference` (kinematics.py), which this mirrors
step for step: the same sweep, tip to base, against targets taken into every joint's frame
at the sweep's start; the same clamping of each turn to the limits, then of the summed
angles; the same stopping rule; the same outputs. Only the rounding differs (~1e-15): the
reference multiplies precomputed bases (`_ccd_basis`) through BLAS, this writes each rotation
out by Rodrigues, and numpy's SIMD arctan2 is not libm's.

Conventions as in kinematics.py: leg l's joint k turns about `axes[l, k]` (a unit vector in
its parent segment's frame k-1, the leg frame for k = 0) by q[l, k]; segment k runs from
joint k along its own frame's x for `lengths[l, k]`. R_k = aa' + sin q [a]x + cos q (I - aa').
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["pose_legs", "solve_local", "warm_up"]


@njit(nogil=True, inline="always")
def _rotation(a0: float, a1: float, a2: float, s: float, c: float, R: np.ndarray) -> None:
    """R = aa' + s [a]x + c (I - aa'), into the (3, 3) `R`."""
    t = 1.0 - c
    R[0, 0] = a0 * a0 * t + c
    R[0, 1] = a0 * a1 * t - s * a2
    R[0, 2] = a0 * a2 * t + s * a1
    R[1, 0] = a1 * a0 * t + s * a2
    R[1, 1] = a1 * a1 * t + c
    R[1, 2] = a1 * a2 * t - s * a0
    R[2, 0] = a2 * a0 * t - s * a1
    R[2, 1] = a2 * a1 * t + s * a0
    R[2, 2] = a2 * a2 * t + c


@njit(nogil=True)
def _chain(
    axes: np.ndarray, lengths: np.ndarray, q: np.ndarray, points: np.ndarray, out_axes: np.ndarray
) -> None:
    """`LegChains.local_chain(q)` into `points` (L, J+1, 3) and `out_axes` (L, J, 3)."""
    L, J = q.shape
    F = np.empty((3, 3))  # frame k-1 in the leg frame (columns its axes)
    G = np.empty((3, 3))
    R = np.empty((3, 3))
    for l in range(L):  # noqa: E741
        for i in range(3):
            for j in range(3):
                F[i, j] = 1.0 if i == j else 0.0
            points[l, 0, i] = 0.0
        for k in range(J):
            a0, a1, a2 = axes[l, k, 0], axes[l, k, 1], axes[l, k, 2]
            for i in range(3):
                out_axes[l, k, i] = F[i, 0] * a0 + F[i, 1] * a1 + F[i, 2] * a2
            _rotation(a0, a1, a2, math.sin(q[l, k]), math.cos(q[l, k]), R)
            for i in range(3):
                for j in range(3):
                    G[i, j] = F[i, 0] * R[0, j] + F[i, 1] * R[1, j] + F[i, 2] * R[2, j]
            for i in range(3):
                points[l, k + 1, i] = points[l, k, i] + G[i, 0] * lengths[l, k]
                for j in range(3):
                    F[i, j] = G[i, j]


@njit(nogil=True, inline="always")
def _distances(feet: np.ndarray, targets: np.ndarray, error: np.ndarray) -> None:
    """Each foot's distance to its target (rows of (L, 3) arrays) into `error` (L,)."""
    for l in range(feet.shape[0]):  # noqa: E741
        dx = feet[l, 0] - targets[l, 0]
        dy = feet[l, 1] - targets[l, 1]
        dz = feet[l, 2] - targets[l, 2]
        error[l] = math.hypot(math.hypot(dx, dy), dz)


@njit(nogil=True, inline="always")
def _should_stop(error: np.ndarray, tolerance: float) -> bool:
    """`not error.max() > tolerance`, NaN included (numpy's max propagates a NaN)."""
    over = False
    for e in error:
        if e != e:
            return True
        if e > tolerance:
            over = True
    return not over


@njit(cache=True, nogil=True)
def solve_local(
    axes: np.ndarray,
    lengths: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    targets: np.ndarray,
    q0: np.ndarray,
    has_chain: bool,
    chain_points: np.ndarray,
    chain_axes: np.ndarray,
    max_iterations: int,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """`LegChains.solve_local_reference` over (L, J) arrays: axes (L, J, 3), lengths, lo, hi
    and q0 (L, J), targets (L, 3); `chain_*` (read when `has_chain`) are `local_chain(q0)`.

    Returns the angles (L, J), the chain's points (L, J+1, 3) and axes (L, J, 3), each foot's
    distance to its target (L,) and the sweeps run.
    """
    L, J = q0.shape
    error = np.empty(L)
    feet = np.empty((L, 3))
    if has_chain:
        feet[:] = chain_points[:, J]
        _distances(feet, targets, error)
        if not (max_iterations > 0 and not _should_stop(error, tolerance)):
            return q0.copy(), chain_points.copy(), chain_axes.copy(), error, 0
    q = q0.copy()
    R = np.empty((J, 3, 3))  # each joint's turn at the sweep's start
    y = np.empty((J, 3))  # the target relative to joint k, in frame k
    delta = np.empty(J)
    it = 0
    while True:
        it += 1
        for l in range(L):  # noqa: E741
            # The target into each joint's frame, base to tip, at the sweep's start angles:
            # y_k = R_k' (y_{k-1} - l_{k-1} x), y_{-1} the target.
            t0, t1, t2 = targets[l, 0], targets[l, 1], targets[l, 2]
            for k in range(J):
                a0, a1, a2 = axes[l, k, 0], axes[l, k, 1], axes[l, k, 2]
                _rotation(a0, a1, a2, math.sin(q[l, k]), math.cos(q[l, k]), R[k])
                if k > 0:
                    t0 -= lengths[l, k - 1]
                y0 = R[k, 0, 0] * t0 + R[k, 1, 0] * t1 + R[k, 2, 0] * t2
                y1 = R[k, 0, 1] * t0 + R[k, 1, 1] * t1 + R[k, 2, 1] * t2
                y2 = R[k, 0, 2] * t0 + R[k, 1, 2] * t1 + R[k, 2, 2] * t2
                y[k, 0], y[k, 1], y[k, 2] = y0, y1, y2
                t0, t1, t2 = y0, y1, y2
            # Tip to base: u is the foot relative to joint k+1 in frame k.
            u0 = u1 = u2 = 0.0
            for k in range(J - 1, -1, -1):
                a0, a1, a2 = axes[l, k, 0], axes[l, k, 1], axes[l, k, 2]
                w0, w1, w2 = u0 + lengths[l, k], u1, u2  # the foot relative to joint k
                y0, y1, y2 = y[k, 0], y[k, 1], y[k, 2]
                # The turn about a that brings w towards y: atan2(a.(w × y), w.(P y)).
                num = a0 * (w1 * y2 - w2 * y1) + a1 * (w2 * y0 - w0 * y2) + a2 * (w0 * y1 - w1 * y0)
                ay = a0 * y0 + a1 * y1 + a2 * y2
                den = (w0 * (y0 - ay * a0) + w1 * (y1 - ay * a1)) + w2 * (y2 - ay * a2)
                angle = math.atan2(num, den)
                angle = max(angle, lo[l, k] - q[l, k])
                d = min(angle, hi[l, k] - q[l, k])
                delta[k] = d
                # v = R_k w, then turned by d about a (Rodrigues): R_k(q + d) w, frame k-1.
                Rk = R[k]
                v0 = Rk[0, 0] * w0 + Rk[0, 1] * w1 + Rk[0, 2] * w2
                v1 = Rk[1, 0] * w0 + Rk[1, 1] * w1 + Rk[1, 2] * w2
                v2 = Rk[2, 0] * w0 + Rk[2, 1] * w1 + Rk[2, 2] * w2
                av = a0 * v0 + a1 * v1 + a2 * v2
                s, c = math.sin(d), math.cos(d)
                u0 = av * a0 + s * (a1 * v2 - a2 * v1) + c * (v0 - av * a0)
                u1 = av * a1 + s * (a2 * v0 - a0 * v2) + c * (v1 - av * a1)
                u2 = av * a2 + s * (a0 * v1 - a1 * v0) + c * (v2 - av * a2)
            feet[l, 0], feet[l, 1], feet[l, 2] = u0, u1, u2
            for k in range(J):
                # q + delta may pass a limit by a rounding error.
                q[l, k] = min(max(q[l, k] + delta[k], lo[l, k]), hi[l, k])
        _distances(feet, targets, error)
        if it >= max_iterations or _should_stop(error, tolerance):
            break
    points = np.empty((L, J + 1, 3))
    out_axes = np.empty((L, J, 3))
    _chain(axes, lengths, q, points, out_axes)
    return q, points, out_axes, error, it


@njit(cache=True, nogil=True)
def pose_legs(
    root_pos: np.ndarray,
    root_rot: np.ndarray,
    attach: np.ndarray,
    frame: np.ndarray,
    axes: np.ndarray,
    lengths: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    feet: np.ndarray,
    q: np.ndarray,
    q_before: np.ndarray,
    max_iterations: int,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`control.body.pose_legs` for the body at `root_pos`, `root_rot` (3, 3): the legs'
    bases (hips `attach` (L, 3) and leg frames `frame` (L, 3, 3), root frame), the world
    `feet` (L, 3) taken into each leg's frame, CCD from the angles extrapolated from `q` and
    `q_before` (clamped to the limits), and where the feet then reach (world).

    Returns the angles (L, J), the chain's points (L, J+1, 3) and axes (L, J, 3), the bases'
    positions (L, 3) and frames (L, 3, 3), and the feet reached (L, 3).
    """
    L, J = q.shape
    base_pos = np.empty((L, 3))
    base_rot = np.empty((L, 3, 3))
    local = np.empty((L, 3))
    guess = np.empty((L, J))
    for l in range(L):  # noqa: E741
        for i in range(3):
            base_pos[l, i] = root_pos[i] + (
                attach[l, 0] * root_rot[i, 0]
                + attach[l, 1] * root_rot[i, 1]
                + attach[l, 2] * root_rot[i, 2]
            )
            for j in range(3):
                base_rot[l, i, j] = (
                    root_rot[i, 0] * frame[l, 0, j]
                    + root_rot[i, 1] * frame[l, 1, j]
                    + root_rot[i, 2] * frame[l, 2, j]
                )
        d0 = feet[l, 0] - base_pos[l, 0]
        d1 = feet[l, 1] - base_pos[l, 1]
        d2 = feet[l, 2] - base_pos[l, 2]
        for j in range(3):
            local[l, j] = d0 * base_rot[l, 0, j] + d1 * base_rot[l, 1, j] + d2 * base_rot[l, 2, j]
        for k in range(J):
            guess[l, k] = min(max(2.0 * q[l, k] - q_before[l, k], lo[l, k]), hi[l, k])
    no_points = np.zeros((L, J + 1, 3))
    no_axes = np.zeros((L, J, 3))
    q_new, points, joint_axes, _errors, _sweeps = solve_local(
        axes, lengths, lo, hi, local, guess, False, no_points, no_axes, max_iterations, tolerance
    )
    reached = np.empty((L, 3))
    for l in range(L):  # noqa: E741
        for i in range(3):
            reached[l, i] = base_pos[l, i] + (
                points[l, J, 0] * base_rot[l, i, 0]
                + points[l, J, 1] * base_rot[l, i, 1]
                + points[l, J, 2] * base_rot[l, i, 2]
            )
    return q_new, points, joint_axes, base_pos, base_rot, reached


def warm_up(only: str | None = None) -> None:
    """Build both kernels for the argument types every call passes, on a one-joint leg. Only
    `only` where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("solve_local", "pose_legs")
    one = np.ones((1, 1))
    axes = np.ones((1, 1, 3)) / np.sqrt(3.0)
    empty = (np.zeros((0, 1, 3)), np.zeros((0, 1, 3)))
    if every or only == "solve_local":
        solve_local(axes, one, -one, one, np.ones((1, 3)), np.zeros((1, 1)), False, *empty, 1, 1e-3)
    if every or only == "pose_legs":
        eye = np.eye(3)
        pose_legs(
            np.zeros(3), eye, np.zeros((1, 3)), eye[None], axes, one, -one, one, np.ones((1, 3)),
            np.zeros((1, 1)), np.zeros((1, 1)), 1, 1e-3,
        )  # fmt: skip
