"""Leg chains: forward kinematics and CCD inverse kinematics, vectorised over legs.

Every leg of a creature has the same number of joints J; L, the number of legs, is whatever
the creature file says. Arrays are shaped (L, J, ...) and no code here loops over legs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.config.creature import CreatureConfig
from skitter.geometry import axis_angle_matrices, cross, normalize

__all__ = ["IKResult", "LegChains"]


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

    @property
    def n_legs(self) -> int:
        return len(self.names)

    @property
    def n_joints(self) -> int:
        return self.lengths.shape[1]

    @classmethod
    def from_config(cls, creature: CreatureConfig) -> LegChains:
        """Left legs as written, right legs mirrored across the body's sagittal plane."""
        s = creature.scale
        left_yaw = np.radians([leg.rest_yaw_deg for leg in creature.legs])
        attach_l = np.array([leg.attach for leg in creature.legs]) * s
        axes_l = normalize(np.array([leg.joint_axes for leg in creature.legs], dtype=float))
        # A mirror image of a rotation about (ax, ay, az) in a right-handed leg frame on the
        # other side is a rotation about (-ax, ay, -az) by the same angle.
        axes_r = axes_l * np.array([-1.0, 1.0, -1.0])
        yaw = np.concatenate([left_yaw, -left_yaw])
        x = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
        z = np.broadcast_to([0.0, 0.0, 1.0], x.shape)
        y = cross(z, x)
        lengths = np.array([leg.segment_lengths for leg in creature.legs]) * s
        limits = np.radians(np.array([leg.joint_limits_deg for leg in creature.legs], float))
        rest = np.radians(np.array([leg.rest_angles_deg for leg in creature.legs], float))
        n = len(creature.legs)
        return cls(
            names=tuple([f"L{leg.name}" for leg in creature.legs] + [f"R{leg.name}" for leg in creature.legs]),
            side=np.concatenate([np.ones(n), -np.ones(n)]),
            pair=np.concatenate([np.arange(n), np.arange(n)]),
            attach=np.concatenate([attach_l, attach_l * np.array([1.0, -1.0, 1.0])]),
            frame=np.stack([x, y, z], axis=-1),
            axes=np.concatenate([axes_l, axes_r]),
            lengths=np.concatenate([lengths, lengths]),
            limits=np.concatenate([limits, limits]),
            rest=np.concatenate([rest, rest]),
        )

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
        q, _, error, it = self.solve_local(
            local_targets, q0, chain, max_iterations, tolerance
        )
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
        chain: tuple[np.ndarray, np.ndarray],
        max_iterations: int,
        tolerance: float,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], np.ndarray, int]:
        """Cyclic coordinate descent in the leg frames, tip to base, within joint limits.

        `chain` is `local_chain(q0)`; the controller keeps it from the last solve so a warm
        start costs no forward kinematics. Stops when every foot is within `tolerance`.
        Returns the angles, their chain, each foot's distance to its target, and the sweeps.
        """
        q = q0.copy()
        points, waxes = chain[0].copy(), chain[1].copy()
        J = q.shape[1]
        lo, hi = self.limits[..., 0], self.limits[..., 1]
        error = np.linalg.norm(points[:, -1] - targets, axis=-1)
        it = 0
        while it < max_iterations and error.max() > tolerance:
            it += 1
            for k in range(J - 1, -1, -1):
                a = waxes[:, k]
                pivot = points[:, k]
                u = points[:, -1] - pivot
                v = targets - pivot
                # Angle from u to v seen along a; the triple product needs no projection.
                ua = (u * a).sum(axis=-1)
                va = (v * a).sum(axis=-1)
                angle = np.arctan2((a * cross(u, v)).sum(axis=-1), (u * v).sum(axis=-1) - ua * va)
                new = np.minimum(np.maximum(q[:, k] + angle, lo[:, k]), hi[:, k])
                delta = new - q[:, k]
                q[:, k] = new
                # Turn every point and axis past joint k about its axis through its pivot.
                c = np.cos(delta)[:, None, None]
                s = np.sin(delta)[:, None, None]
                stacked = np.concatenate([points[:, k + 1 :] - pivot[:, None], waxes[:, k + 1 :]], 1)
                a3 = a[:, None]
                dot = (stacked * a3).sum(axis=-1, keepdims=True)
                turned = stacked * c + cross(a3, stacked) * s + a3 * dot * (1.0 - c)
                n = J - k
                points[:, k + 1 :] = pivot[:, None] + turned[:, :n]
                waxes[:, k + 1 :] = turned[:, n:]
            error = np.linalg.norm(points[:, -1] - targets, axis=-1)
        return q, (points, waxes), error, it

    def rest_feet(self) -> np.ndarray:
        """Foot positions (L, 3) in the root frame with every joint at its rest angle."""
        points, _ = self.forward(self.attach, np.broadcast_to(self.frame, (self.n_legs, 3, 3)), self.rest)
        return points[:, -1]

    def nominal_footholds(self, body_height: float) -> np.ndarray:
        """Where the feet stand in the root frame: under the rest pose, at -body_height.

        The footprint is centred on the root, so that the posture rule (root = mean of the
        feet + body height) puts the root back where it was.
        """
        feet = self.rest_feet()
        feet[:, :2] -= feet[:, :2].mean(axis=0)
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
