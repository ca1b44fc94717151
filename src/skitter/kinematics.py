"""Leg chains: forward kinematics and CCD inverse kinematics, vectorised over legs.

L, the number of legs, is whatever the creature file says; J is the most joints of any leg
(today every leg has as many; a shorter one is padded, `LegChains.of`). Arrays are shaped
(L, J, ...) and no code here loops over legs; the
compiled CCD kernel (kernels/ccd.py, `LegChains.solve_local_compiled`) does, with the numpy
version here (`LegChains.solve_local_reference`) as its reference.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from skitter.config.creature import CreatureConfig
from skitter.geometry import axis_angle_matrices, clamp, cross
from skitter.kernels import kernel as compiled_kernel
from skitter.morphology import AppendageSpec, LegSpec, Morphology, resolve

__all__ = ["IKResult", "LegChains"]

# One joint's row of `_Workspace.mats`: [:_ROT] step rows 0-2 (the angle's numerator and
# denominator rows, then the target and a 1), written by the target pass; [_ROT:_UP] the other
# step rows; [_UP:_FK] up; [_FK:] fk. See `_ccd_basis`.
_Y, _ROT, _UP, _FK, _MATS = 8, 12, 48, 92, 112
_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[[0, 1, 2, 0, 2, 1], [1, 2, 0, 2, 1, 0], [2, 0, 1, 1, 0, 2]] = [1, 1, 1, -1, -1, -1]


def _distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise distance between (L, 3) arrays; cheaper than np.linalg.norm on a few rows."""
    d = a - b
    return np.hypot(np.hypot(d[:, 0], d[:, 1]), d[:, 2])


def _ccd_basis(axes: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(J, L, 3, _MATS - _ROT): a joint's `mats[_ROT:]` is (1, sin q, cos q) @ its (3, ...).

    Row vectors. Joint k turns frame k into its parent frame k-1 by R = aa' + sin q K + cos q P,
    a being its axis (the same in both frames), K = [a]x and P = I - aa'; so every matrix here
    is linear in (1, sin q, cos q). With lk, l0 the lengths of segments k and k-1:
    step (12, 4) takes (u, 1), the foot relative to joint k+1 in frame k, to (num, den, -,
    aa'v, Kv, Pv), where w = u + lk x is the foot relative to joint k, v = R w, and num =
    a.(w × y), den = w.(P y) give the turn about a that brings w towards y, the target
    relative to joint k in frame k. up (4, 11) takes (y0, 1), the target relative to joint
    k-1 in frame k-1, to step rows 0-1 and y = (y0 - l0 x) R. fk (5, 4) is the homogeneous
    transform from frame k about joint k+1 into frame k-1 about joint k, then (a, 0).
    """
    L, J = lengths.shape
    a = np.swapaxes(axes, 0, 1)
    lk = lengths.T[..., None, None]
    l0 = np.concatenate([np.zeros((1, L)), lengths.T[:-1]])[..., None, None]
    aa = a[..., :, None] * a[..., None, :]
    K = np.einsum("ijk,...j->...ik", _LEVI_CIVITA, a)
    P = np.eye(3) - aa
    to_nd = np.concatenate([K, lk * K[..., :1], P, lk * P[..., :1]], -1)
    blocks = []
    for R in (aa, K, P):
        m = np.concatenate([aa, K, P], -2) @ R
        step = np.concatenate([m, lk * m[..., :1]], -1)
        up = np.concatenate([R, -l0 * R[..., :1, :]], -2)
        up = np.concatenate([up @ to_nd, up], -1)
        fk = np.zeros((J, L, 5, 4))
        fk[..., :3, :3] = np.swapaxes(R, -1, -2)
        fk[..., 3, :3] = lk[..., 0] * R[..., :, 0]
        blocks.append(np.concatenate([b.reshape(J, L, -1) for b in (step, up, fk)], -1))
    basis = np.stack(blocks, -2)
    fk = basis[..., 0, _FK - _ROT :].reshape(J, L, 5, 4, copy=False)
    fk[..., 3, 3] = 1.0
    fk[..., 4, :3] = a
    return basis


class _Workspace:
    """Buffers of `LegChains.solve_local` for L legs of J joints, and views into them.

    Numpy's per-call overhead dominates on arrays this small, so a sweep is a fixed run of
    matmuls and ufuncs writing into these. Built once per shape and thread (see `_workspace`).
    """

    def __init__(self, L: int, J: int) -> None:
        self.coef = np.ones((J, L, 1, 3))  # (1, sin q, cos q)
        self.sin_q, self.cos_q = self.coef[..., 0, 1], self.coef[..., 0, 2]
        self.mats = np.empty((J, L, 1, _MATS))
        self.mats[..., _Y + 3] = 1.0
        self.by_angle = self.mats[..., _ROT:]
        steps = self.mats[..., :_UP].reshape(J, L, _UP // 4, 4, copy=False)
        up = self.mats[..., _UP:_FK].reshape(J, L, 4, _Y + 3, copy=False)
        self.fk = self.mats[..., _FK:].reshape(J, L, 5, 4, copy=False)
        self.target = np.ones((L, 1, 4))
        self.target_xyz = self.target[:, 0, :3]
        y_in = [self.target] + [self.mats[k, :, :, _Y : _Y + 4] for k in range(J - 1)]
        self.ups = [(y_in[k], up[k], self.mats[k, :, :, : _Y + 3]) for k in range(J)]
        self.foot = np.ones((L, 4, 1))  # (foot, 1), relative to the joint last turned
        self.foot_xyz, self.foot_col = self.foot[:, :3, 0], self.foot[:, :3]
        self.x = np.empty((L, _UP // 4, 1))
        self.angle = np.empty(L)
        self.delta = np.empty((J, L))
        self.lo_gap = np.empty((J, L))
        self.hi_gap = np.empty((J, L))
        self.w = np.ones((L, 3, 1))  # (1, sin delta, cos delta)
        self.sin_d, self.cos_d = self.w[:, 1, 0], self.w[:, 2, 0]
        self.frames = np.empty((J, L, 5, 4))
        # The tip joint sees the foot at (0, 0, 0, 1): its x is its step's last column.
        self.steps = []
        for k in range(J - 1, -1, -1):
            x = steps[k, :, :, 3] if k == J - 1 else self.x[:, :, 0]
            rotated = x[:, 3:].reshape(L, 3, 3, copy=False).swapaxes(1, 2)
            matrix = None if k == J - 1 else steps[k]
            args = (x[:, 0], x[:, 1], rotated, self.lo_gap[k], self.hi_gap[k], self.delta[k])
            self.steps.append((matrix, *args))

    def set_angles(self, q: np.ndarray, basis: np.ndarray) -> None:
        """Every joint's matrices for the angles `q` (J, L)."""
        np.sin(q, out=self.sin_q)
        np.cos(q, out=self.cos_q)
        np.matmul(self.coef, basis, out=self.by_angle)

    def chain(self) -> tuple[np.ndarray, np.ndarray]:
        """`local_chain` of the angles last set, from the segment transforms."""
        frames, fk = self.frames, self.fk
        frames[0] = fk[0]
        for k in range(1, fk.shape[0]):
            np.matmul(fk[k], frames[k - 1, :, :4], out=frames[k])
        J, L = frames.shape[:2]
        points = np.zeros((L, J + 1, 3))
        points[:, 1:] = frames[:, :, 3, :3].swapaxes(0, 1)
        return points, frames[:, :, 4, :3].swapaxes(0, 1).copy()


class _Workspaces(threading.local):
    def __init__(self) -> None:
        self.by_shape: dict[tuple[int, int], _Workspace] = {}


_WORKSPACES = _Workspaces()


def _workspace(L: int, J: int) -> _Workspace:
    """This thread's workspace for the shape; a solve never runs inside another one."""
    work = _WORKSPACES.by_shape.get((L, J))
    if work is None:
        work = _WORKSPACES.by_shape[(L, J)] = _Workspace(L, J)
    return work


# `solve_local_compiled`'s chain when it has none: the kernel takes arrays of fixed rank.
_NO_CHAIN = (np.zeros((0, 1, 3)), np.zeros((0, 1, 3)))


@dataclass(frozen=True)
class IKResult:
    angles: np.ndarray  # (L, J) radians
    error: np.ndarray  # (L,) metres from foot to target
    reached: np.ndarray  # (L,) bool: error within the reach tolerance
    iterations: int


@dataclass(frozen=True)
class LegChains:
    names: tuple[str, ...]  # (L,) L1..LP then R1..RP
    side: np.ndarray  # (L,) +1 left, -1 right
    pair: np.ndarray  # (L,) index of the pair, 0 = front
    attach: np.ndarray  # (L, 3) hip positions in the root frame, metres
    frame: np.ndarray  # (L, 3, 3) leg frames in the root frame (columns x, y, z)
    axes: np.ndarray  # (L, J, 3) unit joint axes, each in its parent segment's frame
    lengths: np.ndarray  # (L, J) segment lengths, metres
    limits: np.ndarray  # (L, J, 2) joint limits, radians
    rest: np.ndarray  # (L, J) rest angles, radians
    # (L,) the trunk segment each leg hangs from (0, the root, for all on a rigid trunk);
    # `attach` and `frame` are where it stands at rest, the trunk straight.
    segment: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    # CCD by the compiled kernel (kernels/ccd.py), or false by its numpy reference: per
    # simulation (scene `sim.kernels`).
    compiled: bool = True

    @property
    def n_legs(self) -> int:
        return len(self.names)

    @property
    def n_joints(self) -> int:
        return self.lengths.shape[1]

    @classmethod
    def of(cls, morphology: Morphology) -> LegChains:
        """The legs of `morphology` as (L, J) arrays. A leg of fewer joints than the most
        is padded with fixed zero-length links (axis z, limits and rest 0) at its tip."""
        chains = cls.of_specs(morphology.legs)
        segment = np.array([leg.segment for leg in morphology.legs], dtype=int)
        if not segment.any():
            return replace(chains, segment=segment)
        attach = chains.attach + morphology.segment_origins[segment]
        return replace(chains, attach=attach, segment=segment)

    @classmethod
    def of_specs(cls, legs: Sequence[LegSpec | AppendageSpec]) -> LegChains:
        """Chains of any jointed limbs in a leg's frame conventions (legs, or appendages
        for their forward kinematics), padded as `of` pads legs."""
        J = max(leg.n_joints for leg in legs)

        def rows(values: list[np.ndarray], fill: Any) -> np.ndarray:
            pad = [
                np.concatenate([v, np.broadcast_to(fill, (J - len(v), *v.shape[1:]))])
                for v in values
            ]
            return np.stack(pad)

        yaw = np.array([leg.rest_yaw for leg in legs])
        x = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
        z = np.broadcast_to([0.0, 0.0, 1.0], x.shape)
        y = cross(z, x)
        return cls(
            names=tuple(leg.name for leg in legs),
            side=np.array([leg.side for leg in legs]),
            pair=np.array([leg.pair for leg in legs]),
            attach=np.stack([leg.attach for leg in legs]),
            frame=np.stack([x, y, z], axis=-1),
            axes=rows([leg.axes for leg in legs], [0.0, 0.0, 1.0]),
            lengths=rows([leg.lengths for leg in legs], 0.0),
            limits=rows([leg.limits for leg in legs], [0.0, 0.0]),
            rest=rows([leg.rest for leg in legs], 0.0),
        )

    @classmethod
    def from_config(cls, creature: CreatureConfig) -> LegChains:
        """The legs of `creature` resolved at its scale (morphology.py)."""
        return cls.of(resolve(creature))

    def bases(self, root_pos: np.ndarray, root_rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World hip positions (L, 3) and leg frames (L, 3, 3) for a root pose."""
        return root_pos + self.attach @ root_rot.T, root_rot @ self.frame

    def forward(
        self, base_pos: np.ndarray, base_rot: np.ndarray, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (L, J+1, 3), the last being the foot, and segment frames (L, J, 3, 3)."""
        L, J = q.shape
        turns = axis_angle_matrices(self.axes, q)
        points = np.empty((L, J + 1, 3))
        frames = np.empty((L, J, 3, 3))
        R = base_rot
        points[:, 0] = base_pos
        for k in range(J):
            R = R @ turns[:, k]
            frames[:, k] = R
            points[:, k + 1] = points[:, k] + R[:, :, 0] * self.lengths[:, k : k + 1]
        return points, frames

    def solve(
        self,
        base_pos: np.ndarray,
        base_rot: np.ndarray,
        targets: np.ndarray,
        q0: np.ndarray,
        max_iterations: int = 20,
        tolerance: float = 2e-4,
        reach_tolerance: float = 1e-3,
    ) -> IKResult:
        """CCD towards world `targets` (L, 3) for legs based at `base_pos`, `base_rot`."""
        local_targets = ((targets - base_pos)[:, None] @ base_rot)[:, 0]
        chain = self.local_chain(q0)
        q, _, error, it = self.solve_local(local_targets, q0, chain, max_iterations, tolerance)
        return IKResult(q, error, error <= reach_tolerance, it)

    def local_chain(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (L, J+1, 3) and joint axes (L, J, 3) in each leg's own frame."""
        eye = np.broadcast_to(np.eye(3), (self.n_legs, 3, 3))
        points, frames = self.forward(np.zeros((self.n_legs, 3)), eye, q)
        parents = np.concatenate([eye[:, None], frames[:, :-1]], axis=1)
        return points, (parents @ self.axes[..., None])[..., 0]

    def solve_local(
        self,
        targets: np.ndarray,
        q0: np.ndarray,
        chain: tuple[np.ndarray, np.ndarray] | None,
        max_iterations: int,
        tolerance: float,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], np.ndarray, int]:
        """Cyclic coordinate descent in the leg frames, tip to base, within joint limits.

        `chain` is `local_chain(q0)`, kept from the last solve; only its foot is read, for the
        stopping test, so a warm start already on target costs no kinematics. With None (q0 a
        fresh guess, say extrapolated) at least one sweep runs and no chain is needed.
        Stops when every foot is within `tolerance`. Returns the angles, their chain (computed
        afresh from them), each foot's distance to its target, and the sweeps.

        Runs the compiled kernel `solve_local_compiled` (`compiled`, the default), or its
        numpy reference `solve_local_reference`. They agree within rounding (~1e-15; the
        tests hold them within 1e-9), but some shipped walks amplify any rounding difference
        (a 1e-15 nudge moves the thread's sag by tens of percent), so the recorded scene
        figures (tests/data/scene_figures.json) are the kernel's.
        """
        if self.compiled:
            return self.solve_local_compiled(targets, q0, chain, max_iterations, tolerance)
        return self.solve_local_reference(targets, q0, chain, max_iterations, tolerance)

    def solve_local_compiled(
        self,
        targets: np.ndarray,
        q0: np.ndarray,
        chain: tuple[np.ndarray, np.ndarray] | None,
        max_iterations: int,
        tolerance: float,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], np.ndarray, int]:
        """`solve_local` by the compiled kernel (kernels/ccd.py); ConfigError if numba cannot
        build it."""
        kernel = compiled_kernel("ccd", "solve_local")
        axes, lengths, lo, hi = self.kernel_tables
        has_chain = chain is not None
        points, joint_axes = chain if chain is not None else _NO_CHAIN
        q, points, joint_axes, error, it = kernel(
            axes,
            lengths,
            lo,
            hi,
            np.ascontiguousarray(targets, dtype=np.float64),
            np.ascontiguousarray(q0, dtype=np.float64),
            has_chain,
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(joint_axes, dtype=np.float64),
            int(max_iterations),
            float(tolerance),
        )
        return q, (points, joint_axes), error, int(it)

    def solve_local_reference(
        self,
        targets: np.ndarray,
        q0: np.ndarray,
        chain: tuple[np.ndarray, np.ndarray] | None,
        max_iterations: int,
        tolerance: float,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], np.ndarray, int]:
        """`solve_local` in numpy: the default, and the compiled kernel's reference."""
        if chain is not None:
            error = _distance(chain[0][:, -1], targets)
            if not (max_iterations > 0 and error.max() > tolerance):
                return q0.copy(), (chain[0].copy(), chain[1].copy()), error, 0
        basis, lo, hi = self._ccd_tables
        q = q0.T.copy()  # (J, L): contiguous rows make the ufuncs cheaper
        ws = _workspace(*q0.shape)
        foot, x, angle, w, sin_d, cos_d = ws.foot, ws.x, ws.angle, ws.w, ws.sin_d, ws.cos_d
        ws.target_xyz[:] = targets
        ws.set_angles(q, basis)
        it = 0
        while True:
            it += 1
            for y, up, out in ws.ups:  # the target into each joint's frame, base to tip
                np.matmul(y, up, out=out)
            np.subtract(lo, q, out=ws.lo_gap)
            np.subtract(hi, q, out=ws.hi_gap)
            for step, num, den, rotated, lo_gap, hi_gap, delta in ws.steps:  # tip to base
                if step is not None:
                    np.matmul(step, foot, out=x)
                # Turn towards the target about this joint's axis, within its limits.
                np.arctan2(num, den, out=angle)
                np.maximum(angle, lo_gap, out=angle)
                np.minimum(angle, hi_gap, out=delta)
                np.sin(delta, out=sin_d)
                np.cos(delta, out=cos_d)
                # Rodrigues, aa'v + sin K v + cos P v: the foot turned about this joint.
                np.matmul(rotated, w, out=ws.foot_col)
            q += ws.delta
            np.maximum(q, lo, out=q)  # q + delta may pass a limit by a rounding error
            np.minimum(q, hi, out=q)
            error = _distance(ws.foot_xyz, targets)
            ws.set_angles(q, basis)
            if it >= max_iterations or not error.max() > tolerance:
                break
        return q.T.copy(), ws.chain(), error, it

    def track(
        self,
        targets: np.ndarray,
        q: np.ndarray,
        q_before: np.ndarray,
        max_iterations: int,
        tolerance: float,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], np.ndarray, int]:
        """`solve_local` for targets that move smoothly from tick to tick.

        Starts from the angles extrapolated from the last two solutions (`q`, `q_before`):
        for a smooth motion that guess is already close, and CCD, which can crawl in some
        configurations, needs only a sweep or two to finish.
        """
        guess = clamp(2.0 * q - q_before, self.limits[..., 0], self.limits[..., 1])
        return self.solve_local(targets, guess, None, max_iterations, tolerance)

    @cached_property
    def kernel_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The compiled kernel's axes (L, J, 3), lengths, lower and upper limits (L, J)."""
        axes, lengths, lo, hi = (
            np.ascontiguousarray(x, dtype=np.float64)
            for x in (self.axes, self.lengths, self.limits[..., 0], self.limits[..., 1])
        )
        return axes, lengths, lo, hi

    @cached_property
    def _ccd_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`_ccd_basis` and the lower and upper joint limits, (J, L)."""
        lo, hi = self.limits[..., 0].T.copy(), self.limits[..., 1].T.copy()
        return _ccd_basis(self.axes, self.lengths), lo, hi

    def rest_feet(self) -> np.ndarray:
        """Foot positions (L, 3) in the root frame with every joint at its rest angle."""
        base_rot = np.broadcast_to(self.frame, (self.n_legs, 3, 3))
        points, _ = self.forward(self.attach, base_rot, self.rest)
        return points[:, -1]

    def nominal_footholds(self, body_height: float) -> np.ndarray:
        """Where the feet stand in the root frame: under the rest pose, at -body_height.

        The footprint is centred on the root, so that the posture rule (root = mean of the
        feet + body height) puts the root back where it was. Not so on a trunk with legs on
        its segments behind the root (a centipede): there the feet stay where the legs stand
        at rest, along the trunk, and the posture rule stands the root at its near feet's
        offset from them (control/segment_legs.py).
        """
        feet = self.rest_feet()
        centred = slice(1, 2) if self.segment.any() else slice(0, 2)  # y only, or x and y
        feet[:, centred] -= feet[:, centred].mean(axis=0)
        feet[:, 2] = -body_height
        return feet

    def stride_reach_error(self, stride: float, body_height: float) -> str | None:
        """A sentence when the stride's ends put some foot beyond its leg's reach, else None."""
        holds = self.nominal_footholds(body_height)
        base_rot = np.broadcast_to(self.frame, (self.n_legs, 3, 3))
        fwd = np.array([0.5 * stride, 0.0, 0.0])
        for target in (holds + fwd, holds - fwd):
            result = self.solve(self.attach, base_rot, target, self.rest, max_iterations=60)
            if not result.reached.all():
                worst = int(np.argmax(result.error))
                dist = np.linalg.norm(target[worst] - self.attach[worst])
                reach = self.lengths[worst].sum()
                return (
                    f"a {stride:g} m stride puts leg {self.names[worst]}'s foot out of reach "
                    f"({dist:.3f} m from its hip; the leg is {reach:.3f} m long, within its joint"
                    f" limits it misses by {result.error[worst] * 1000:.1f} mm)"
                )
        return None
