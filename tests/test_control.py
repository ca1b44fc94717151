"""The controller's start: place() stands every leg on a foothold, ready for the first tick."""

from __future__ import annotations

import numpy as np
import pytest

from skitter.config.load import load_run
from skitter.control.controller import HybridController
from skitter.control.legs import LegMode
from skitter.simulation import Simulation


@pytest.mark.parametrize("scene", ["flat", "bridge"])
def test_place_plants_every_leg_where_its_kinematic_foot_reaches(scene: str) -> None:
    """After place(), every leg is PLANTED; its anchor, carried in the support's frame, lies
    on the foot (1e-9 m), and the kinematic foot posed by IK reaches it within 1 mm."""
    sim = Simulation(load_run(scene))
    c = sim.controller
    assert c.body is not None
    assert (c.legs.mode == LegMode.PLANTED).all()
    anchors = sim.backend.to_world(c.legs.anchor_body, c.legs.anchor_local)
    assert np.abs(anchors - c.legs.feet).max() < 1e-9
    body = c.body
    reached = body.base_pos + (body.chain[0][:, -1, None] @ body.base_rot.transpose(0, 2, 1))[:, 0]
    assert np.linalg.norm(reached - c.legs.feet, axis=1).max() < 1e-3


def test_a_tick_before_place_is_refused() -> None:
    sim = Simulation(load_run("flat"))
    run = sim.run
    fresh = HybridController(
        sim.morphology,
        sim.chains,
        sim.backend,
        run.scene.control,
        sim.control_dt,
        sim.world_up,
        9.81,
        run.scene.command,
    )
    with pytest.raises(RuntimeError, match=r"place\(\)"):
        fresh.tick(sim.backend.read_state(), walking=True)
