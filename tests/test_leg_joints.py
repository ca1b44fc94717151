"""Legs of different joint counts: a spider whose front legs have three joints, not four."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from skitter.backend.interface import DynamicState
from skitter.config.dump import dump_toml
from skitter.config.load import load_run
from skitter.metrics import compute_metrics, foot_slip
from skitter.simulation import Simulation


def _three_jointed_front(tmp_path: Path) -> Path:
    """The packaged spider with its front pair's last two segments merged into one."""
    spider = load_run("flat").creature
    front = spider.legs[0]
    merged = front.segment_lengths[2] + front.segment_lengths[3]
    legs = (
        replace(
            front,
            segment_lengths=(*front.segment_lengths[:2], merged),
            segment_radii=front.segment_radii[:3],
            segment_masses=(*front.segment_masses[:2], sum(front.segment_masses[2:])),
            joint_axes=front.joint_axes[:3],
            joint_limits_deg=front.joint_limits_deg[:3],
            rest_angles_deg=(front.rest_angles_deg[0], front.rest_angles_deg[1], 90.0),
        ),
        *spider.legs[1:],
    )
    path = tmp_path / "spider3.toml"
    path.write_text(dump_toml(replace(spider, name="spider3", legs=legs)))
    return path


def test_legs_of_three_and_four_joints_walk_together(tmp_path: Path) -> None:
    """Its engine model has 3 joints in L1 and R1 and 4 elsewhere; it walks flat for 3 s
    with status ok, median slip under 2 mm, the kinematic feet on their targets (planted
    kinematic feet within 1 mm of their anchors, median), and the front legs' engine joints
    follow their kinematic angles."""
    sim = Simulation(load_run("flat", str(_three_jointed_front(tmp_path))))
    m = sim.backend.model
    for name, count in (("L1", 3), ("R1", 3), ("L2", 4), ("R4", 4)):
        assert m.joint(f"{name}_j{count - 1}").id >= 0
        assert not any(m.joint(j).name == f"{name}_j{count}" for j in range(m.njnt))
    result = sim.execute(3.0)
    a = result.arrays
    assert result.status == "ok", result.reason
    assert compute_metrics(a, result.info)["distance_m"] > 0.25  # the spider: 0.30 m
    assert float(np.median(foot_slip(a))) < 0.002
    planted = a["foot_attached"]
    gap = np.linalg.norm(a["kin_foot_pos"][planted] - a["anchor_pos"][planted], axis=-1)
    assert float(np.median(gap)) < 0.001
    # The record's joint angles: NaN in the padding slot, angles elsewhere.
    assert np.isnan(a["kin_q"][:, [0, 4], 3]).all() and np.isnan(a["q"][:, [0, 4], 3]).all()
    assert np.isfinite(a["kin_q"][:, [0, 4], :3]).all() and np.isfinite(a["q"][:, 1:4]).all()
    state = sim.backend.read_state()
    q = sim.controller.body.q if sim.controller.body is not None else None
    assert q is not None
    assert state.joint_q.shape == q.shape == (8, 4)
    assert np.all(state.joint_q[[0, 4], 3] == 0.0)  # the padding slot of L1 and R1
    assert float(np.abs(state.joint_q[[0, 4], :3] - q[[0, 4], :3]).max()) < np.radians(15.0)


def _same_state(a: DynamicState, b: DynamicState) -> None:
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(np.asarray(x), np.asarray(y))
    assert np.array_equal(a.root_angvel, b.root_angvel)  # made when read, from those


def test_compiled_state_read_equals_its_reference(tmp_path: Path) -> None:
    """kernels/state.py reads every array of the state as `read_state_reference` does, to
    the bit, and so does the control loop's `tick_state`: on legs of three and four joints
    (the padding slots read 0), and on the bridge's planks and a colony's three creatures,
    after a second of walking."""
    spider3 = str(_three_jointed_front(tmp_path))
    for scene, creature in (("flat", spider3), ("bridge", None), ("colony", None)):
        sim = Simulation(load_run(scene, creature))
        sim.execute(1.0)
        for w in sim.walkers:
            _same_state(w.backend.read_state(), w.backend.read_state_reference())
            # The control loop's: one of two slabs in turn, so a state holds through the
            # next read, and the one after writes its arrays again.
            first = w.backend.tick_state()
            _same_state(first, w.backend.read_state_reference())
            kept = [np.array(x, copy=True) for x in first]
            w.backend.step(1)
            second = w.backend.tick_state()
            _same_state(second, w.backend.read_state_reference())
            _same_state(first, DynamicState(*kept))
            assert not np.shares_memory(first.root_pos, second.root_pos)
            assert np.shares_memory(w.backend.tick_state().root_pos, first.root_pos)
        supports = sim.backend.read_state().support_pos
        assert len(supports) == len(sim.backend.support_names)
        assert len(supports) >= (0 if scene == "flat" else 5)  # the bridge's planks
