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


def test_each_recorded_field_is_a_view_of_its_columns_in_its_dtypes_stack() -> None:
    """The record is one array a dtype (recorder.py `_stacked`), each tick's row one line:
    every field's rows are a view of its own columns there, so what the compiled call
    writes into the stacks is what the fields hold; every column is one field's."""
    rec = recorder.Recorder(
        ticks=50, legs=3, supports=2, joints=4, appendage_joints=2, segments=3, parts=5,
        scenery=1, cloth_nodes=4,
    )  # fmt: skip
    owners = [np.zeros(stack.shape[1], dtype=int) for stack in rec._stacks]
    for name, view in rec._rows.items():
        kind, first, width = rec._places[name]
        shape, dtype = rec._fields[name]
        stack = rec._stacks[kind]
        assert view.shape == (rec.capacity, *shape) and view.dtype == np.dtype(dtype), name
        assert width == int(np.prod(shape, dtype=int)), name
        owners[kind][first : first + width] += 1
        if width:
            view[7] = 1
            assert (stack[7, first : first + width] == 1).all(), name
            stack[7, first : first + width] = 0
    assert all((owned == 1).all() for owned in owners)
    assert not any(stack.any() for stack in rec._stacks)
