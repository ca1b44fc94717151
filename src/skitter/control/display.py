"""The engine's kinematic copy (mocap bodies), posed as the kinematic model stands.

The copy is only seen: it never collides and rays ignore it. It is written when someone
looks (a video frame, a viewer). The recording export reads (recorder.py) takes its poses
as computed, every tick, without posing the engine's copy (`record`), together with the
dynamic parts' poses: by one compiled call (kernels/display.py) unless the kernels are
off; appendage and trunk copies, where a creature has them, in numpy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.appendages import Appendages
from skitter.control.body import KinematicBody
from skitter.control.trunk import TrunkTrain
from skitter.geometry import matrix_to_quat
from skitter.kernels import kernel
from skitter.kinematics import LegChains

if TYPE_CHECKING:  # the kernels' module imports numba: a run need not
    from skitter.kernels.display import RecordInputs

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
        self.compiled_record = kernel("display", "record_poses") if chains.compiled else None
        self.rows = backend.copy_rows
        # Whether the creature has appendage or trunk copies (`record_copies` poses them).
        self.has_copies = bool(appendages.count or trunk.count)
        # The appendage and trunk copies recorded: their part rows and which of each
        # pose they take (resolved once; most have a part row for every copy).
        self._appendage_put = self._recorded(self.rows.appendages)
        self._trunk_put = self._recorded(self.rows.trunk)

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

    def record(
        self,
        body: KinematicBody,
        part_pos: np.ndarray,
        part_quat: np.ndarray,
        kin_pos: np.ndarray,
        kin_quat: np.ndarray,
    ) -> None:
        """Write the creature's part poses (P, 3), (P, 4) and its kinematic copy's as
        `pose` would leave them (NaN for parts without one) into these rows."""
        xpos, xquat, parts = self.backend.part_pose_tables()
        if self.compiled_record is not None:  # kernels/display.py
            self.compiled_record(
                xpos, xquat, *self.record_inputs(body), part_pos, part_quat, kin_pos, kin_quat
            )
        else:
            self._record(body, xpos, xquat, parts, part_pos, part_quat, kin_pos, kin_quat)
        self.record_copies(body, kin_pos, kin_quat)

    def record_inputs(self, body: KinematicBody) -> RecordInputs:
        """kernels/display.py `record_poses`' inputs for `body` now, all but the engine's
        frames (`Backend.part_pose_tables`) and the rows it writes: the recording's own
        compiled call takes them (kernels/record.py)."""
        rows = self.rows
        return (
            self.backend.part_pose_tables()[2], body.base_pos, body.base_rot, body.chain[0],
            self.chains.lengths, body.posture.position, body.posture.rotation, rows.root,
            rows.segments,
        )  # fmt: skip

    def record_copies(self, body: KinematicBody, kin_pos: np.ndarray, kin_quat: np.ndarray) -> None:
        """The appendage and trunk copies' poses, into these rows (`record` and the compiled
        recording write the root's and the legs' first)."""
        if self.appendages.count:
            target, source = self._appendage_put
            pos, quat = self.appendages.copy_poses(body.posture)
            kin_pos[target], kin_quat[target] = pos[source], quat[source]
        if self.trunk.count:
            target, source = self._trunk_put
            pos, quat = self.trunk.copy_poses()
            kin_pos[target], kin_quat[target] = pos[source], quat[source]

    @staticmethod
    def _recorded(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The part rows of the copies with one (`rows` >= 0), and those copies' places."""
        source = np.flatnonzero(rows >= 0)
        return rows[source], source

    def _record(
        self,
        body: KinematicBody,
        xpos: np.ndarray,
        xquat: np.ndarray,
        parts: np.ndarray,
        part_pos: np.ndarray,
        part_quat: np.ndarray,
        kin_pos: np.ndarray,
        kin_quat: np.ndarray,
    ) -> None:
        """`record`'s root and legs in numpy: kernels/display.py `record_poses`'s reference."""
        part_pos[:] = xpos[parts]
        part_quat[:] = xquat[parts]
        kin_pos[:] = np.nan
        kin_quat[:] = np.nan
        rows = self.rows
        root = np.array([rows.root])
        self._put(
            root, body.posture.position[None], matrix_to_quat(body.posture.rotation)[None],
            kin_pos, kin_quat,
        )  # fmt: skip
        starts, quats = self._segments(body)
        self._put(rows.segments, starts, quats, kin_pos, kin_quat)

    @staticmethod
    def _put(
        rows: np.ndarray, pos: np.ndarray, quat: np.ndarray, kin_pos: np.ndarray,
        kin_quat: np.ndarray,
    ) -> None:  # fmt: skip
        """Poses (..., 3), (..., 4) into the rows `rows` (shaped as their leading axes; -1:
        not recorded) of `kin_pos`, `kin_quat`."""
        kept = rows >= 0
        kin_pos[rows[kept]] = pos[kept]
        kin_quat[rows[kept]] = quat[kept]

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
