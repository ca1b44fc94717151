"""A rigid trunk's parts kept off the support under them (control/clearance.py, rigid).

On the board bridge a board rising under the scorpion's long mesosoma took it 1.2-1.4 cm
inside (status penetrated) in two of seven starts moved by nanometres; the kinematic
body now rises over it. On flat ground nothing lifts any creature."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from skitter.config.load import load_run
from skitter.simulation import Simulation

CREATURES = [("flat", None), ("flat", "scorpion"), ("flat", "crab"), ("flat", "ant")]


@pytest.mark.parametrize(("scene", "creature"), CREATURES)
def test_standing_on_flat_ground_no_part_is_near_the_floor(scene: str, creature: str) -> None:
    """Standing on flat ground, every part of a rigid trunk clears its keep by at least
    5 mm, so the clearance never lifts it there."""
    sim = Simulation(load_run(scene, creature))
    sim.execute(0.5)
    c = sim.walkers[0].controller
    p = c.posture
    assert p is not None and not c.segment_legs.active
    floor, _ = c.clearance.floors(c.backend, p.position[None], p.rotation[None])
    spare = float((p.position - floor[0]) @ p.up)  # how far it could sink before lifting
    assert spare >= 0.005, spare


def test_the_scorpion_keeps_off_the_boards_from_a_start_that_sank_it() -> None:
    """From the start moved 1 nm back, where its mesosoma sank 1.24 cm into a board at
    7.2 s before, it crosses ok; its kinematic body was lifted over the boards (by up to
    a centimetre or more), and its dynamic one kept within the contact's allowance."""
    run = load_run("bridge", "scorpion")
    start = run.scene.start
    moved = (start.position[0] - 1e-9, *start.position[1:])
    run = replace(run, scene=replace(run.scene, start=replace(start, position=moved)))
    sim = Simulation(run)
    c = sim.walkers[0].controller
    lifts: list[float] = []
    raise_by = c.smoothing.raise_by

    def lifting(height: float):  # type: ignore[no-untyped-def]
        lifts.append(height)
        return raise_by(height)

    c.rigid = c.walked = None  # step by step, to see each lift (the compiled call is held to it)
    c.smoothing.raise_by = lifting  # type: ignore[method-assign]
    result = sim.execute(9.0)
    assert result.status == "ok", result.reason
    assert len(lifts) > 5 and max(lifts) > 0.005, lifts
    a = result.arrays
    distance = float(np.dot(a["body_pos"][-1] - a["body_pos"][0], a["walk_dir"]))
    assert distance > 1.2
