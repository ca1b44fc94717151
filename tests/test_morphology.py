"""The resolved creature (morphology.py): the file's numbers at its scale, as a tree."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from skitter.backend import make_backend
from skitter.config.load import load_creature, load_scene
from skitter.kinematics import LegChains
from skitter.morphology import resolve

CASES = [(1.0, 1.0), (0.5, 1.0), (2.0, 1.5), (0.07, 3.0)]


def _creature(scale: float, mass_scale: float):
    return load_creature("spider", {"scale": scale, "mass_scale": mass_scale})[0]


@pytest.mark.parametrize(("scale", "mass_scale"), CASES)
def test_lengths_and_masses_follow_the_scale(scale: float, mass_scale: float) -> None:
    c = _creature(scale, mass_scale)
    m = resolve(c)
    mass_k = mass_scale * scale**3
    P = len(c.legs)
    assert [leg.name for leg in m.legs] == [f"{s}{p.name}" for s in "LR" for p in c.legs]
    for i, leg in enumerate(m.legs):
        pair = c.legs[i % P]
        assert leg.pair == i % P and leg.side == (1.0 if i < P else -1.0)
        np.testing.assert_allclose(leg.lengths, np.array(pair.segment_lengths) * scale, 0, 1e-12)
        np.testing.assert_allclose(leg.radii, np.array(pair.segment_radii) * scale, 0, 1e-12)
        np.testing.assert_allclose(leg.masses, np.array(pair.segment_masses) * mass_k, 1e-12)
        mirror = np.array([1.0, leg.side, 1.0])
        np.testing.assert_allclose(leg.attach, np.array(pair.attach) * scale * mirror, 0, 1e-12)
        assert leg.rest_yaw == pytest.approx(leg.side * math.radians(pair.rest_yaw_deg), abs=1e-15)
    file_mass = sum(p.mass for p in c.body) + sum(sum(p.segment_masses) for p in c.legs) * 2
    assert m.total_mass == pytest.approx(file_mass * mass_k, rel=1e-12)
    assert m.foot_radius == pytest.approx(c.foot_radius * scale, rel=1e-12)
    assert m.posture.body_height == pytest.approx(c.posture.body_height * scale, rel=1e-12)
    assert m.gait.stride_length == pytest.approx(c.gait.stride_length * scale, rel=1e-12)
    assert m.gait.period == pytest.approx(c.gait.period * math.sqrt(scale), rel=1e-12)
    assert m.joints.kp == pytest.approx([k * mass_k * scale for k in c.joint_pid.kp], rel=1e-12)
    kd = [k * mass_k * scale**1.5 for k in c.joint_pid.kd]
    assert m.joints.kd == pytest.approx(kd, rel=1e-12)
    assert m.body_length == pytest.approx(0.159 * scale, rel=1e-9)
    assert m.rate_factor == max(1, round(1 / math.sqrt(scale)))
    assert (m.scale, m.mass_scale) == (scale, mass_scale)


def test_the_tree_has_one_root_segment_holding_every_leg_and_part() -> None:
    c = _creature(1.0, 1.0)
    m = resolve(c)
    (root,) = m.segments
    assert root.parent == -1 and root.joint is None
    assert root.legs == tuple(range(2 * len(c.legs)))
    assert all(leg.segment == 0 for leg in m.legs)
    assert [p.name for p in root.parts] == [p.name for p in c.body]


def test_at_scale_one_every_number_is_the_files() -> None:
    c = _creature(1.0, 1.0)
    m = resolve(c)
    for part, written in zip(m.segments[0].parts, c.body, strict=True):
        assert (part.size, part.pos, part.mass, part.rgba) == (
            written.size,
            written.pos,
            written.mass,
            written.rgba,
        )
    for leg, written in zip(m.legs, c.legs, strict=False):  # the left legs
        assert leg.lengths.tolist() == list(written.segment_lengths)
        assert leg.masses.tolist() == list(written.segment_masses)
        assert leg.attach.tolist() == list(written.attach)
    assert m.joints.kp == c.joint_pid.kp and m.joints.kd == c.joint_pid.kd
    assert m.joints.integral_limit == c.joint_pid.integral_limit
    assert m.body_pid.for_mass(1.0) == (c.body_pid.kp, c.body_pid.ki, c.body_pid.kd)
    assert m.body_pid.integral_limit == c.body_pid.integral_limit
    assert m.grip.for_tipping(1.0) == (c.grip.kp, c.grip.kd)
    g = c.gait
    assert (m.gait.period, m.gait.step_height, m.gait.search_seconds) == (
        g.period,
        g.step_height,
        g.search_seconds,
    )
    assert m.gait.phase_offsets == tuple(g.phase_offsets[leg.name] for leg in m.legs)
    assert m.posture.ema_per_tick == c.posture.ema_factor
    assert m.foot_radius == c.foot_radius


def test_right_legs_mirror_the_left() -> None:
    m = resolve(_creature(0.5, 1.0))
    P = len(m.legs) // 2
    for left, right in zip(m.legs[:P], m.legs[P:], strict=True):
        assert right.name == "R" + left.name[1:]
        assert right.rest_yaw == -left.rest_yaw
        assert right.attach.tolist() == (left.attach * [1, -1, 1]).tolist()
        assert right.axes.tolist() == (left.axes * [-1, 1, -1]).tolist()
        assert right.lengths is left.lengths


def test_leg_chains_are_the_legs_as_arrays_padded_to_the_most_joints() -> None:
    m = resolve(_creature(0.5, 1.0))
    chains = LegChains.of(m)
    assert chains.names == tuple(leg.name for leg in m.legs)
    assert np.array_equal(chains.lengths, np.stack([leg.lengths for leg in m.legs]))
    assert np.array_equal(chains.attach, np.stack([leg.attach for leg in m.legs]))
    # A leg of one joint fewer is padded at its tip with a fixed, zero-length link.
    short = replace(
        m.legs[0],
        lengths=m.legs[0].lengths[:-1],
        axes=m.legs[0].axes[:-1],
        limits=m.legs[0].limits[:-1],
        rest=m.legs[0].rest[:-1],
    )
    padded = LegChains.of(replace(m, legs=(short, *m.legs[1:])))
    J = m.legs[1].n_joints
    assert padded.lengths.shape == (len(m.legs), J)
    assert padded.lengths[0, -1] == 0.0 and (padded.limits[0, -1] == 0.0).all()
    assert np.array_equal(padded.lengths[0, :-1], short.lengths)


@pytest.mark.parametrize(("scale", "mass_scale"), [(1.0, 1.0), (2.0, 1.5), (0.5, 1.0)])
def test_the_engine_model_weighs_what_the_morphology_does(scale: float, mass_scale: float) -> None:
    m = resolve(_creature(scale, mass_scale))
    scene, _ = load_scene("flat")
    backend = make_backend("mujoco", scene, m, LegChains.of(m))
    try:
        assert backend.creature_mass == pytest.approx(m.total_mass, rel=1e-9)
    finally:
        backend.close()
