"""Standing the creature at the start: on the support below its start position, every foot
on a foothold, its legs posed by IK, the engine's creature set to match."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from skitter.backend.interface import Backend
from skitter.config.scene import Control
from skitter.control.body import KinematicBody
from skitter.control.display import KinematicDisplay
from skitter.control.landing import Landing
from skitter.control.legs import LegState
from skitter.control.params import StepParams
from skitter.control.stepping import plant
from skitter.gait import GaitClock
from skitter.geometry import matrix_to_quat, normalize
from skitter.kinematics import LegChains
from skitter.posture import Posture, PostureFilter

__all__ = ["place"]


def _ground(backend: Backend, position: np.ndarray, up: np.ndarray) -> np.ndarray:
    """The support point along -`up` from `position`; a 2-D position (x, y) is searched
    from high above."""
    if len(position) == 2:
        origin, reach = np.array([position[0], position[1], 0.0]) + up * 50.0, 100.0
    else:
        origin, reach = np.asarray(position, float), 1.0
    hit = backend.cast_rays(origin[None], -up[None], reach)
    if np.isfinite(hit.distance[0]):
        return hit.point[0]
    # Thin supports (blades, threads) slip between rays: take the nearest one.
    near, point, _ = backend.nearest_support_points(origin[None], 0.2)
    if not near[0]:
        raise ValueError("nothing to stand on along -up from the start position")
    return point[0]


def place(
    backend: Backend,
    chains: LegChains,
    control: Control,
    params: StepParams,
    legs: LegState,
    landing: Landing,
    stand: Callable[[np.ndarray, np.ndarray, np.ndarray], Posture],
    smoothing: PostureFilter,
    clock: GaitClock,
    display: KinematicDisplay,
    position: np.ndarray,
    direction: np.ndarray,
    up: np.ndarray,
) -> KinematicBody:
    """Stand the creature on the support found along -`up` from `position`, facing
    `direction`, every leg PLANTED; returns the kinematic body, ready for the first tick.
    Raises ValueError when there is nothing to stand on."""
    up = normalize(np.asarray(up, float))
    direction = np.asarray(direction, float)
    forward = np.zeros(3)
    forward[: len(direction)] = direction
    forward = normalize(forward - forward.dot(up) * up)
    ground = _ground(backend, position, up)
    guess = Posture(ground + up * params.body_height, forward, up)
    nominal = guess.position + params.footholds @ guess.rotation.T
    every = np.arange(chains.n_legs)
    holds = landing.search(legs, every, nominal, guess)
    if not holds.found.all():
        missing = [chains.names[i] for i in np.nonzero(~holds.found)[0]]
        raise ValueError(f"legs {', '.join(missing)} find nothing to stand on at the start")
    legs.feet = holds.point
    plant(backend, legs, every, holds.body, holds.point)  # attached below, once posed
    posture = smoothing.reset(stand(legs.feet, forward, up))  # the posture rule's pose
    R = posture.rotation
    base_pos, base_rot = chains.bases(posture.position, R)
    ik = chains.solve(
        base_pos,
        base_rot,
        legs.feet,
        chains.rest,
        max_iterations=100,
        tolerance=params.ik_tolerance,
    )
    body = KinematicBody(
        posture=posture,
        target=posture,
        q=ik.angles,
        q_before=ik.angles,
        chain=chains.local_chain(ik.angles),
        base_pos=base_pos,
        base_rot=base_rot,
        start_up=up,
    )
    clock.cycles = -1e-9  # legs whose phase starts at the duty factor lift at once
    backend.set_creature_pose(posture.position, matrix_to_quat(R), body.q, display.appendages.q)
    display.stale = True
    display.pose(body)
    if control.foot_constraints:
        backend.attach_feet(every, legs.anchor_body, legs.anchor_local)
    return body
