"""The compiled recording (kernels/record.py) against its numpy reference: each tick's row
(`Recorder.add` and the engine's poses) to the bit, and the creature's momentum against
the engine's own subtree velocities."""

from __future__ import annotations

import numpy as np
import pytest

from skitter import recorder
from skitter.config.load import load_run
from skitter.simulation import Simulation

SECONDS = 1.0


# Cloth (hammock), several creatures (colony), appendages (scorpion), a trunk of segments
# (centipede), moving scenery (grass blades), boards (bridge).
@pytest.mark.parametrize(
    "scene", ["bridge", "hammock", "colony", "scorpion_slope", "centipede_bridge", "grass"]
)
def test_compiled_rows_equal_numpy_rows_on_every_tick(
    scene: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A 1 s run recorded both ways, every array to the bit; the record grows three times
    on the way (a first chunk of 16 ticks), so the rows written after a growth are held."""
    monkeypatch.setattr(recorder, "_FIRST_CHUNK", 16)
    compiled = Simulation(load_run(scene)).execute(SECONDS).arrays
    monkeypatch.setattr(Simulation, "_record_tables", lambda self, w: None)
    reference = Simulation(load_run(scene)).execute(SECONDS).arrays
    assert compiled.keys() == reference.keys()
    assert len(compiled["t"]) == round(100 * SECONDS)
    for key, value in compiled.items():
        assert value.dtype == reference[key].dtype, key
        assert np.array_equal(value, reference[key], equal_nan=value.dtype.kind == "f"), key


@pytest.mark.parametrize("scene", ["bridge", "colony", "centipede_bridge"])
def test_compiled_momentum_equals_the_engines_subtree_momentum(scene: str) -> None:
    """Every creature's momentum after every control period, summed over its bodies from
    their velocities, equals the engine's (`mj_subtreeVel`) within 1e-12 of its size: the
    same sum in another order."""
    sim = Simulation(load_run(scene))
    worst: list[float] = []

    def both(sim: Simulation, *_: object) -> None:
        world = sim.backend
        for view in world.creatures:
            compiled = view.creature_momentum()
            world.compiled = False  # the engine's subtree velocities, computed afresh
            world.moved()
            engine = view.creature_momentum()
            world.compiled = True
            scale = max(float(np.abs(engine).max()), 1e-9)
            worst.append(float(np.abs(compiled - engine).max()) / scale)

    sim.hooks.after_physics.append(both)
    sim.execute(SECONDS)
    assert len(worst) == round(100 * SECONDS) * len(sim.backend.creatures)
    assert max(worst) < 1e-12
