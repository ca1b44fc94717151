"""The one compiled call for a tick's steps 3-6, on a rigid trunk (kernels/tick.py, through
control/rigid_tick.py) and on a trunk with legs behind its root (kernels/segments.py,
through control/segment_tick.py), against its reference: the step-by-step path with every
kernel off (`HybridController.step_by_step` in numpy), compared on the spot on every tick
of real runs, from the same state: the feet, the poses, the angles, the integrals, the
trunk's segments and the legs laid on them, the joint targets and the force the engine is
given."""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

import numpy as np
import pytest

from seams import body_differences, state_differences
from skitter.config.load import load_run
from skitter.control.controller import HybridController
from skitter.control.legs import LegMode, LegState
from skitter.footholds import FAN_COS_SIN
from skitter.kernels import LEG_FLAGS, LEG_INTS, LEG_SCALARS, LEG_VECTORS
from skitter.kernels.constants import FLOATS, constant_views, constants_size
from skitter.simulation import Simulation

SECONDS = 3.0
TOLERANCE = 1e-9


def _state(c: HybridController) -> dict[str, Any]:
    """Everything steps 3-6 change, copied."""
    assert c.body is not None
    out: dict[str, Any] = {
        f"legs.{f.name}": np.copy(getattr(c.legs, f.name)) for f in fields(c.legs)
    }
    b = c.body
    out.update(
        {
            "target.position": b.target.position.copy(),
            "target.rotation": b.target.rotation.copy(),
            "target.line_weight": b.target.line_weight,
            "posture.position": b.posture.position.copy(),
            "posture.rotation": b.posture.rotation.copy(),
            "q": b.q.copy(),
            "q_before": b.q_before.copy(),
            "base_pos": b.base_pos.copy(),
            "base_rot": b.base_rot.copy(),
            "filter": c.smoothing.state.copy(),
            "joint_integral": c.joints.integral.integral.copy(),
            "force_integral": c.follow.pid.integral.copy(),
            "prev_kin_pos": c.follow.prev_kin_pos.copy(),
        }
    )
    inputs = c.backend.inputs()
    out["joint_targets"] = inputs.joint_targets.copy()
    out["wrenches"] = inputs.wrenches.copy()
    if c.segment_legs.active:  # the trunk's segments and the legs laid on them
        t = c.trunk
        out.update(
            {
                "trunk.pos": t.pos.copy(),
                "trunk.rot": t.rot.copy(),
                "trunk.q": t.q.copy(),
                "trunk.track": t.track.copy(),
                "relative": c.segment_legs.relative.copy(),
                "attach": c.chains.attach.copy(),
                "frame": c.chains.frame.copy(),
                "footholds": c.params.footholds.copy(),
            }
        )
    return out


def _restore(c: HybridController, saved: dict[str, Any], body: Any) -> None:
    for f in fields(c.legs):
        setattr(c.legs, f.name, np.copy(saved[f"legs.{f.name}"]))
    c.smoothing.state[:] = saved["filter"]
    c.joints.integral.integral[:] = saved["joint_integral"]
    c.follow.pid.integral[:] = saved["force_integral"]
    c.follow.prev_kin_pos = saved["prev_kin_pos"].copy()
    c.body = body
    if c.segment_legs.active:
        t = c.trunk
        t.pos[...], t.rot[...], t.q[...] = saved["trunk.pos"], saved["trunk.rot"], saved["trunk.q"]
        t.track = saved["trunk.track"].copy()
        c.segment_legs.relative[...] = saved["relative"]
        c.chains.attach[...], c.chains.frame[...] = saved["attach"], saved["frame"]
        c.params.footholds[...] = saved["footholds"]


def _numpy_steps(c: HybridController, state: Any, walking: bool) -> tuple[Any, Any]:
    """`step_by_step` with every kernel off: the reference."""
    chains, backend, trunk = c.chains, c.backend, c.trunk
    follow = trunk._follow if trunk.count else None  # (a trunk of the root alone has none)
    c.compiled, backend.compiled = False, False
    c.chains = replace(chains, compiled=False)
    if trunk.count:
        trunk._follow = None
    try:
        return c.step_by_step(c._placed(), state, walking, c.legs.planted)
    finally:
        c.compiled, backend.compiled, c.chains = True, True, chains
        if trunk.count:
            trunk._follow = follow


@pytest.mark.parametrize("scene", ["bridge", "thread", "grass", "wall"])
def test_rigid_tick_equals_the_numpy_steps_on_every_tick(scene: str) -> None:
    sim = Simulation(load_run(scene))
    c = sim.walkers[0].controller
    assert c.rigid is not None
    c.walked = None  # the gait's steps, then this call, on every tick (walk_tick's below)
    compiled_run = c.rigid.run
    compared: list[int] = []

    def both(body: Any, legs: Any, cycles: float, state: Any, tick: int, late: bool) -> Any:
        # (The angles two ticks back are in the slab this tick writes: rigid_tick.py.)
        before, kept = _state(c), replace(body, q_before=body.q_before.copy())
        planted_before = legs.planted
        # (Where no swing is `late`, the searches are skipped; the reference's search here
        # finds none to search.)
        reached, force, planted, anchors, surface = compiled_run(
            body, legs, cycles, state, tick, late
        )
        got = _state(c)
        got["reached"], got["force"] = reached, force
        got["planted"], got["anchors"], got["surface"] = planted, anchors, surface
        _restore(c, before, replace(kept))
        want_reached, want_force = _numpy_steps(c, state, True)
        want = _state(c)
        want["reached"], want["force"] = want_reached, want_force
        planted = c.legs.planted  # the record's, as `HybridController.tick` takes them
        assert np.array_equal(planted, planted_before)  # steps 3-6 plant and lift none
        want["planted"] = planted
        want["anchors"] = np.where(planted[:, None], c.legs.feet, np.nan)
        want["surface"] = np.where(planted, c.legs.surface, -1)
        bad = state_differences(c.backend, got, want, TOLERANCE)
        shown = " ".join(f"{k}: {got[k]} vs {want[k]}" for k in bad)
        assert not bad, f"{scene} tick {tick}: {shown}"
        compared.append(int((c.legs.mode == 2).sum()))
        # Go on from the compiled result, as a run would.
        _restore(c, got, body)
        c.backend.set_joint_targets(got["joint_targets"])
        c.backend.apply_root_force(force)
        return reached, force, planted, anchors, surface

    c.rigid.run = both  # type: ignore[method-assign]
    result = sim.execute(SECONDS)
    assert result.status == "ok"
    # Every tick compared, with legs in swing on most of them.
    assert len(compared) >= round(SECONDS * sim.scene.sim.control_hz) - 1
    assert sum(n > 0 for n in compared) > 0.5 * len(compared)


@pytest.mark.parametrize("scene", ["centipede_bridge", "centipede_curve"])
def test_segment_tick_equals_the_numpy_steps_on_every_tick(scene: str) -> None:
    """The centipede's tick: on the bridge's moving boards, and turning along a curve (its
    heading turned as walked)."""
    sim = Simulation(load_run(scene))
    c = sim.walkers[0].controller
    assert c.segmented is not None and c.rigid is None
    c.walked = None  # the gait's steps, then this call, on every tick (segment_walk's below)
    compiled_run = c.segmented.run
    compared: list[int] = []

    def both(
        body: Any, legs: Any, cycles: float, state: Any, tick: int, late: bool, turn: float
    ) -> Any:
        before, kept = _state(c), replace(body, q_before=body.q_before.copy())
        result = compiled_run(body, legs, cycles, state, tick, late, turn)
        got = _state(c)
        got["reached"], got["force"] = result[0], result[1]
        _restore(c, before, replace(kept))
        # The reference turns the heading by the yaw rate walked when walking, else not.
        walking = turn == float(c.walk.value[2]) * c.params.dt
        want_reached, want_force = _numpy_steps(c, state, walking)
        want = _state(c)
        want["reached"], want["force"] = want_reached, want_force
        bad = state_differences(c.backend, got, want, TOLERANCE)
        shown = " ".join(f"{k}: {got[k]} vs {want[k]}" for k in bad)
        assert not bad, f"{scene} tick {tick}: {shown}"
        assert np.array_equal(result[2], c.legs.planted)
        compared.append(int((c.legs.mode == 2).sum()))
        _restore(c, got, body)
        c.backend.set_joint_targets(got["joint_targets"])
        c.backend.apply_root_force(result[1])
        return result

    c.segmented.run = both  # type: ignore[method-assign]
    result = sim.execute(SECONDS)
    assert result.status in ("ok", "arrived")
    assert len(compared) >= round(SECONDS * sim.scene.sim.control_hz) - 1
    assert sum(n > 0 for n in compared) > 0.5 * len(compared)


def test_seam_check_takes_either_body_only_where_the_point_lies_on_both() -> None:
    """tests/seams.py: a point where two thread segments' capsules meet may be on either;
    one on a segment's middle may not be on its neighbour's."""
    sim = Simulation(load_run("thread"))
    b = sim.backend
    m, d = b.model, b.data
    first, second = (int(m.geom_bodyid[g]) for g in np.flatnonzero(m.geom_type == 3)[:2])
    g = int(np.flatnonzero(m.geom_bodyid == first)[0])
    axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
    up = np.cross(axis, [1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.cross(axis, [0, 1.0, 0])
    up /= np.linalg.norm(up)
    middle = d.geom_xpos[g] + m.geom_size[g, 0] * up  # on the first capsule's flank
    both = np.array([first]), np.array([second])
    assert len(body_differences(b, *both, middle[None])) == 1
    assert len(body_differences(b, both[0], both[0], middle[None])) == 0


def test_a_ticks_arrays_hold_their_values_through_the_next_tick() -> None:
    """The compiled tick writes its results into one of two slabs in turn (rigid_tick.py
    `TickOut`): what a tick handed out is still what it was after the next tick, and the
    next tick's angles start from it (`q_before`); the tick after that writes it again."""
    sim = Simulation(load_run("bridge"))
    c = sim.walkers[0].controller
    assert c.rigid is not None
    kept: list[tuple[Any, list[np.ndarray]]] = []
    checked = []

    def after_tick(sim: Simulation, state: Any, tick: Any, walking: bool) -> None:
        body = c._placed()
        if kept:
            last, copies = kept[-1]
            for got, want in zip(last, copies, strict=True):
                assert np.array_equal(np.asarray(got), want, equal_nan=True)
            assert np.array_equal(body.q_before, copies[8])  # kin_q: the IK's last angles
            assert not np.shares_memory(tick.kin_feet, last.kin_feet)
            checked.append(walking)
        if len(kept) >= 2:  # two ticks back: its slab is this tick's
            assert np.shares_memory(tick.kin_feet, kept[-2][0].kin_feet)
        kept.append((tick, [np.array(x, copy=True) for x in tick]))

    sim.hooks.after_tick.append(after_tick)
    assert sim.execute(3.0).status == "ok"
    assert sum(checked) > 40  # ticks while walking among them


def test_a_legs_fields_are_rows_of_its_stacks_and_assigning_one_writes_its_row() -> None:
    """The rigid tick's kernel reads the legs' state from its four stacks (control/legs.py):
    a field rebound would leave the kernel reading the old row, so assigning one writes it."""
    legs = LegState.standing(6)
    for names, stack in zip(
        (LEG_VECTORS, LEG_SCALARS, LEG_INTS, LEG_FLAGS),
        (legs.vectors, legs.scalars, legs.ints, legs.flags),
        strict=True,
    ):
        for row, name in enumerate(names):
            assert np.shares_memory(getattr(legs, name), stack[row]), name
    feet = np.arange(18.0).reshape(6, 3)
    legs.feet = feet
    legs.stride = np.full(6, 0.25)
    assert np.array_equal(legs.vectors[LEG_VECTORS.index("feet")], feet)
    assert np.array_equal(legs.scalars[LEG_SCALARS.index("stride")], np.full(6, 0.25))
    assert (legs.mode == LegMode.HANGING).all() and (legs.surface == -1).all()
    with pytest.raises(ValueError):
        legs.feet = np.zeros((5, 3))  # another leg count: refused, not rebound


@pytest.mark.parametrize("scene", ["bridge", "ant_bridge"])
def test_the_rigid_ticks_constants_are_the_controllers_own(scene: str) -> None:
    """The flat array of the rigid tick's constants (kernels/constants.py) holds exactly
    the controller's footholds, chains, gains and parts, and its numbers, in its order."""
    c = Simulation(load_run(scene)).walkers[0].controller
    assert c.rigid is not None
    L, J = c.chains.n_legs, c.chains.n_joints
    S, K = c.rigid.samples, len(FAN_COS_SIN)
    views = constant_views(c.rigid.constants, L, J, S, K)
    assert len(c.rigid.constants) == constants_size(L, J, S, K)
    numbers = dict(zip(FLOATS, views[0], strict=True))
    assert numbers["span"] == 1.0 - c.params.duty and numbers["dt"] == c.params.dt
    assert numbers["duty"] == c.clock.duty and numbers["max_stride"] == c.params.max_stride
    assert numbers["tolerance"] == c.params.ik_tolerance
    assert numbers["body_height"] == c.params.body_height
    axes, lengths, lo, hi = c.chains.kernel_tables
    want = (
        c.params.footholds, c.layout.forward_weights, c.chains.attach, c.chains.frame, axes,
        lengths, lo, hi, c.joints.i_ratio, c.follow.gains, c.follow.world_up,
        c.follow.weight_feedforward, c.clearance.centre, c.clearance.keep, c.clock.offsets,
        c.landing.side, c.landing.reach, FAN_COS_SIN,
    )  # fmt: skip
    for got, array in zip(views[1:], want, strict=True):
        assert got.shape == np.shape(array) and np.array_equal(got, array)


def _walk_state(c: HybridController) -> dict[str, Any]:
    """`_state` and what the gait's steps change: the clock, its arrays, the searches'
    rows, the engine's foot constraints."""
    out = _state(c)
    stepper = c.stepper
    out["cycles"], out["stalled"] = c.clock.cycles, stepper.stalled
    for name, array in zip(("phases", "landing", "lift"), stepper.clock_arrays, strict=True):
        out[name] = array.copy()
    assert c.walked is not None
    for k, array in enumerate(c.walked.searches.searched):
        out[f"searched{k}"] = array.copy()
    eqs, obj2id, eq_data, eq_active = c.backend.foot_tables()
    out["eq_obj2id"], out["eq_data"] = obj2id[eqs].copy(), eq_data[eqs].copy()
    out["eq_active"] = eq_active[eqs].copy()
    return out


def _walk_restore(c: HybridController, saved: dict[str, Any], body: Any) -> None:
    _restore(c, saved, body)
    stepper = c.stepper
    c.clock.cycles, stepper.stalled = saved["cycles"], saved["stalled"]
    for name, array in zip(("phases", "landing", "lift"), stepper.clock_arrays, strict=True):
        array[...] = saved[name]
    assert c.walked is not None
    for k, array in enumerate(c.walked.searches.searched):
        array[...] = saved[f"searched{k}"]
    eqs, obj2id, eq_data, eq_active = c.backend.foot_tables()
    obj2id[eqs], eq_data[eqs], eq_active[eqs] = (
        saved["eq_obj2id"], saved["eq_data"], saved["eq_active"],
    )  # fmt: skip


@pytest.mark.parametrize(
    ("scene", "through", "stopped"),
    [("bridge", 0.8, 5), ("thread", 0.8, 5), ("grass", 0.8, 5), ("centipede_bridge", 0.75, 5),
     ("centipede_curve", 0.75, 0)],
)  # fmt: skip
def test_walk_tick_equals_the_gait_steps_then_the_compiled_tick_on_every_tick(
    scene: str, through: float, stopped: int
) -> None:
    """A walking tick in one call against the steps it stands for, from the same state on
    every tick: on a rigid trunk kernels/tick.py `walk_tick` (through `RigidTick.walk`), on
    one with legs behind its root kernels/segments.py `segment_walk` (`SegmentTick.walk`,
    the legs behind steered first, and its touch-downs and lift-offs done in the call too
    where they need no numpy). The steps: the gait's (`Stepper.advance`: the clock,
    touch-downs, lift-offs), then the compiled tick's `run` (the late searches and steps
    3-6). The same kernels in the same order: equal to the bit, whether it stopped for a
    leg landing or lifting (at least `stopped` times), for a foothold lost, or ran through,
    as it does on at least the share `through` of the walk's ticks."""
    sim = Simulation(load_run(scene))
    c = sim.walkers[0].controller
    compiled = c.rigid or c.segmented
    assert compiled is not None and c.walked is compiled
    walk = compiled.walk
    stops = {"through": 0, "lands or lifts": 0, "lost": 0, "landed or lifted in the call": 0}
    stepper = c.stepper

    def reference(body: Any, legs: Any, state: Any, tick: int, *turn: float) -> Any:
        if compiled is c.segmented:
            c.segment_legs.steer(legs.direction, c.walk.own_direction)
        stepper.advance(legs, body.target, body.posture, tick)
        late = stepper.late_swings
        return compiled.run(body, legs, c.clock.cycles, state, tick, late, *turn)

    def both(body: Any, legs: Any, state: Any, tick: int, *turn: float) -> Any:
        before, kept = _walk_state(c), replace(body, q_before=body.q_before.copy())
        slab = compiled._turn
        result = walk(body, legs, state, tick, *turn)
        got = _walk_state(c)
        got["result"] = [np.copy(x) for x in result]
        said = compiled.said.copy()
        got_slab = compiled._turn
        _walk_restore(c, before, replace(kept))
        compiled._turn = slab
        want_result = reference(c._placed(), legs, state, tick, *turn)
        want = _walk_state(c)
        want["result"] = [np.copy(x) for x in want_result]
        for k, (a, b) in enumerate(zip(got.pop("result"), want.pop("result"), strict=True)):
            got[f"result{k}"], want[f"result{k}"] = a, b
        bad = state_differences(c.backend, got, want, 0.0)
        shown = " ".join(f"{k}: {got[k]} vs {want[k]}" for k in bad)
        assert not bad, f"{scene} tick {tick}: {shown}"
        falls = bool(said[0] or said[1])
        code = int(said[5]) if compiled is c.segmented else -1  # segment_walk's footfalls
        if falls and code:
            stops["lands or lifts"] += 1
            stops[f"footfalls {code}"] = stops.get(f"footfalls {code}", 0) + 1
        elif said[4]:
            stops["lost"] += 1
        else:
            stops["through"] += 1
            stops["landed or lifted in the call"] += falls
        # Go on from the compiled result, as a run would (the slab it wrote holds the
        # reference's now, equal to the bit).
        _walk_restore(c, got, body)
        compiled._turn = got_slab
        c.backend.set_joint_targets(got["joint_targets"])
        c.backend.apply_root_force(result[1])
        return result

    compiled.walk = both  # type: ignore[method-assign]
    result = sim.execute(SECONDS)
    assert result.status in ("ok", "arrived")
    walked = round((SECONDS - sim.walkers[0].walk_from) * sim.scene.sim.control_hz)
    ticks = stops["through"] + stops["lands or lifts"] + stops["lost"]
    assert ticks >= walked - 2, stops
    assert stops["through"] > through * ticks, stops
    assert stops["lands or lifts"] >= stopped, stops
    if compiled is c.segmented:  # most footfalls in the call
        assert stops["landed or lifted in the call"] >= 30, stops
        if stopped:  # and some stopped with feet left searching down (LEGS_LEFT)
            assert stops.get("footfalls 2", 0) >= 3, stops
