"""What ends a run (watch.py): the compiled checks equal their numpy reference, and each
verdict is the one its situation calls for."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skitter.config.load import load_run
from skitter.footholds import first_entry
from skitter.kernels import kernel
from skitter.kernels.status import CROSSED, DROPPED, LEFT, OK, ROLLED
from skitter.simulation import Simulation
from skitter.watch import RunWatch, check_reference


def _random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.mark.parametrize("scene", ["bridge", "thread", "colony"])
def test_compiled_checks_equal_numpy_on_states_around_a_run(scene: str) -> None:
    """On the roots a walk went through, and on roots thrown about them (through the
    supports, far off, upside down), the kernel gives the reference's codes, figures and
    crossing points: the reference's paths cast by the engine's own rays."""
    sim = Simulation(load_run(scene, overrides={"sim.settle_seconds": 0.2}))
    rng = np.random.default_rng(7)
    n = len(sim.walkers)
    seen = {OK: 0, LEFT: 0, CROSSED: 0, DROPPED: 0, ROLLED: 0}
    for _ in range(40):
        sim.control_tick()
        sim.physics_steps(sim.walkers[0].tick)
        kin_roots = np.array([w.tick.kin_root_pos for w in sim.walkers])
        kin_ups = np.array([w.tick.kin_root_rot[:, 2] for w in sim.walkers])
        now = sim.backend.root_poses()
        for trial in range(6):
            poses = now.copy()
            last = now[:, :3] + rng.normal(scale=0.003, size=(n, 3))
            if trial:  # thrown about: some far, some dropped, some turned over
                poses[:, :3] += rng.normal(
                    scale=(0.02, 0.05, 0.3, 4.0, 12.0)[trial - 1], size=(n, 3)
                )
                poses[:, 3:] = _random_quats(rng, n) if trial % 2 else poses[:, 3:]
            has_last = rng.random(n) < 0.8
            lengths = np.array([w.body_length for w in sim.walkers])
            got_last, got_has = last.copy(), has_last.copy()
            code, value, point = kernel("status", "check")(
                poses, got_last, got_has, kin_roots, kin_ups, lengths, sim.watch.extent,
                sim.backend.ray_tables(), True,
            )  # fmt: skip
            sim.backend.compiled = False  # the engine's rays for the reference's paths
            crossed = np.zeros(n, dtype=bool)
            where = np.zeros((n, 3))
            rows = np.nonzero(has_last)[0]
            if len(rows):
                path = first_entry(sim.backend, last[rows], poses[rows, :3], 0.0)
                crossed[rows] = path.blocked
                where[rows[path.blocked]] = path.point[path.blocked]
            sim.backend.compiled = True
            want_code, want_value = check_reference(
                poses, crossed, kin_roots, kin_ups, lengths, sim.watch.extent
            )
            np.testing.assert_array_equal(code, want_code)
            np.testing.assert_allclose(value, want_value, rtol=0, atol=1e-9)
            np.testing.assert_allclose(point[code == CROSSED], where[code == CROSSED], atol=1e-9)
            np.testing.assert_array_equal(got_last, poses[:, :3])  # brought up to now
            assert got_has.all()
            for c in code:
                seen[int(c)] += 1
    # The thrown states reach every verdict, a path through the supports among them.
    assert all(seen.values()), seen


@pytest.mark.parametrize("scene", ["bridge", "colony", "hammock"])
def test_compiled_engine_checks_equal_the_engines_reference_every_tick(scene: str) -> None:
    """kernels/status.py `engine_checks` against the backend's numpy (`_deepest`,
    `instability`), on every tick of 1.5 s: each creature's contact sunk deepest relative
    to what its part may sink (part, other geom, flex, depth, allowed), among all its
    contacts, on the bridge, among ten creatures touching each other, and in a cloth
    (whose radius may sink too); then a warning count that grows, and a NaN in the state,
    each seen as the reference sees it."""
    sim = Simulation(load_run(scene, overrides={"sim.settle_seconds": 0.2}))
    engine = sim.backend.engine_checks()
    run = kernel("status", "engine_checks")
    compared = 0

    def args() -> tuple:
        e = engine
        views = (
            e.qpos, e.qvel, e.warnings, e.bad, e.seen, e.creature_of, e.allowed_depth,
            e.flex_radius,
        )  # fmt: skip
        return views, sim.backend.contacts(), len(sim.walkers)

    for _ in range(150):
        sim.control_tick()
        sim.physics_steps(sim.walkers[0].tick)
        grew, finite, worst = run(*args())
        assert grew == -1 and finite
        for i, w in enumerate(sim.walkers):
            want = w.backend._deepest(-np.inf)  # every contact, the worst relative depth
            if want is None:
                assert worst[i, 0] == -np.inf
                continue
            part, other, flex, depth, allowed = want
            assert (int(worst[i, 1]), int(worst[i, 2]), int(worst[i, 3])) == (part, other, flex)
            assert worst[i, 4] == depth and worst[i, 5] == allowed
            assert worst[i, 0] == depth / allowed
            compared += 1
    assert compared >= 150
    # An instability: a warning that ends a run counted once more, then a NaN.
    bad = int(engine.bad[2])
    engine.warnings[bad] += 1
    grew, finite, _ = run(*args())
    assert grew == 2 and finite
    assert sim.backend.instability() is not None  # the reference sees it too, and marks it
    assert run(*args())[0] == -1
    engine.qvel[0] = np.nan
    assert not run(*args())[1]
    assert sim.backend.instability() == "non-finite state"


@pytest.mark.parametrize("compiled", [True, False])
def test_a_root_dragged_clean_through_a_support_is_caught(compiled: bool) -> None:
    """The contact check sees only what is inside a support now; a body pulled through a
    thin support within one control period is caught by the root's own path: by the
    kernel, and by the engine's rays with the kernels off."""
    sim = Simulation(load_run("flat", overrides={"sim.settle_seconds": 0.0}))
    sim.backend.compiled = compiled
    watch = RunWatch(sim.backend, np.array([sim.body_length]), sim.watch.extent)
    kin = np.array([[0.0, 0.0, 0.09]])
    up = np.array([[0.0, 0.0, 1.0]])

    def at(x: float, z: float) -> list[tuple[str, str]]:
        pose = np.array([[x, 0.0, z, 1.0, 0.0, 0.0, 0.0]])
        return watch.check(pose, kin, up, 1.0, 0.01)

    assert at(0.0, 0.10) == [("ok", "")]  # the first check: no path yet
    assert at(0.05, 0.08) == [("ok", "")]  # above the ground
    ((status, reason),) = at(0.06, -0.02)  # through the ground plane
    assert status == "penetrated" and "passed through a support" in reason
    point = reason.split("(at ")[1].split(")")[0]
    assert abs(json.loads(point)[2]) < 1e-6  # where it crossed: on the ground plane, z = 0
    assert "between t=0.99 s and t=1.00 s" in reason


def test_each_verdict_names_what_happened() -> None:
    """Far off: diverged; a body length and more from the kinematic body: fell, with the
    gap; upside down: fell, with the angle; all else ok."""
    sim = Simulation(load_run("flat", overrides={"sim.settle_seconds": 0.0}))
    length = sim.body_length
    watch = RunWatch(sim.backend, np.array([length]), sim.watch.extent)
    kin = np.array([[0.0, 0.0, 0.09]])
    up = np.array([[0.0, 0.0, 1.0]])

    def verdict(pos: list[float], quat: list[float]) -> tuple[str, str]:
        watch.has_last[:] = False  # no path: each state alone
        return watch.check(np.array([[*pos, *quat]]), kin, up, 1.0, 0.01)[0]

    upright = [1.0, 0.0, 0.0, 0.0]
    assert verdict([0.0, 0.0, 0.09], upright) == ("ok", "")
    status, reason = verdict([0.0, 0.0, 0.09 + 1.5 * length], upright)
    assert status == "fell" and "dropped" in reason
    assert verdict([0.0, 0.0, 0.09 + 0.9 * length], upright) == ("ok", "")
    status, reason = verdict([0.0, 0.0, 0.09], [0.0, 1.0, 0.0, 0.0])  # half a turn about x
    assert status == "fell" and "up 180 deg" in reason
    status, reason = verdict([0.0, 0.0, 0.09], [np.cos(0.8), np.sin(0.8), 0.0, 0.0])  # 92 deg
    assert status == "fell" and "up 92 deg" in reason
    status, reason = verdict([sim.watch.extent + 0.1, 0.0, 0.09], upright)
    assert status == "diverged" and "left the scene" in reason
