"""Appendages that do not walk (claws, pedipalps, antennae, a tail): rest angles plus sway.

Every tick the dynamic appendages' servos are aimed at rest + sway × sin(2π t / period),
left and right half a period apart, so a pair waves alternately; the kinematic copy shows
the same angles on the kinematic body. Nothing here looks at the feet or the supports.
Angles are flat (chain by chain, joint by joint: the backend's order).
"""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.geometry import matrix_to_quat
from skitter.kernels import kernel
from skitter.kinematics import LegChains
from skitter.morphology import Morphology
from skitter.posture import Posture

__all__ = ["Appendages"]


class Appendages:
    def __init__(self, morphology: Morphology, backend: Backend) -> None:
        specs = morphology.appendages
        self.backend = backend
        self.count = len(specs)
        self.q = np.zeros(0)
        if not specs:
            return
        self.chains = LegChains.of_specs(specs)
        J = self.chains.n_joints
        # Which (chain, joint) slots of the padded chains are real joints, in flat order.
        self._real = np.arange(J)[None, :] < np.array([a.n_joints for a in specs])[:, None]
        flat = [np.asarray(getattr(a, key), float) for a in specs for key in ("rest", "sway")]
        self._rest = np.concatenate(flat[0::2])
        self._sway = np.concatenate(flat[1::2])
        each = [a.n_joints for a in specs]
        self._omega = np.repeat([2.0 * np.pi / a.sway_period for a in specs], each)
        self._phase = np.repeat([np.pi if a.side < 0 else 0.0 for a in specs], each)
        self._padded = np.zeros((len(specs), J))
        self.q = self._rest.copy()
        axes, lengths, _, _ = self.chains.kernel_tables
        self._tables = (axes, lengths)
        # kernels/display.py's, unless the kernels are off (the numpy path needs no numba).
        self._compiled = kernel("display", "chain_poses") if backend.compiled else None
        # The sway by kernels/drive.py, written where the engine reads it, into one of two
        # arrays in turn (a tick's angles hold through the next tick, as its other arrays).
        self._sway_kernel = kernel("drive", "sway") if backend.compiled else None
        self._targets = backend.appendage_tables() if backend.compiled else None
        self._angles = (np.zeros(len(self._rest)), np.zeros(len(self._rest)))
        self._turn = 0

    def angles(self, time: float) -> np.ndarray:
        """Every appendage joint's angle at `time` (s), flat."""
        return self._rest + self._sway * np.sin(self._omega * time + self._phase)

    def drive(self, time: float) -> None:
        """Aim the dynamic appendages at this moment's angles."""
        if not self.count:
            return
        if self._sway_kernel is not None and self._targets is not None:
            self._turn ^= 1
            q = self.q = self._angles[self._turn]
            self._sway_kernel(
                time, self._rest, self._sway, self._omega, self._phase, q, *self._targets
            )
            return
        self.q = self.angles(time)
        self.backend.set_appendage_targets(self.q)

    def copy_poses(self, posture: Posture) -> tuple[np.ndarray, np.ndarray]:
        """The kinematic copy's appendage segments on the kinematic body at the last
        angles: world starts (A, 3) and w-first turns (A, 4), in the backend's order. By
        the compiled kernel (kernels/display.py `chain_poses`) unless the kernels are off."""
        if self._compiled is None or not self.backend.compiled:
            return self.copy_poses_reference(posture)
        self._padded[self._real] = self.q
        c = self.chains
        poses: tuple[np.ndarray, np.ndarray] = self._compiled(
            posture.position, posture.rotation, c.attach, c.frame, *self._tables,
            self._padded, self._real,
        )  # fmt: skip
        return poses

    def copy_poses_reference(self, posture: Posture) -> tuple[np.ndarray, np.ndarray]:
        """`copy_poses` in numpy: kernels/display.py `chain_poses`'s reference."""
        self._padded[self._real] = self.q
        base_pos, base_rot = self.chains.bases(posture.position, posture.rotation)
        points, frames = self.chains.forward(base_pos, base_rot, self._padded)
        segment_pos = points[:, :-1][self._real]
        return segment_pos, np.array([matrix_to_quat(R) for R in frames[self._real]])

    def pose(self, posture: Posture) -> None:
        """Pose the kinematic copy's appendages on the kinematic body at the last angles."""
        if self.count:
            self.backend.set_kinematic_appendages(*self.copy_poses(posture))
