"""The simulation's lifecycle hooks: when they run, and that the engine inputs they can
take replay the walk exactly (the bench's replay baseline)."""

from __future__ import annotations

import numpy as np

from skitter.backend import DynamicState, EngineInputs
from skitter.config.load import load_run
from skitter.controller import Tick
from skitter.simulation import Simulation

SECONDS = 0.3


def test_hooks_run_in_order_around_every_tick_and_its_physics() -> None:
    sim = Simulation(load_run("flat"))
    events: list[str] = []

    def before_tick(s: Simulation) -> None:
        events.append("before_tick")

    def after_tick(s: Simulation, state: DynamicState, tick: Tick, walking: bool) -> None:
        assert state.time == s.backend.time  # no physics yet
        events.append("after_tick")

    def before_physics(s: Simulation, tick: Tick) -> None:
        events.append("before_physics")

    def after_physics(s: Simulation, tick: Tick, status: str, reason: str) -> None:
        assert status == "ok" and reason == ""
        events.append("after_physics")

    sim.hooks.before_tick.append(before_tick)
    sim.hooks.after_tick.append(after_tick)
    sim.hooks.before_physics.append(before_physics)
    sim.hooks.after_physics.append(after_physics)
    result = sim.execute(SECONDS)
    ticks = len(result.arrays["t"])
    assert ticks == round(SECONDS * sim.control_hz)
    assert events == ["before_tick", "after_tick", "before_physics", "after_physics"] * ticks
    # The run's own recorder hooked in for the run only.
    assert sim.hooks.after_tick == [after_tick]


def test_inputs_taken_by_a_hook_replay_the_walk_exactly() -> None:
    run = load_run("flat")
    walked = Simulation(run)
    taken: list[EngineInputs] = []

    def take(s: Simulation, tick: Tick) -> None:
        taken.append(s.backend.inputs())

    walked.hooks.before_physics.append(take)
    walked.execute(SECONDS)
    assert len(taken) == round(SECONDS * walked.control_hz)
    assert any(i.feet_attached.any() for i in taken)
    replay = Simulation(run)
    for inputs in taken:
        replay.backend.load_inputs(inputs)
        replay.backend.step(replay.substeps)
    assert np.allclose(replay.backend.root_position(), walked.backend.root_position(), atol=1e-9)
    assert np.allclose(replay.backend.read_state().foot_pos, walked.backend.read_state().foot_pos)
