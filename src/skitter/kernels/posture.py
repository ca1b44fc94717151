"""Posture from the feet, then its low-pass, compiled: `posture.posture_from_feet` followed
by `PostureFilter.update` as loops (`control.body.follow_feet` calls it).

The numpy reference is those two (posture.py), which this mirrors step for step: the same
centre, forward weights, ring of standing feet, line weight, triangle normals, fallbacks and
filter. Only the rounding differs (~1e-16): sums run in loop order here, and numpy's
pairwise sums and BLAS products group them differently.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["follow_feet", "warm_up"]


@njit(cache=True, nogil=True)
def _unit(v: np.ndarray) -> np.ndarray:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return v / max(n, 1e-12)


@njit(cache=True, nogil=True)
def _unit3(x: float, y: float, z: float) -> tuple[float, float, float]:
    """`_unit` of the vector (x, y, z), to the bit, with no array made."""
    d = max(math.sqrt(x * x + y * y + z * z), 1e-12)
    return x / d, y / d, z / d


@njit(cache=True, nogil=True)
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _line_weight(rel: np.ndarray, up: np.ndarray, forward: np.ndarray) -> float:
    """posture._line_weight: 1 on a line of feet, 0 on a footprint, smooth between."""
    l0 = up[1] * forward[2] - up[2] * forward[1]  # left = up × forward
    l1 = up[2] * forward[0] - up[0] * forward[2]
    l2 = up[0] * forward[1] - up[1] * forward[0]
    aa = 0.0
    a_s = 0.0
    ss = 0.0
    spread = 0.0
    for i in range(rel.shape[0]):
        r0, r1, r2 = rel[i, 0], rel[i, 1], rel[i, 2]
        a = r0 * forward[0] + r1 * forward[1] + r2 * forward[2]
        s = r0 * l0 + r1 * l1 + r2 * l2
        aa += a * a
        a_s += a * s
        ss += s * s
        spread += r0 * r0 + r1 * r1 + r2 * r2
    left2 = l0 * l0 + l1 * l1 + l2 * l2
    residual = max(ss - a_s * a_s / max(aa, 1e-18), 0.0) / max(left2, 1e-18)
    width = math.sqrt(residual / max(spread, 1e-18))
    u = min(max((width - 0.10) / 0.10, 0.0), 1.0)
    return 1.0 - u * u * (3.0 - 2.0 * u)


@njit(cache=True, nogil=True)
def follow_feet(
    feet: np.ndarray,
    ring: np.ndarray,
    forward_weights: np.ndarray,
    standing: np.ndarray,
    body_height: float,
    fallback_forward: np.ndarray,
    fallback_up: np.ndarray,
    filtered: np.ndarray,
    factor: float,
) -> tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    float,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
]:
    """The target pose from `feet` (L, 3) and the filtered pose after it.

    `filtered` (3, 3) holds the filter's position, forward and up (rows), updated in place
    by `factor`. Returns the target's position, forward, up, line weight and frame (3, 3),
    then the filtered position, forward, up and frame.

    Vectors are held as three floats each, every sum in the order numpy's expressions on
    (3,) arrays take it: the arrays made are the outputs and the standing feet's ring (a
    compiled function runs from memory after the engine's steps, and each allocation is
    a call into the allocator).
    """
    n_legs = feet.shape[0]
    c0 = c1 = c2 = 0.0  # the feet's centre
    f0 = f1 = f2 = 0.0  # forward: the feet's weighted sum
    for i in range(n_legs):
        c0 += feet[i, 0]
        c1 += feet[i, 1]
        c2 += feet[i, 2]
        w = forward_weights[i]
        f0 += w * feet[i, 0]
        f1 += w * feet[i, 1]
        f2 += w * feet[i, 2]
    inverse = 1.0 / n_legs
    c0 *= inverse
    c1 *= inverse
    c2 *= inverse
    n_standing = 0
    for i in range(n_legs):
        if standing[i]:
            n_standing += 1
    enough = n_standing >= 3
    count = n_standing if enough else n_legs
    m0 = m1 = m2 = 0.0  # the ring's mean
    for r in ring:
        if standing[r] or not enough:
            m0 += feet[r, 0]
            m1 += feet[r, 1]
            m2 += feet[r, 2]
    share = 1.0 / count
    m0, m1, m2 = m0 * share, m1 * share, m2 * share
    around = np.empty((count, 3))  # the ring's feet about their mean
    k = 0
    for r in ring:
        if standing[r] or not enough:
            around[k, 0] = feet[r, 0] - m0
            around[k, 1] = feet[r, 1] - m1
            around[k, 2] = feet[r, 2] - m2
            k += 1
    line_weight = _line_weight(around, fallback_up, fallback_forward) if enough else 0.0
    u0 = u1 = u2 = 0.0
    if line_weight < 1.0:
        # The sum of the unit normals of the triangles each pair of neighbours makes with
        # the mean, over those not degenerate against the largest (each normal computed
        # twice, rather than kept: the same bits).
        biggest = 1.0
        for i in range(count):
            j = (i + 1) % count
            n0 = around[i, 1] * around[j, 2] - around[i, 2] * around[j, 1]
            n1 = around[i, 2] * around[j, 0] - around[i, 0] * around[j, 2]
            n2 = around[i, 0] * around[j, 1] - around[i, 1] * around[j, 0]
            biggest = max(biggest, math.sqrt(n0 * n0 + n1 * n1 + n2 * n2))
        t0 = t1 = t2 = 0.0
        for i in range(count):
            j = (i + 1) % count
            n0 = around[i, 1] * around[j, 2] - around[i, 2] * around[j, 1]
            n1 = around[i, 2] * around[j, 0] - around[i, 0] * around[j, 2]
            n2 = around[i, 0] * around[j, 1] - around[i, 1] * around[j, 0]
            area = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if area > 1e-12 * biggest:
                t0 += n0 / area
                t1 += n1 / area
                t2 += n2 / area
        t0, t1, t2 = _unit3(t0, t1, t2)
        keep = 1.0 - line_weight
        u0, u1, u2 = keep * t0, keep * t1, keep * t2
    if line_weight > 0.0:
        a0, a1, a2 = _unit3(f0, f1, f2)
        b0, b1, b2 = fallback_up[0], fallback_up[1], fallback_up[2]
        s = b0 * a0 + b1 * a1 + b2 * a2
        b0, b1, b2 = _unit3(b0 - s * a0, b1 - s * a1, b2 - s * a2)
        u0, u1, u2 = u0 + line_weight * b0, u1 + line_weight * b1, u2 + line_weight * b2
    u0, u1, u2 = _unit3(u0, u1, u2)
    s = f0 * u0 + f1 * u1 + f2 * u2
    f0, f1, f2 = f0 - s * u0, f1 - s * u1, f2 - s * u2
    if f0 * f0 + f1 * f1 + f2 * f2 < 1e-18:
        b0, b1, b2 = fallback_forward[0], fallback_forward[1], fallback_forward[2]
        s = b0 * u0 + b1 * u1 + b2 * u2
        f0, f1, f2 = b0 - s * u0, b1 - s * u1, b2 - s * u2
    f0, f1, f2 = _unit3(f0, f1, f2)
    position = np.empty(3)
    forward = np.empty(3)
    up = np.empty(3)
    position[0], position[1], position[2] = (
        c0 + body_height * u0, c1 + body_height * u1, c2 + body_height * u2,
    )  # fmt: skip
    forward[0], forward[1], forward[2] = f0, f1, f2
    up[0], up[1], up[2] = u0, u1, u2
    # The filter: an EMA on each of position, forward and up, re-orthonormalised.
    for c in range(3):
        filtered[0, c] += factor * (position[c] - filtered[0, c])
        filtered[1, c] += factor * (forward[c] - filtered[1, c])
        filtered[2, c] += factor * (up[c] - filtered[2, c])
    k_pos = filtered[0].copy()
    k_up = np.empty(3)
    k_fwd = np.empty(3)
    v0, v1, v2 = _unit3(filtered[2, 0], filtered[2, 1], filtered[2, 2])
    k_up[0], k_up[1], k_up[2] = v0, v1, v2
    w0, w1, w2 = filtered[1, 0], filtered[1, 1], filtered[1, 2]
    s = w0 * v0 + w1 * v1 + w2 * v2
    k_fwd[0], k_fwd[1], k_fwd[2] = _unit3(w0 - s * v0, w1 - s * v1, w2 - s * v2)
    return (
        position, forward, up, line_weight, _frame(forward, up),
        k_pos, k_fwd, k_up, _frame(k_fwd, k_up),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def _frame(forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """geometry.frame_from_forward_up: columns forward (made normal to up), left, up."""
    z0, z1, z2 = _unit3(up[0], up[1], up[2])
    s = forward[0] * z0 + forward[1] * z1 + forward[2] * z2
    x0, x1, x2 = _unit3(forward[0] - s * z0, forward[1] - s * z1, forward[2] - s * z2)
    R = np.empty((3, 3))
    R[0, 0], R[1, 0], R[2, 0] = x0, x1, x2
    R[0, 1] = z1 * x2 - z2 * x1
    R[1, 1] = z2 * x0 - z0 * x2
    R[2, 1] = z0 * x1 - z1 * x0
    R[0, 2], R[1, 2], R[2, 2] = z0, z1, z2
    return R


def warm_up(only: str | None = None) -> None:
    """Build the kernel for the argument types every call passes, on three feet."""
    feet = np.array([[0.1, 0.1, 0.0], [0.1, -0.1, 0.0], [-0.1, 0.0, 0.0]])
    up, forward = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    follow_feet(
        feet, np.arange(3), np.zeros(3), np.ones(3, dtype=np.bool_), 0.05, forward, up,
        np.zeros((3, 3)), 0.5,
    )  # fmt: skip
