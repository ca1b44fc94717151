"""The kinematic body: its pose follows the feet (posture.py), its legs reach them by CCD IK.

Legs first, body follows: the target pose comes from the feet, unfiltered, and the
displayed (kinematic) pose is that target smoothed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.control.params import IK_SWEEPS
from skitter.kernels import kernel
from skitter.kinematics import LegChains
from skitter.posture import FootLayout, Posture, PostureFilter, posture_from_feet

__all__ = ["KinematicBody", "follow_feet", "pose_legs"]


@dataclass
class KinematicBody:
    """The kinematic model as it stands after a tick."""

    posture: Posture  # filtered: the kinematic body
    # Unfiltered pose from the feet, the frame foot paths are laid in: planning swings
    # from the lagging filtered body would shorten every step by the filter's lag.
    target: Posture
    q: np.ndarray  # (L, J) joint angles
    q_before: np.ndarray  # (L, J) one tick earlier, for the IK's extrapolated start
    chain: tuple[np.ndarray, np.ndarray]  # LegChains.local_chain of q: points, joint axes
    base_pos: np.ndarray  # (L, 3) world: each leg's base
    base_rot: np.ndarray  # (L, 3, 3)
    start_up: np.ndarray  # the up the creature was placed with


def follow_feet(
    body: KinematicBody,
    feet: np.ndarray,
    planted: np.ndarray,
    layout: FootLayout,
    smoothing: PostureFilter,
    body_height: float,
    compiled: bool = True,
) -> None:
    """The target pose from the feet, and the kinematic pose: that target smoothed. By the
    compiled kernel (kernels/posture.py), or by its numpy reference (posture.py)."""
    forward, start_up = body.target.forward, body.start_up
    # On a line of footholds the roll is kept from the start: upright on a thread's top,
    # inverted beneath it. Elsewhere the feet's footprint decides.
    keep_up = start_up - start_up.dot(forward) * forward
    if not compiled:
        body.target = posture_from_feet(feet, layout, body_height, forward, keep_up, planted)
        body.posture = smoothing.update(body.target)
        return
    position, fwd, up, line, frame, f_pos, f_fwd, f_up, f_frame = kernel(
        "posture", "follow_feet"
    )(
        feet, layout.ring, layout.forward_weights, planted, body_height, forward, keep_up,
        smoothing.state, smoothing.factor,
    )  # fmt: skip
    body.target = Posture(position, fwd, up, line, frame)
    body.posture = Posture(f_pos, f_fwd, f_up, frame=f_frame)


def pose_legs(
    body: KinematicBody,
    chains: LegChains,
    feet: np.ndarray,
    tolerance: float,
    compiled: bool = True,
) -> np.ndarray:
    """CCD IK from the kinematic pose toward `feet` (world); returns where the kinematic
    feet reach (L, 3). By the compiled kernel (kernels/ccd.py `pose_legs`), or in numpy."""
    if compiled:
        axes, lengths, lo, hi = chains.kernel_tables
        q, points, joint_axes, base_pos, base_rot, reached = kernel("ccd", "pose_legs")(
            body.posture.position, body.posture.rotation, chains.attach, chains.frame, axes,
            lengths, lo, hi, feet, body.q, body.q_before, IK_SWEEPS, tolerance,
        )  # fmt: skip
        body.q_before, body.q, body.chain = body.q, q, (points, joint_axes)
        body.base_pos, body.base_rot = base_pos, base_rot
        return reached
    base_pos, base_rot = chains.bases(body.posture.position, body.posture.rotation)
    local = ((feet - base_pos)[:, None] @ base_rot)[:, 0]
    q, body.chain, _, _ = chains.track(local, body.q, body.q_before, IK_SWEEPS, tolerance)
    body.q_before, body.q = body.q, q
    body.base_pos, body.base_rot = base_pos, base_rot
    return base_pos + (body.chain[0][:, -1, None] @ base_rot.transpose(0, 2, 1))[:, 0]
