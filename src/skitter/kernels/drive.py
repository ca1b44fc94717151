"""The dynamic model driven after the kinematic one, compiled: the joint targets with their
integral term (`JointDrive.drive`), the body's PID force (`BodyFollow.force`), the grip's
torque on a line of footholds (`Grip.torque`) and its wrenches on the engine's bodies
(`MujocoBackend.grip`); the appendages' sway (`Appendages.drive`, to the bit: numpy's sine
of a float64 array is libm's, as the compiled one is).

The numpy references are those three in control/drive.py (filters.PID), which this mirrors
operation for operation: the same clamped integrals, the same projection of the force's
error, rate and integral onto the plane normal to up. The joints and the force differ in
rounding only (numpy's dot products are BLAS's); the grip takes its dot products as BLAS
does on a 3-vector, a chain of fused multiply-adds, and so equals its reference to the bit
on this machine's BLAS.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, cast

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["body_force", "grip_torque", "grip_wrenches", "joint_targets", "sway", "warm_up"]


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
    # Each vector as three floats (no temporaries), in numpy's order of operations.
    e0, e1, e2 = kin_pos[0] - root_pos[0], kin_pos[1] - root_pos[1], kin_pos[2] - root_pos[2]
    r0 = (kin_pos[0] - prev_kin_pos[0]) / dt - root_vel[0]
    r1 = (kin_pos[1] - prev_kin_pos[1]) / dt - root_vel[1]
    r2 = (kin_pos[2] - prev_kin_pos[2]) / dt - root_vel[2]
    if not vertical:
        u0, u1, u2 = up[0], up[1], up[2]
        s = e0 * u0 + e1 * u1 + e2 * u2
        e0, e1, e2 = e0 - s * u0, e1 - s * u1, e2 - s * u2
        s = r0 * u0 + r1 * u1 + r2 * u2
        r0, r1, r2 = r0 - s * u0, r1 - s * u1, r2 - s * u2
        s = integral[0] * u0 + integral[1] * u1 + integral[2] * u2
        integral[0] -= s * u0
        integral[1] -= s * u1
        integral[2] -= s * u2
    kp, ki, kd = gains[0], gains[1], gains[2]
    force = np.empty(3)
    for c, error, rate in ((0, e0, r0), (1, e1, r1), (2, e2, r2)):
        integral[c] = min(max(integral[c] + error * dt, -limit), limit)
        force[c] = kp * error + ki * integral[c] + kd * rate
        if vertical:
            force[c] += feedforward[c]
    return force


def _fma_codegen(typingctx: Any, x: Any, y: Any, z: Any) -> tuple[Any, Any]:
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        double = ir.DoubleType()
        fnty = ir.FunctionType(double, [double, double, double])
        return builder.call(builder.module.declare_intrinsic("llvm.fma", [double], fnty), args)

    return signature, codegen


# x × y + z rounded once (LLVM's fma), as BLAS's dot products round.
_fma = cast(Callable[[float, float, float], float], intrinsic(_fma_codegen))


@njit(cache=True, nogil=True)
def _blas_dot(a: np.ndarray, b: np.ndarray) -> float:
    """a · b (3,) as numpy's `a @ b` takes it (OpenBLAS's ddot: fused, in order)."""
    return _fma(a[2], b[2], _fma(a[1], b[1], a[0] * b[0]))


@njit(cache=True, nogil=True)
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True, nogil=True)
def grip_torque(
    dyn_up: np.ndarray,
    kin_up: np.ndarray,
    kin_up_before: np.ndarray,
    root_frame: np.ndarray,
    root_spin: np.ndarray,
    dt: float,
    kp: float,
    kd: float,
    line_weight: float,
) -> np.ndarray:
    """The grip's PD torque (3,) tipping the dynamic up `dyn_up` onto the kinematic up
    `kin_up` (`kin_up_before` a tick ago), less the spin about `dyn_up`, × `line_weight`.
    The root's angular velocity is `root_frame` @ `root_spin` (`DynamicState.root_angvel`),
    each row's dot product fused in the order BLAS's gemv takes it on a 3-vector."""
    axis = _cross(dyn_up, kin_up)
    sin = math.sqrt(_blas_dot(axis, axis))
    angle = math.atan2(sin, _blas_dot(dyn_up, kin_up)) / max(sin, 1e-12)
    turn = _cross(kin_up_before, kin_up)
    spin = np.empty(3)
    w0, w1, w2 = root_spin[0], root_spin[1], root_spin[2]
    for c in range(3):
        r = root_frame[c]
        angvel = _fma(r[2], w2, _fma(r[0], w0, r[1] * w1))
        spin[c] = angvel - turn[c] / dt
    along = _blas_dot(spin, dyn_up)
    torque = np.empty(3)
    for c in range(3):
        torque[c] = line_weight * (kp * (axis[c] * angle) - kd * (spin[c] - along * dyn_up[c]))
    return torque


@njit(cache=True, nogil=True)
def grip_wrenches(
    torques: np.ndarray,
    gripped: np.ndarray,
    n_gripped: int,
    root: int,
    torque: np.ndarray,
    index: int,
    bodies: np.ndarray,
    held: np.ndarray,
    share: np.ndarray,
) -> int:
    """Write creature `index`'s grip into the engine's applied torques (B, 3): `torque` on
    its root body, and on each support body of `bodies` (0, the world's, takes none) an
    equal share of the reaction, with every creature's share summed where they grip the
    same body. `gripped[:n_gripped]` are the bodies torqued before (zeroed first); `held`
    (C, F: -1 after each creature's last) and `share` (C, 3) keep each creature's grip.
    Returns how many of `gripped` are torqued now (`MujocoBackend.grip`'s reference)."""
    for i in range(n_gripped):
        for c in range(3):
            torques[gripped[i], c] = 0.0
    for c in range(3):
        torques[root, c] = torque[c]
    count = 0
    for b in bodies:
        if b > 0:
            held[index, count] = b
            count += 1
    held[index, count:] = -1
    for c in range(3):
        share[index, c] = -torque[c] / bodies.shape[0] if count else torque[c]
    n = 0
    for creature in range(held.shape[0]):
        for k in range(held.shape[1]):
            b = held[creature, k]
            if b < 0:
                break
            for c in range(3):
                torques[b, c] += share[creature, c]
            gripped[n] = b
            n += 1
    return n


@njit(cache=True, nogil=True)
def sway(
    time: float,
    rest: np.ndarray,
    amplitude: np.ndarray,
    omega: np.ndarray,
    phase: np.ndarray,
    q: np.ndarray,
    ctrl: np.ndarray,
    actuators: np.ndarray,
) -> None:
    """Every appendage joint's angle at `time`, rest + amplitude × sin(omega t + phase),
    into `q` and at its `actuators`' controls (`Appendages.drive`)."""
    for k in range(q.shape[0]):
        q[k] = rest[k] + amplitude[k] * math.sin(omega[k] * time + phase[k])
        ctrl[actuators[k]] = q[k]


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes. Only `only` where it names
    one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("joint_targets", "body_force", "grip_torque", "grip_wrenches", "sway")
    if every or only == "sway":
        one = np.ones(2)
        sway(0.1, one, one, one, one, np.zeros(2), np.zeros(3), np.arange(2))
    if every or only == "joint_targets":
        q = np.zeros((1, 1))
        joint_targets(q, q, q.copy(), q, 0.2, 0.01)
    if every or only == "body_force":
        v = np.zeros(3)
        body_force(v, v, v, v, v.copy(), np.ones(3), 1.0, np.array([0.0, 0.0, 1.0]), False, v, 0.01)
    if every or only == "grip_torque":
        up = np.array([0.0, 0.0, 1.0])
        grip_torque(up, up, up, np.eye(3), np.zeros(3), 0.01, 1.0, 0.1, 1.0)
    if every or only == "grip_wrenches":
        torques = np.zeros((3, 6))[:, 3:]  # strided, as the engine's xfrc_applied[:, 3:]
        held = np.full((1, 2), -1, dtype=np.int64)
        bodies, gripped = np.array([0, 2], dtype=np.int64), np.zeros(3, dtype=np.int64)
        grip_wrenches(torques, gripped, 0, 1, np.ones(3), 0, bodies, held, np.zeros((1, 3)))
