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
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _line_weight(rel: np.ndarray, up: np.ndarray, forward: np.ndarray) -> float:
    """posture._line_weight: 1 on a line of feet, 0 on a footprint, smooth between."""
    left = np.empty(3)
    left[0] = up[1] * forward[2] - up[2] * forward[1]
    left[1] = up[2] * forward[0] - up[0] * forward[2]
    left[2] = up[0] * forward[1] - up[1] * forward[0]
    aa = 0.0
    a_s = 0.0
    ss = 0.0
    spread = 0.0
    for i in range(rel.shape[0]):
        a = _dot(rel[i], forward)
        s = _dot(rel[i], left)
        aa += a * a
        a_s += a * s
        ss += s * s
        spread += _dot(rel[i], rel[i])
    left2 = _dot(left, left)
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
    """
    n_legs = feet.shape[0]
    centre = np.zeros(3)
    forward = np.zeros(3)
    for i in range(n_legs):
        centre += feet[i]
        forward += forward_weights[i] * feet[i]
    centre *= 1.0 / n_legs
    n_standing = 0
    for i in range(n_legs):
        if standing[i]:
            n_standing += 1
    enough = n_standing >= 3
    count = n_standing if enough else n_legs
    on = np.empty((count, 3))
    k = 0
    for r in ring:
        if standing[r] or not enough:
            on[k] = feet[r]
            k += 1
    mean = np.zeros(3)
    for i in range(count):
        mean += on[i]
    around = on - mean * (1.0 / count)
    line_weight = _line_weight(around, fallback_up, fallback_forward) if enough else 0.0
    up = np.zeros(3)
    if line_weight < 1.0:
        normals = np.empty((count, 3))
        area = np.empty(count)
        biggest = 1.0
        for i in range(count):
            a, b = around[i], around[(i + 1) % count]
            normals[i, 0] = a[1] * b[2] - a[2] * b[1]
            normals[i, 1] = a[2] * b[0] - a[0] * b[2]
            normals[i, 2] = a[0] * b[1] - a[1] * b[0]
            area[i] = math.sqrt(_dot(normals[i], normals[i]))
            biggest = max(biggest, area[i])
        total = np.zeros(3)
        for i in range(count):
            if area[i] > 1e-12 * biggest:
                total += normals[i] / area[i]
        up = (1.0 - line_weight) * _unit(total)
    if line_weight > 0.0:
        along = _unit(forward)
        up = up + line_weight * _unit(fallback_up - _dot(fallback_up, along) * along)
    up = _unit(up)
    forward = forward - _dot(forward, up) * up
    if _dot(forward, forward) < 1e-18:
        forward = fallback_forward - _dot(fallback_forward, up) * up
    forward = _unit(forward)
    position = centre + body_height * up
    # The filter: an EMA on each of position, forward and up, re-orthonormalised.
    filtered[0] += factor * (position - filtered[0])
    filtered[1] += factor * (forward - filtered[1])
    filtered[2] += factor * (up - filtered[2])
    f_up = _unit(filtered[2])
    f_fwd = _unit(filtered[1] - _dot(filtered[1], f_up) * f_up)
    return (
        position, forward, up, line_weight, _frame(forward, up),
        filtered[0].copy(), f_fwd, f_up, _frame(f_fwd, f_up),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def _frame(forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """geometry.frame_from_forward_up: columns forward (made normal to up), left, up."""
    z = _unit(up)
    x = _unit(forward - _dot(forward, z) * z)
    R = np.empty((3, 3))
    R[:, 0] = x
    R[0, 1] = z[1] * x[2] - z[2] * x[1]
    R[1, 1] = z[2] * x[0] - z[0] * x[2]
    R[2, 1] = z[0] * x[1] - z[1] * x[0]
    R[:, 2] = z
    return R


def warm_up(only: str | None = None) -> None:
    """Build the kernel for the argument types every call passes, on three feet."""
    feet = np.array([[0.1, 0.1, 0.0], [0.1, -0.1, 0.0], [-0.1, 0.0, 0.0]])
    up, forward = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    follow_feet(
        feet, np.arange(3), np.zeros(3), np.ones(3, dtype=np.bool_), 0.05, forward, up,
        np.zeros((3, 3)), 0.5,
    )  # fmt: skip
