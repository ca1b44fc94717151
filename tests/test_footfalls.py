"""The compiled footfalls (kernels/footfalls.py, through control/stepping.py `_Footfalls`)
against their reference, the numpy steps (`Stepper._swings_end`, `Stepper.lift` without
them), compared on the spot at every touch-down and lift-off of real runs, from the same
state: every leg array, and the engine's foot constraints."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np
import pytest

from seams import state_differences
from skitter.config.load import load_run
from skitter.simulation import Simulation

SECONDS = 4.0
TOLERANCE = 0.0  # to the bit: the kernels take numpy's BLAS products as it does


def _snapshot(legs: Any, backend: Any) -> dict[str, np.ndarray]:
    """Every leg array and the engine's foot constraints, copied."""
    out = {f"legs.{f.name}": np.copy(getattr(legs, f.name)) for f in fields(legs)}
    eqs, obj2id, eq_data, eq_active = backend.foot_tables()
    out["eq_obj2id"], out["eq_data"] = obj2id[eqs].copy(), eq_data[eqs].copy()
    out["eq_active"] = eq_active[eqs].copy()
    return out


def _restore(legs: Any, backend: Any, saved: dict[str, np.ndarray]) -> None:
    for f in fields(legs):  # in place: the arrays may be views the kernels write
        value = getattr(legs, f.name)
        if isinstance(value, np.ndarray):
            value[...] = saved[f"legs.{f.name}"]
        else:
            setattr(legs, f.name, saved[f"legs.{f.name}"].item())
    eqs, obj2id, eq_data, eq_active = backend.foot_tables()
    obj2id[eqs], eq_data[eqs], eq_active[eqs] = (
        saved["eq_obj2id"], saved["eq_data"], saved["eq_active"],
    )  # fmt: skip


@pytest.mark.parametrize("scene", ["bridge", "thread", "grass", "ant_bridge", "centipede_bridge"])
def test_compiled_footfalls_equal_the_numpy_steps(scene: str) -> None:
    sim = Simulation(load_run(scene))
    c = sim.walkers[0].controller
    c.walked = None  # each footfall through Stepper (segment_walk's: test_rigid_tick.py)
    stepper, backend = c.stepper, c.backend
    falls = stepper.footfalls
    assert falls is not None
    done = {"touch_down": 0, "lift": 0, "numpy": 0}

    def compare(name: str, compiled: Any, reference: Any) -> tuple[bool, Any, Any]:
        """Run `compiled`; where it did something, `reference` from the same state, the
        two compared; go on from the compiled result. (done, its result, numpy's)"""
        legs = c.legs
        before = _snapshot(legs, backend)
        result = compiled()
        got = _snapshot(legs, backend)
        if result is None or result is False:  # it did nothing: numpy's steps run
            assert not state_differences(backend, got, before, TOLERANCE)
            done["numpy"] += 1
            return False, result, None
        _restore(legs, backend, before)
        stepper.footfalls = None
        try:
            want_result = reference()
        finally:
            stepper.footfalls = falls
        want = _snapshot(legs, backend)
        bad = state_differences(backend, got, want, TOLERANCE)
        assert not bad, f"{scene} {name} at {backend.time:.3f} s: {bad}"
        _restore(legs, backend, got)
        done[name] += 1
        return True, result, want_result

    swings_end_compiled, swings_end = stepper._swings_end_compiled, stepper._swings_end

    def compared_touch_down(legs: Any, landing: np.ndarray, target: Any, slack: float) -> Any:
        did, left, want_left = compare(
            "touch_down",
            lambda: swings_end_compiled(legs, landing, target, slack),
            lambda: swings_end(legs, np.flatnonzero(landing), target, 0, slack),
        )
        if did:
            assert np.array_equal(left, want_left)  # the same legs left to search down
        return left

    lift, numpy_lift = falls.lift, stepper.lift

    def compared_lift(legs: Any, lifting: np.ndarray, target: Any, cycles: float) -> bool:
        did, _result, _ = compare(
            "lift",
            lambda: lift(legs, lifting, target, cycles),
            lambda: numpy_lift(legs, np.flatnonzero(lifting), target),
        )
        return did

    stepper._swings_end_compiled = compared_touch_down  # type: ignore[method-assign]
    falls.lift = compared_lift  # type: ignore[method-assign]
    result = sim.execute(SECONDS)
    assert result.status == "ok"
    assert done["touch_down"] >= 5 and done["lift"] >= 5, done
