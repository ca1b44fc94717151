"""The engine's kinematic copy (mocap bodies), posed as the kinematic model stands.

The copy is only seen: it never collides and rays ignore it. It is written when someone
looks (a video frame, a viewer) and for the recording export reads (recorder.py), its leg
segments by a compiled kernel (kernels/display.py) unless the kernels are off.
"""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.appendages import Appendages
from skitter.control.body import KinematicBody
from skitter.control.trunk import TrunkTrain
from skitter.geometry import matrix_to_quat
from skitter.kernels import kernel
from skitter.kinematics import LegChains

__all__ = ["KinematicDisplay"]


class KinematicDisplay:
    def __init__(
        self, backend: Backend, chains: LegChains, appendages: Appendages, trunk: TrunkTrain
    ) -> None:
        self.backend = backend
        self.chains = chains
        self.appendages = appendages
        self.trunk = trunk
        self.stale = False  # the body moved since the copy was last posed
        self._segment_quats = np.zeros((chains.n_legs, chains.n_joints, 4))
        self._unit = np.tile([1.0, 0.0, 0.0], (chains.n_legs, chains.n_joints, 1))
        self.compiled = kernel("display", "leg_segments") if chains.compiled else None

    def pose(self, body: KinematicBody) -> None:
        """Pose the copy as `body` stands, if it moved since the last time."""
        if self.stale:
            self._pose(body)
            self.stale = False

    def _pose(self, body: KinematicBody) -> None:
        if self.compiled is not None:  # kernels/display.py
            starts, quats = self.compiled(
                body.base_pos, body.base_rot, body.chain[0], self.chains.lengths
            )
        else:
            starts, quats = self._segments(body)
        self.backend.set_kinematic_pose(
            body.posture.position, matrix_to_quat(body.posture.rotation), starts, quats
        )
        self.appendages.pose(body.posture)
        self.trunk.pose()

    def _segments(self, body: KinematicBody) -> tuple[np.ndarray, np.ndarray]:
        """Each leg segment's world start and turn (kernels/display.py's reference)."""
        base_pos, base_rot = body.base_pos, body.base_rot
        points = base_pos[:, None] + body.chain[0] @ base_rot.transpose(0, 2, 1)
        # A shorter leg's padding links have no length: they are not in the engine's copy.
        lengths = self.chains.lengths[..., None]
        d = np.divide(points[:, 1:] - points[:, :-1], lengths, out=self._unit, where=lengths > 0)
        # Capsules are round, so the shortest turn from +x onto each segment poses it:
        # q = (1 + dx, 0, -dz, dy) / sqrt(2 + 2 dx).
        quat = self._segment_quats
        quat[..., 0] = 1.0 + d[..., 0]
        quat[..., 2] = -d[..., 2]
        quat[..., 3] = d[..., 1]
        quat /= np.sqrt(np.maximum(2.0 * quat[..., :1], 1e-18))
        quat[quat[..., 0] < 1e-9] = (0.0, 0.0, 0.0, 1.0)  # pointing straight back along -x
        return points[:, :-1], quat
