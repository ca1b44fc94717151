"""The trunk behind the root: segments that follow the root's path, like a train its track.

The kinematic root leaves a track (the polyline of its origin's past places). Each segment
behind it has its joint on that track at its rest distance behind the root (the sum of the
joint spacings before it), faces along the track toward the one ahead, and shares the
root's up; so a long body bends around a turn and each segment passes where the root
passed. Walking backward, the root takes its track back (the points it recrosses are
dropped). Segments that carry legs (a centipede's) stand, each, at body height over their
own and their neighbours' feet, along the root's up where it passed there (the track keeps
it), and pitch along the line to the joint behind, so the trunk follows a support's bends
and slopes under it rather than the root's tilt. The joints' yaw and pitch, relative to
the segment ahead and within their limits, are the dynamic servos' targets; and each
dynamic segment is pulled after its kinematic place by the root's force law (per kg,
horizontal only), so its weight still loads the supports. With no segments behind the
root, nothing here does anything.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.geometry import cross, matrix_to_quat
from skitter.kernels import kernel
from skitter.morphology import Morphology
from skitter.posture import Posture

__all__ = ["TrunkTrain"]

STAND_REACH = 2  # segments on each side whose feet a segment's height is fitted through
# Where the track is sampled around each point read from it, in segment spacings (a box
# filter one spacing long), on a trunk whose segments carry legs.
_SMEAR = np.linspace(-0.5, 0.5, 5)
_NO_FEET = np.zeros((0, 3))  # the segments follow the track alone


class TrunkTrain:
    def __init__(
        self,
        morphology: Morphology,
        backend: Backend,
        world_up: np.ndarray,
        vertical: bool,
        compiled: bool = False,
    ) -> None:
        followers = morphology.segments[1:]
        self.backend = backend
        self.count = len(followers)
        self.mass = morphology.segment_mass[1:]  # parts and legs
        self.follower_mass = float(self.mass.sum())
        self.world_up = world_up
        self.vertical = vertical
        k = self.count
        self.pos = np.zeros((k, 3))  # kinematic joints, world
        self.rot = np.tile(np.eye(3), (k, 1, 1))  # kinematic frames (columns fwd, left, up)
        self.q = np.zeros((k, 2))  # yaw, pitch toward the segment ahead
        # The copy's turns by kernels/display.py (`copy_poses`), unless the kernels are off.
        self._frame_quats: Callable[[np.ndarray], np.ndarray] | None = None
        if not k:
            return
        joints = [seg.joint for seg in followers]
        assert all(j is not None for j in joints)  # every follower has its joint
        self.attach = np.stack([j.attach for j in joints if j is not None])
        self.spacing = np.sqrt((self.attach * self.attach).sum(axis=1))
        self.behind = np.cumsum(self.spacing)  # track distance from the root to each joint
        # How far behind a joint its segment's direction is read: its own spacing (the
        # next joint's, where there is one).
        self.lookback = np.concatenate([self.spacing[1:], self.spacing[-1:]])
        self._distances = np.concatenate([self.behind, self.behind + self.lookback])
        # Which feet each segment stands over: its own legs' and those of the two segments
        # on each side (row b for segment b + 1); none on a trunk whose legs all hang from
        # the root.
        on = np.array([leg.segment for leg in morphology.legs])
        near = np.abs(on[None, :] - np.arange(1, k + 1)[:, None]) <= STAND_REACH
        self.stands = bool(near.any()) and bool((on > 0).any())
        self.over = near.astype(float)
        self.count_over = np.maximum(self.over.sum(axis=1), 1.0)
        smear = _SMEAR * float(self.spacing.min())
        self.smear_reach = float(smear.max()) if self.stands else 0.0
        self._smeared = np.maximum((self._distances[None, :] + smear[:, None]).ravel(), 0.0)
        self._before = np.empty((k, 3, 3))  # each segment's frame ahead of it
        self.limits = np.array([[j.yaw_limit, j.pitch_limit] for j in joints if j is not None])
        kp, ki, kd = morphology.body_pid.for_mass(1.0)
        self.gains = np.array([kp, ki, kd], dtype=float)  # per kg
        self.integral_limit = morphology.body_pid.integral_limit
        self.integral = np.zeros((k, 3))
        self.last_error: np.ndarray | None = None
        self.track = np.zeros((0, 3))
        self.step = 0.05 * float(self.spacing.min())  # a new track point every so far
        self.body_height = morphology.posture.body_height
        # `update` and `drive` by their compiled kernels (kernels/trunk.py), unless the
        # kernels are off; `drive`'s writing where the engine reads.
        self._follow = kernel("trunk", "follow") if compiled else None
        self._drive = kernel("trunk", "drive") if compiled else None
        self._error = np.zeros((k, 3))  # the compiled drive's last error, kept in place
        self._tables = backend.trunk_tables() if compiled else None
        if compiled:
            self._frame_quats = kernel("display", "frame_quats")
        self.read = self._smeared if self.stands else self._distances  # the distances read
        self._no_floor = np.zeros((k, 3))
        # How much track the segments read (their last's lookback, smeared), and how many
        # times each distance is read (the smear's).
        self.need = float(self.behind[-1] + self.lookback[-1]) + self.smear_reach
        self.smears = len(_SMEAR) if self.stands else 1

    def place(self, root: Posture) -> None:
        """Lay the segments straight behind the root at rest, and their track with them."""
        if not self.count:
            return
        R, p = root.rotation, root.position
        points = [p]
        for a in self.attach:
            points.append(points[-1] + R @ a)
        points.append(points[-1] - R[:, 0] * self.spacing[-1])
        # Each track point with the root's up there (columns 3-5).
        self.track = np.hstack([np.array(points), np.tile(root.up, (len(points), 1))])
        self.update(root)
        self.last_error = None

    def update(
        self, root: Posture, touched: np.ndarray | None = None, floor: np.ndarray | None = None
    ) -> None:
        """The segments' kinematic places and joint angles for the root at `root`; segments
        that carry legs stand over where their feet last `touched` the support (world), not
        below their `floor` (the lowest places their joints may take, clearance.py)."""
        if not self.count:
            return
        need = self.need
        if self._follow is not None:
            self.track, self.pos, rot, q = self._follow(
                root.position, root.up, np.ascontiguousarray(root.rotation), self.track,
                self.step, need, self.smear_reach, self.stands, self.read, self.smears,
                self.count,
                _NO_FEET if touched is None else np.ascontiguousarray(touched),
                self._no_floor if floor is None else np.ascontiguousarray(floor),
                floor is not None, self.over, self.count_over, self.body_height, self.limits,
            )  # fmt: skip
            self.rot[...] = rot
            self.q[...] = q
            return
        o, up = root.position, root.up
        here = np.concatenate([o, up])
        track = self.track
        # Points the root has walked back over are dropped; a new point every `step`.
        while len(track) > 2 and float((o - track[1, :3]) @ (track[0, :3] - track[1, :3])) < 0.0:
            track = track[1:]
        if float(np.linalg.norm(o - track[0, :3])) > self.step:
            track = np.vstack([here, track])
        else:
            track = np.vstack([here, track[1:]])
        lengths = np.sqrt((np.diff(track[:, :3], axis=0) ** 2).sum(axis=1))
        along = np.concatenate([[0.0], np.cumsum(lengths)])
        if along[-1] < need:  # too short (walking back past the rest): extend it straight
            tail = track[-1, :3] - track[-2, :3]
            tail /= max(float(np.linalg.norm(tail)), 1e-12)
            end = track[-1, :3] + tail * (need - along[-1] + self.step)
            track = np.vstack([track, np.concatenate([end, track[-1, 3:]])])
            along = np.append(along, need + self.step)
        keep = int(np.searchsorted(along, need + 2.0 * self.step + self.smear_reach)) + 2
        self.track = track[:keep]
        if self.stands:
            # Averaged over a segment's length of track: the root sways by millimetres at
            # every step (its feet's centre moves as they land), and segments a step apart
            # would take that up as a zigzag of tens of degrees.
            points = self._at(track, along, self._smeared).reshape(len(_SMEAR), -1, 6)
            points = points.mean(axis=0)
        else:
            points = self._at(track, along, self._distances)
        joints, ahead = points[: self.count, :3].copy(), points[self.count :, :3]
        rot = self.rot
        if self.stands and touched is not None:
            # Each segment's up: the root's when it passed there.
            ups = points[: self.count, 3:]
            ups = ups / np.maximum(np.sqrt((ups * ups).sum(axis=1)), 1e-12)[:, None]
            joints, forward = self._stand(joints, ahead, ups, touched, floor)
            left = cross(ups, forward)
            left /= np.maximum(np.sqrt((left * left).sum(axis=1)), 1e-12)[:, None]
            rot[:, :, 0] = forward
            rot[:, :, 1] = left
            rot[:, :, 2] = cross(forward, left)
        else:
            # Each segment faces along the track toward its joint, normal to the root's up.
            forward = joints - ahead
            forward -= (forward @ up)[:, None] * up
            forward /= np.maximum(np.sqrt((forward * forward).sum(axis=1)), 1e-12)[:, None]
            rot[:, :, 0] = forward
            rot[:, :, 1] = cross(np.broadcast_to(up, forward.shape), forward)
            rot[:, :, 2] = up
        # Yaw then pitch of each against the one ahead (the root for the first).
        before = self._before
        before[0] = root.rotation
        before[1:] = rot[:-1]
        rel = np.einsum("kji,kjl->kil", before, rot)
        yaw = np.arctan2(rel[:, 1, 0], rel[:, 0, 0])
        pitch = np.arctan2(-rel[:, 2, 0], np.hypot(rel[:, 0, 0], rel[:, 1, 0]))
        self.q[:, 0], self.q[:, 1] = yaw, pitch
        np.clip(self.q, -self.limits, self.limits, out=self.q)
        self.pos = joints

    def _stand(
        self,
        joints: np.ndarray,
        ahead: np.ndarray,
        ups: np.ndarray,
        touched: np.ndarray,
        floor: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The joints moved along their `ups` to body height over the support under them,
        and each segment's forward: from the joint
        behind it (the last: its track point) to its own, so it pitches with the feet.

        The support's height at a joint: the mean height, along the segment's up (the
        root's up where it passed there: the support's normal, from its feet), of the
        places its segment's feet and its neighbours' (`STAND_REACH`) last touched it (a
        foot in the air counts where it lifted off), so it moves only as feet land. Along
        the support's normal, the feet's stagger along a slope does not count."""
        target = (self.over * (ups @ touched.T)).sum(axis=1) / self.count_over
        target += self.body_height
        # Smoothed along the trunk too ([1, 2, 1] / 4): each mean moves as a foot of its
        # window lands, and neighbours' feet land at other times of the wave.
        if len(target) > 2:
            target[1:-1] = 0.25 * (target[:-2] + target[2:]) + 0.5 * target[1:-1]
        # The lift off the track, unsmoothed: the track carries the root's bob, a step
        # long, which segments a step apart would take up as a zigzag; the feet's heights
        # change only as feet land (and boards move), smoothed along the trunk above.
        lift = target - (joints * ups).sum(axis=1)
        if floor is not None:  # and never below the floor (NaN: none found there)
            least = ((floor - joints) * ups).sum(axis=1)
            lift = np.where(least > lift, least, lift)
        joints = joints + lift[:, None] * ups
        behind = np.vstack([joints[1:], ahead[-1:] + lift[-1] * ups[-1]])
        forward = joints - behind
        forward /= np.maximum(np.sqrt((forward * forward).sum(axis=1)), 1e-12)[:, None]
        return joints, forward

    def poses(self, root: Posture) -> tuple[np.ndarray, np.ndarray]:
        """Every segment's kinematic pose, the root's (`root`) first: (B, 3), (B, 3, 3)."""
        return (
            np.vstack([root.position[None], self.pos]),
            np.concatenate([root.rotation[None], self.rot]),
        )

    @staticmethod
    def _at(track: np.ndarray, along: np.ndarray, distances: np.ndarray) -> np.ndarray:
        """Points (N, 6: place and up) at `distances` along the polyline `track`
        (cumulative `along`)."""
        i = np.clip(np.searchsorted(along, distances) - 1, 0, len(along) - 2)
        w = ((distances - along[i]) / np.maximum(along[i + 1] - along[i], 1e-15))[:, None]
        return track[i] + w * (track[i + 1] - track[i])

    def drive(self, state: DynamicState, dt: float) -> None:
        """Aim the dynamic joints at the kinematic angles and pull each dynamic segment after
        its kinematic joint: mass × (kp e + ki ∫e + kd ė), normal to gravity."""
        if not self.count:
            return
        if self._drive is not None and self._tables is not None:
            known = self.last_error is not None
            self._drive(
                self.q, self.pos, state.segment_pos, self.world_up, self.vertical,
                self._error, known, self.integral, self.integral_limit, self.gains,
                self.mass, dt, *self._tables,
            )  # fmt: skip
            self.last_error = self._error
            return
        self.backend.set_trunk_targets(self.q)
        error = self.pos - state.segment_pos
        if not self.vertical:
            error -= (error @ self.world_up)[:, None] * self.world_up
        rate = np.zeros_like(error) if self.last_error is None else (error - self.last_error) / dt
        self.last_error = error
        limit = self.integral_limit
        self.integral = np.clip(self.integral + error * dt, -limit, limit)
        kp, ki, kd = self.gains
        force = self.mass[:, None] * (kp * error + ki * self.integral + kd * rate)
        self.backend.apply_segment_forces(force)

    def copy_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """The kinematic copy's segments behind the root: positions (B-1, 3) and w-first
        turns (B-1, 4)."""
        if self._frame_quats is not None:
            return self.pos, self._frame_quats(self.rot)
        return self.pos, self.copy_quats_reference()

    def copy_quats_reference(self) -> np.ndarray:
        """The copy's turns in numpy: kernels/display.py `frame_quats`'s reference."""
        return np.array([matrix_to_quat(R) for R in self.rot]).reshape(-1, 4)

    def pose(self) -> None:
        """Pose the kinematic copy's segments."""
        if self.count:
            self.backend.set_kinematic_trunk(*self.copy_poses())
