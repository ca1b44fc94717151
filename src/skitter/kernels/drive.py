"""The dynamic model driven after the kinematic one, compiled: the joint targets with their
integral term (`JointDrive.drive`) and the body's PID force (`BodyFollow.force`).

The numpy references are those two in control/drive.py (filters.PID), which this mirrors
operation for operation: the same clamped integrals, the same projection of the force's
error, rate and integral onto the plane normal to up. Only rounding differs (numpy's dot
products are BLAS's).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["body_force", "joint_targets", "warm_up"]


@njit(cache=True, nogil=True)
def joint_targets(
    q: np.ndarray,
    joint_q: np.ndarray,
    integral: np.ndarray,
    i_ratio: np.ndarray,
    limit: float,
    dt: float,
) -> np.ndarray:
    """q + i_ratio × ∫(q - joint_q) dt, the integral (L, J) updated in place and clamped
    to ±`limit`."""
    L, J = q.shape
    out = np.empty((L, J))
    for l in range(L):  # noqa: E741
        for k in range(J):
            value = integral[l, k] + (q[l, k] - joint_q[l, k]) * dt
            integral[l, k] = min(max(value, -limit), limit)
            out[l, k] = q[l, k] + i_ratio[l, k] * integral[l, k]
    return out


@njit(cache=True, nogil=True)
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def body_force(
    kin_pos: np.ndarray,
    prev_kin_pos: np.ndarray,
    root_pos: np.ndarray,
    root_vel: np.ndarray,
    integral: np.ndarray,
    gains: np.ndarray,
    limit: float,
    up: np.ndarray,
    vertical: bool,
    feedforward: np.ndarray,
    dt: float,
) -> np.ndarray:
    """The PID force (3,) pulling the root toward `kin_pos`: horizontal only (normal to
    `up`), or with `vertical` the full 3-D law plus the weight's `feedforward`. `gains`
    are kp, ki, kd; `integral` (3,) is updated in place."""
    error = kin_pos - root_pos
    rate = (kin_pos - prev_kin_pos) / dt - root_vel
    if not vertical:
        error = error - _dot(error, up) * up
        rate = rate - _dot(rate, up) * up
        integral -= _dot(integral, up) * up
    kp, ki, kd = gains[0], gains[1], gains[2]
    force = np.empty(3)
    for c in range(3):
        integral[c] = min(max(integral[c] + error[c] * dt, -limit), limit)
        force[c] = kp * error[c] + ki * integral[c] + kd * rate[c]
    if vertical:
        force += feedforward
    return force


def warm_up(only: str | None = None) -> None:
    """Build both for the argument types every call passes. Only `only` where it names one of
    them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("joint_targets", "body_force")
    if every or only == "joint_targets":
        q = np.zeros((1, 1))
        joint_targets(q, q, q.copy(), q, 0.2, 0.01)
    if every or only == "body_force":
        v = np.zeros(3)
        body_force(v, v, v, v, v.copy(), np.ones(3), 1.0, np.array([0.0, 0.0, 1.0]), False, v, 0.01)
