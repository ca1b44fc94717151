"""Forward and CCD inverse kinematics, and the match between numpy FK and the engine model."""

from __future__ import annotations

import numpy as np
import pytest

from skitter.config.load import load_run
from skitter.kinematics import LegChains


@pytest.fixture(scope="module")
def chains() -> LegChains:
    return LegChains.from_config(load_run("bridge").creature)


def _random_angles(chains: LegChains, rng: np.random.Generator) -> np.ndarray:
    lo, hi = chains.limits[..., 0], chains.limits[..., 1]
    return lo + (hi - lo) * rng.uniform(0.05, 0.95, size=lo.shape)


def _base(chains: LegChains) -> tuple[np.ndarray, np.ndarray]:
    R = np.eye(3)
    return chains.bases(np.array([0.1, -0.2, 0.5]), R)


def test_ik_reaches_reachable_targets_within_1mm(chains: LegChains) -> None:
    """Targets made by FK of random in-limit angles are reached within 1 mm, within limits."""
    rng = np.random.default_rng(7)
    base_pos, base_rot = _base(chains)
    reached = []
    for _ in range(40):
        q_true = _random_angles(chains, rng)
        targets = chains.forward(base_pos, base_rot, q_true)[0][:, -1]
        result = chains.solve(base_pos, base_rot, targets, chains.rest, max_iterations=300)
        feet = chains.forward(base_pos, base_rot, result.angles)[0][:, -1]
        err = np.linalg.norm(feet - targets, axis=-1)
        assert np.allclose(err, result.error, atol=1e-9)
        assert (result.angles >= chains.limits[..., 0] - 1e-12).all()
        assert (result.angles <= chains.limits[..., 1] + 1e-12).all()
        reached.append(err < 1e-3)
    # CCD is local: a few redundant-chain configurations may stall; nearly all must converge.
    assert np.mean(reached) > 0.97


def test_ik_flags_unreachable_targets(chains: LegChains) -> None:
    base_pos, base_rot = _base(chains)
    far = base_pos + base_rot[:, :, 0] * (chains.lengths.sum(axis=1, keepdims=True) * 1.5)
    result = chains.solve(base_pos, base_rot, far, chains.rest, max_iterations=100)
    assert not result.reached.any()
    assert (result.error > 0.05).all()
    near = chains.forward(base_pos, base_rot, chains.rest)[0][:, -1]
    assert chains.solve(base_pos, base_rot, near, chains.rest).reached.all()


def test_warm_started_ik_tracks_a_moving_target(chains: LegChains) -> None:
    """With the controller's budget of two sweeps per tick from the extrapolated angles, feet
    moving 2 mm per tick track their targets: median error under 0.1 mm, never over 1 mm.

    The targets circle 2 cm around the rest feet, all reachable (checked by a full solve);
    CCD can crawl near some configurations, so the leftover is carried to the next tick.
    """
    errors = []
    base_pos, base_rot = _base(chains)
    start = chains.forward(base_pos, base_rot, chains.rest)[0][:, -1]
    q = q_before = chains.rest.copy()
    for i in range(63):
        angle = 0.1 * i
        target = start + 0.02 * np.array([np.cos(angle) - 1.0, np.sin(angle), 0.3 * np.sin(angle)])
        full = chains.solve(base_pos, base_rot, target, chains.rest, max_iterations=300)
        assert full.error.max() < 2e-4
        local = ((target - base_pos)[:, None] @ base_rot)[:, 0]
        q_new, _, err, _ = chains.track(local, q, q_before, 2, 2e-4)
        q_before, q = q, q_new
        errors.append(err)
    assert np.median(errors) < 1e-4
    assert np.max(errors) < 1e-3


def test_local_chain_matches_forward(chains: LegChains) -> None:
    rng = np.random.default_rng(3)
    q = _random_angles(chains, rng)
    points, axes = chains.local_chain(q)
    eye = np.broadcast_to(np.eye(3), (chains.n_legs, 3, 3))
    ref, _ = chains.forward(np.zeros((chains.n_legs, 3)), eye, q)
    assert np.allclose(points, ref, atol=1e-12)
    assert np.allclose(np.linalg.norm(axes, axis=-1), 1.0)


def test_engine_model_matches_numpy_kinematics() -> None:
    """The compiled MuJoCo creature puts its feet where LegChains.forward says (within 1 µm)."""
    from skitter.backend import make_backend
    from skitter.geometry import axis_angle_matrices, matrix_to_quat

    run = load_run("bridge")
    chains = LegChains.from_config(run.creature)
    backend = make_backend("mujoco", run.scene, run.creature, chains)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = _random_angles(chains, rng)
        R = axis_angle_matrices(
            np.array([0.3, -0.2, 0.93]) / np.linalg.norm([0.3, -0.2, 0.93]),
            np.array(rng.uniform(-1, 1)),
        )
        pos = np.array([0.3, 0.1, 1.2])
        backend.set_creature_pose(pos, matrix_to_quat(R), q)
        base_pos, base_rot = chains.bases(pos, R)
        feet = chains.forward(base_pos, base_rot, q)[0][:, -1]
        assert np.allclose(backend.read_state().foot_pos, feet, atol=1e-6)


def test_legs_are_mirrored(chains: LegChains) -> None:
    n = chains.n_legs // 2
    feet = chains.rest_feet()
    assert np.allclose(feet[:n] * [1, -1, 1], feet[n:], atol=1e-12)
    assert chains.names[:n] == tuple(f"L{i}" for i in range(1, n + 1))
