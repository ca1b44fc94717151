"""The compiled CCD kernel (kernels/ccd.py) against its numpy reference, on the inputs real
runs give it, and on its own: reachable targets reached, limits kept.

The kernel is the default (scene `sim.kernels`); it differs from numpy by rounding only
(~1e-15: numpy's SIMD arctan2 and BLAS summation order). Some shipped scenes amplify such a
difference (the thread's sag by up to 40%), so their recorded figures are the kernel's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.config.load import load_run, parse_overrides
from skitter.control import controller
from skitter.control.body import KinematicBody, follow_feet, pose_legs
from skitter.control.params import IK_SWEEPS
from skitter.kinematics import LegChains
from skitter.posture import FootLayout, Posture, PostureFilter
from skitter.simulation import Simulation

SCENES = ["bridge", "thread", "pole", "grass", "hammock"]
SECONDS = 3.0
TOLERANCE = 1e-9


def _step_by_step(sim: Simulation) -> Simulation:
    """`sim` with each controller's steps 3-6 run one kernel at a time (the one compiled
    call composing them, on a rigid trunk or one with legs behind its root, is held to
    numpy in test_rigid_tick.py), so that the kernels patched here are called."""
    for walker in sim.walkers:
        walker.controller.rigid = None
        walker.controller.segmented = None
        walker.controller.walked = None
    return sim


@dataclass
class Recorded:
    """The inputs a short run of `scene` gave each kernel, copied as they were."""

    scene: str
    ccd: list[tuple[Any, ...]] = field(default_factory=list)  # (chains, solve_local args)
    posture: list[tuple[Any, ...]] = field(default_factory=list)  # follow_feet's inputs
    pose: list[tuple[Any, ...]] = field(default_factory=list)  # pose_legs' inputs


@pytest.fixture(scope="module", params=SCENES)
def recorded(request: pytest.FixtureRequest) -> Recorded:
    """Every `LegChains.solve_local` (placement's), `follow_feet` and `pose_legs` call
    of a short run of a scene; each tick's CCD inputs are worked out from `pose_legs`'."""
    out = Recorded(request.param)
    solve = LegChains.solve_local
    follow = controller.follow_feet
    pose = controller.pose_legs

    def record_ccd(self: LegChains, *args: Any) -> Any:
        targets, q0, chain, max_iterations, tolerance = args
        kept = None if chain is None else (chain[0].copy(), chain[1].copy())
        out.ccd.append((self, targets.copy(), q0.copy(), kept, max_iterations, tolerance))
        return solve(self, *args)

    def record_posture(
        body: KinematicBody,
        feet: np.ndarray,
        planted: np.ndarray,
        layout: FootLayout,
        smoothing: PostureFilter,
        *rest: Any,
    ) -> None:
        forward, up = body.target.forward.copy(), body.start_up.copy()
        state = smoothing.state.copy()
        kept = (forward, up, feet.copy(), planted.copy(), layout, state, smoothing.factor)
        out.posture.append((*kept, *rest))
        follow(body, feet, planted, layout, smoothing, *rest)

    def record_pose(body: KinematicBody, chains: LegChains, feet: np.ndarray, *rest: Any) -> Any:
        posture = Posture(body.posture.position.copy(), body.posture.forward.copy(),
                          body.posture.up.copy())  # fmt: skip
        out.pose.append((chains, posture, body.q.copy(), body.q_before.copy(), feet.copy(), *rest))
        # This tick's CCD call, as the numpy path makes it.
        base_pos, base_rot = chains.bases(posture.position, posture.rotation)
        local = ((feet - base_pos)[:, None] @ base_rot)[:, 0]
        lo, hi = chains.limits[..., 0], chains.limits[..., 1]
        guess = np.minimum(np.maximum(2.0 * body.q - body.q_before, lo), hi)
        out.ccd.append((chains, local, guess, None, IK_SWEEPS, rest[0]))
        return pose(body, chains, feet, *rest)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(LegChains, "solve_local", record_ccd)
        patch.setattr(controller, "follow_feet", record_posture)
        patch.setattr(controller, "pose_legs", record_pose)
        _step_by_step(Simulation(load_run(request.param))).execute(SECONDS)
    return out


def test_pose_kernel_equals_reference_on_recorded_calls(recorded: Recorded) -> None:
    """kernels/ccd.py `pose_legs` against the numpy path (bases, targets into the leg
    frames, the extrapolated start, CCD by `solve_local_reference`, the feet reached)."""
    calls = recorded.pose
    assert len(calls) > 250, len(calls)
    worst = 0.0
    for chains, posture, q, q_before, feet, tolerance, _ in calls:
        results = []
        for compiled in (True, False):
            body = KinematicBody(posture, posture, q, q_before, *([np.zeros(0)] * 3), q)  # type: ignore[arg-type]
            legs = replace(chains, compiled=compiled)
            reached = pose_legs(body, legs, feet, tolerance, compiled=compiled)
            results.append((reached, body.q, *body.chain, body.base_pos, body.base_rot))
        for got, want in zip(*results, strict=True):
            assert got.shape == want.shape
            worst = max(worst, float(np.abs(got - want).max()))
    assert worst <= TOLERANCE, worst


def test_kernel_equals_reference_on_recorded_calls(recorded: Recorded) -> None:
    calls = recorded.ccd
    assert len(calls) > 50, len(calls)
    assert any(c[3] is None for c in calls) and any(c[3] is not None for c in calls)
    worst = 0.0
    for chains, *args in calls:
        q, (points, axes), error, sweeps = chains.solve_local_compiled(*args)
        q_ref, (points_ref, axes_ref), error_ref, sweeps_ref = chains.solve_local_reference(*args)
        assert sweeps == sweeps_ref
        for got, want in ((q, q_ref), (points, points_ref), (axes, axes_ref), (error, error_ref)):
            assert got.shape == want.shape
            worst = max(worst, float(np.abs(got - want).max()))
    assert worst <= TOLERANCE, worst


def test_posture_kernel_equals_reference_on_recorded_calls(recorded: Recorded) -> None:
    """kernels/posture.py against posture_from_feet + PostureFilter.update, on every tick's
    feet: the target and filtered poses, the line weight and the filter's new state."""
    calls = recorded.posture
    assert len(calls) > 250, len(calls)
    worst, lines = 0.0, []
    for forward, start_up, feet, planted, layout, state, factor, body_height, _ in calls:
        target = Posture(np.zeros(3), forward, start_up)
        got, want = (
            KinematicBody(target, target, *([np.zeros(0)] * 5), start_up=start_up)  # type: ignore[arg-type]
            for _ in range(2)
        )
        f_got, f_want = PostureFilter(factor), PostureFilter(factor)
        f_got.state[:], f_want.state[:] = state, state
        follow_feet(got, feet, planted, layout, f_got, body_height, compiled=True)
        follow_feet(want, feet, planted, layout, f_want, body_height, compiled=False)
        for a, b in ((got.target, want.target), (got.posture, want.posture)):
            pairs = ((a.position, b.position), (a.forward, b.forward), (a.up, b.up))
            for x, y in (*pairs, (a.rotation, b.rotation)):
                worst = max(worst, float(np.abs(x - y).max()))
            worst = max(worst, abs(a.line_weight - b.line_weight))
        worst = max(worst, float(np.abs(f_got.state - f_want.state).max()))
        lines.append(want.target.line_weight)
    assert worst <= TOLERANCE, worst
    if recorded.scene == "thread":  # the feet on a line: the line rule is exercised
        assert max(lines) > 0.9, max(lines)


@pytest.fixture(scope="module")
def chains() -> LegChains:
    return LegChains.from_config(load_run("bridge").creature)


def test_kernel_reaches_reachable_targets_within_limits(chains: LegChains) -> None:
    """Targets made by FK of in-limit angles are reached within 1 mm from a cold start, no
    angle leaves its limits, and the returned chain and error are those of the angles."""
    rng = np.random.default_rng(11)
    lo, hi = chains.limits[..., 0], chains.limits[..., 1]
    errors = []
    for _ in range(40):
        q_true = lo + (hi - lo) * rng.uniform(0.05, 0.95, size=lo.shape)
        targets = chains.local_chain(q_true)[0][:, -1]
        start = chains.local_chain(chains.rest)
        q, (points, axes), error, sweeps = chains.solve_local_compiled(
            targets, chains.rest, start, 300, 2e-4
        )
        assert sweeps >= 1
        assert (q >= lo).all() and (q <= hi).all()
        points_fk, axes_fk = chains.local_chain(q)
        assert np.allclose(points, points_fk, atol=1e-12, rtol=0)
        assert np.allclose(axes, axes_fk, atol=1e-12, rtol=0)
        assert np.allclose(error, np.linalg.norm(points_fk[:, -1] - targets, axis=-1), atol=1e-12)
        errors.append(error)
    errors_all = np.concatenate(errors)
    # CCD crawls in a few configurations; nearly every foot gets there.
    assert np.mean(errors_all <= 1e-3) >= 0.95, np.mean(errors_all <= 1e-3)


def test_kernel_keeps_limits_for_targets_out_of_reach(chains: LegChains) -> None:
    """A target far beyond the leg pulls the joints to their limits, never past them."""
    lo, hi = chains.limits[..., 0], chains.limits[..., 1]
    rng = np.random.default_rng(3)
    for _ in range(20):
        targets = rng.normal(0.0, 1.0, size=(chains.n_legs, 3))
        q, _, error, sweeps = chains.solve_local_compiled(targets, chains.rest, None, 30, 2e-4)
        assert sweeps == 30
        assert (q >= lo).all() and (q <= hi).all()
        assert (error > 1e-3).all()


def test_kernel_warm_start_on_target_runs_no_sweep(chains: LegChains) -> None:
    chain = chains.local_chain(chains.rest)
    q, (points, _), error, sweeps = chains.solve_local_compiled(
        chain[0][:, -1], chains.rest, chain, 20, 2e-4
    )
    assert sweeps == 0
    assert np.array_equal(q, chains.rest) and q is not chains.rest
    assert np.array_equal(points, chain[0]) and points is not chain[0]
    assert (error == 0.0).all()


def test_kernel_that_cannot_be_built_stops_the_run_in_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """No silent fall-back to numpy: numba missing (or failing), with no kernels built ahead
    of time, is one line and exit 2; the numpy references (`sim.kernels = "numpy"`) still
    run without it."""
    import sys

    from skitter.cli import main
    from skitter.kernels import aot, kernel

    monkeypatch.setenv(aot.AOT_ENV, "0")
    aot.library.cache_clear()
    kernel.cache_clear()
    monkeypatch.setitem(sys.modules, "numba", None)
    for name in ("ccd", "posture", "rays", "paths"):
        monkeypatch.delitem(sys.modules, f"skitter.kernels.{name}", raising=False)
    try:
        run = ["run", "flat", "--seconds", "0.3", "--no-video", "--out"]
        assert main([*run, str(tmp_path / "compiled")]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and err[0].startswith("skitter: error: numba: the compiled kernel ")
        assert f"numpy {np.__version__}" in err[0]
        assert not (tmp_path / "compiled").exists()
        assert main([*run, str(tmp_path / "numpy"), "--set", 'sim.kernels="numpy"']) == 0
        assert (tmp_path / "numpy" / "metrics.json").exists()
    finally:
        monkeypatch.undo()
        aot.library.cache_clear()
        kernel.cache_clear()  # the real kernels again, once numba is back


# -- the compiled queries: rays and segment entries ---------------------------------------


@pytest.fixture(scope="module", params=["bridge", "branch", "grass", "thread", "pole", "hammock"])
def settled(request: pytest.FixtureRequest) -> Simulation:
    """A scene walked for half a second, so its supports have moved and bent."""
    sim = Simulation(load_run(request.param))
    sim.execute(0.5)
    return sim


def _random_rays(sim: Simulation, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Rays from around the creature, a third of them straight down."""
    rng = np.random.default_rng(seed)
    origins = sim.backend.root_position() + rng.normal(0.0, 0.15, (n, 3))
    directions = rng.normal(0.0, 1.0, (n, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    directions[: n // 3] = (0.0, 0.0, -1.0)
    return origins, directions


def test_compiled_rays_equal_the_engines_to_the_bit(settled: Simulation) -> None:
    """kernels/rays.py against mj_multiRay, ray by ray: the same distance, body and normal,
    bit for bit, for short and long rays (the hammock's cloth is cast by the engine in
    both)."""
    backend = settled.backend
    assert backend.compiled_rays
    origins, directions = _random_rays(settled, 3000, 5)
    hits = 0
    for reach in (0.05, 0.3, 3.0):
        got = backend._rays(origins, directions, reach)
        want = backend.engine_rays(origins, directions, reach)
        for a, b in zip(got, want, strict=True):
            assert a.shape == b.shape and np.array_equal(a, b)
        hits += int((want[0] >= 0.0).sum())
        # And as `cast_rays` gives them, points included.
        for cloth in (False, True):
            compiled = backend.cast_rays(origins, directions, reach, cloth)
            backend.compiled = False
            try:
                engine = backend.cast_rays(origins, directions, reach, cloth)
            finally:
                backend.compiled = True
            for name in ("distance", "body", "point", "normal"):
                assert np.array_equal(getattr(compiled, name), getattr(engine, name)), name
    assert hits > 200, hits


def test_compiled_segment_entries_equal_numpy_to_the_bit(settled: Simulation) -> None:
    """kernels/paths.py inside footholds.first_entry against its numpy arithmetic, on
    segments that enter supports, leave them, and miss them, with and without `back`."""
    from skitter.footholds import _entry_and_rays, first_entry

    backend = settled.backend
    starts, directions = _random_rays(settled, 600, 9)
    ends = starts + directions * np.random.default_rng(2).uniform(0.0, 0.4, (600, 1))
    ends[:5] = starts[:5]  # segments of no length
    blocked = 0
    for back, cloth in ((0.0, True), (0.003, False)):
        paths = []
        for compiled in (True, False):
            backend.compiled = compiled
            try:
                paths.append(first_entry(backend, starts, ends, 1e-3, back, cloth))
            finally:
                backend.compiled = True
        for field_name in ("blocked", "distance", "point", "body", "normal", "direction"):
            a, b = getattr(paths[0], field_name), getattr(paths[1], field_name)
            assert np.array_equal(a, b), field_name
        blocked += int(paths[1].blocked.sum())
    # With extra rays in the same query, as find_footholds casts them.
    down = np.broadcast_to([0.0, 0.0, -1.0], starts.shape)
    both = []
    for compiled in (True, False):
        backend.compiled = compiled
        try:
            both.append(_entry_and_rays(backend, starts, ends, 1e-3, 0.0, (starts, down, 1.5)))
        finally:
            backend.compiled = True
    (path, extra), (path_ref, extra_ref) = both
    assert extra is not None and extra_ref is not None
    for field_name in ("blocked", "distance", "point", "body", "normal", "direction"):
        assert np.array_equal(getattr(path, field_name), getattr(path_ref, field_name))
    for field_name in ("distance", "body", "point", "normal"):
        assert np.array_equal(getattr(extra, field_name), getattr(extra_ref, field_name))
    assert np.isfinite(extra_ref.distance).any()  # some hit (grass: few; its ground is not seen)
    assert blocked > 20, blocked


def test_ray_kernel_shape_codes_are_the_engines() -> None:
    import mujoco

    from skitter.kernels import rays

    for shape in ("PLANE", "SPHERE", "CAPSULE", "CYLINDER", "BOX"):
        assert getattr(rays, shape) == int(getattr(mujoco.mjtGeom, f"mjGEOM_{shape}"))


@pytest.mark.parametrize("scene", ["bridge", "branch", "grass", "thread", "pole", "steps"])
def test_compiled_foothold_search_equals_numpy_on_every_call(scene: str) -> None:
    """kernels/footholds.py against footholds.find_footholds in numpy, on every search a
    3 s run makes (lift-offs, late-swing aims, gap crossings), each compared on the spot
    against the same state of the supports: every field equal, bit for bit."""
    from skitter.control import landing
    from skitter.footholds import find_footholds

    searches = []

    def both(backend: Any, *args: Any) -> Any:
        got = find_footholds(backend, *args)
        backend.compiled = False
        try:
            want = find_footholds(backend, *args)
        finally:
            backend.compiled = True
        for name in ("found", "point", "body", "by_distance"):
            assert np.array_equal(getattr(got, name), getattr(want, name)), name
        searches.append(int(want.found.sum()))
        return got

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(landing, "find_footholds", both)
        sim = _step_by_step(Simulation(load_run(scene)))
        # Every search through find_footholds, not in the aim's compiled calls (their
        # own tests follow).
        sim.walkers[0].controller.landing.compiled_aim = None
        sim.execute(SECONDS)
    assert len(searches) > 30 and sum(searches) > 30, searches


_AIMED = ("held_by_distance", "hold_found", "hold_point", "hold_body", "touch_adjust")


def _aimed(legs: Any) -> dict[str, np.ndarray]:
    """A copy of what an aim writes into the leg state."""
    return {f: getattr(legs, f).copy() for f in _AIMED}


def _put_back(legs: Any, saved: dict[str, np.ndarray]) -> None:
    for f in _AIMED:
        getattr(legs, f)[...] = saved[f]


def _assert_aimed_alike(got: dict[str, np.ndarray], legs: Any, where: Any) -> None:
    """The leg state an aim left equal to `got`: within 1e-9, the flags and bodies equal."""
    for f in _AIMED:
        a, b = got[f], getattr(legs, f)
        same = np.allclose(a, b, rtol=0.0, atol=1e-9) if a.dtype.kind == "f" else (a == b).all()
        assert same, (f, where)


@pytest.mark.parametrize("scene", ["bridge", "branch", "grass", "thread", "pole", "steps"])
def test_compiled_aim_equals_numpy_on_every_call(scene: str) -> None:
    """kernels/landing.py (the search and its gap check in one call) against
    `Landing.aim`'s numpy steps with the kernels off, on every aim of a 3 s run (lift-offs,
    late swings, touch-downs), from the same state: the footholds found, their points,
    bodies and flags, and the swings' bends toward them, within 1e-9."""
    from skitter.control.landing import Landing

    real = Landing.aim
    aims = []

    def both(self: Landing, legs: Any, which: np.ndarray, ends: np.ndarray, target: Any) -> None:
        assert self.compiled_aim is not None and self.backend.foothold_tables() is not None
        saved = _aimed(legs)
        real(self, legs, which, ends, target)
        got = _aimed(legs)
        _put_back(legs, saved)
        compiled, self.compiled_aim = self.compiled_aim, None
        self.backend.compiled = False
        try:
            real(self, legs, which, ends, target)
        finally:
            self.compiled_aim, self.backend.compiled = compiled, True
        _assert_aimed_alike(got, legs, which)
        aims.append(int(legs.hold_found[which].sum()))

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Landing, "aim", both)
        # Every aim through Landing.aim, the late ones too (their own test follows).
        _step_by_step(Simulation(load_run(scene))).execute(SECONDS)
    assert len(aims) > 30 and sum(aims) > 30, aims


@pytest.mark.parametrize("scene", ["bridge", "steps", "slope", "pole", "hammock"])
def test_compiled_clear_moves_equal_numpy_on_every_call(scene: str) -> None:
    """kernels/swing.py against Swings.clear_moves in numpy, on every tick's feet in the
    air of a 3 s run, compared on the spot: the targets and the free points, to the bit."""
    from skitter.control.swing import Swings

    clear = Swings.clear_moves
    moves = []

    def both(self: Swings, legs: Any, which: np.ndarray, targets: np.ndarray) -> np.ndarray:
        before = legs.free_feet.copy()
        got = clear(self, legs, which, targets)
        got_free = legs.free_feet.copy()
        legs.free_feet[:] = before
        self.backend.compiled = False
        try:
            want = clear(self, legs, which, targets)
        finally:
            self.backend.compiled = True
        assert np.array_equal(got, want) and np.array_equal(got_free, legs.free_feet)
        moves.append(int((np.abs(want - targets).sum(axis=1) > 0).sum()))
        return got

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Swings, "clear_moves", both)
        _step_by_step(Simulation(load_run(scene))).execute(SECONDS)
    assert len(moves) > 100, len(moves)
    if scene in ("steps", "slope"):
        assert sum(moves) > 0  # some targets were put back onto a face


def test_compiled_nearest_support_points_equal_numpy(settled: Simulation) -> None:
    """kernels/footholds.py `nearest` against the numpy query: the same verdicts, and where
    found the same point and body, bit for bit (grass: only blades near the points are
    looked at)."""
    backend = settled.backend
    points, _ = _random_rays(settled, 500, 13)
    for reach in (0.01, 0.05, 0.3):
        got = backend.nearest_support_points(points, reach)
        backend.compiled = False
        try:
            want = backend.nearest_support_points(points, reach)
        finally:
            backend.compiled = True
        assert np.array_equal(got[0], want[0])
        assert np.array_equal(got[1][want[0]], want[1][want[0]])
        assert np.array_equal(got[2][want[0]], want[2][want[0]])
        if settled.run.scene.name != "bridge" and reach == 0.3:  # narrow supports near
            assert want[0].any()


@pytest.mark.parametrize("scene", ["bridge", "thread", "slope"])
def test_compiled_drive_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/drive.py against JointDrive.drive and BodyFollow.force in numpy, on every
    tick of a 3 s run, compared on the spot from the same integrals: the joint targets,
    the force and the integrals after, to the bit (slope: also with follow_vertical)."""
    from skitter.control.drive import BodyFollow, JointDrive

    drive, force = JointDrive.drive, BodyFollow.force
    ticks = []

    class Targets:
        def __init__(self) -> None:
            self.q = np.zeros(0)

        def set_joint_targets(self, q: np.ndarray) -> None:
            self.q = q.copy()

        def apply_root_force(self, f: np.ndarray) -> None:
            pass

    def both_joints(
        self: JointDrive, backend: Any, q: np.ndarray, state: Any, dt: float, *_: Any
    ) -> None:
        before = self.integral.integral.copy()
        got, want = Targets(), Targets()
        drive(self, got, q, state, dt, True)
        after = self.integral.integral.copy()
        self.integral.integral = before
        drive(self, want, q, state, dt, False)
        assert np.array_equal(got.q, want.q) and np.array_equal(after, self.integral.integral)
        backend.set_joint_targets(want.q)

    def both_force(
        self: BodyFollow, backend: Any, kin_pos: np.ndarray, state: Any, dt: float, *_: Any
    ) -> np.ndarray:
        integral, prev = self.pid.integral.copy(), self.prev_kin_pos.copy()
        got = force(self, Targets(), kin_pos, state, dt, True)
        after = self.pid.integral.copy()
        self.pid.integral, self.prev_kin_pos = integral, prev
        want = force(self, backend, kin_pos, state, dt, False)
        assert np.array_equal(got, want) and np.array_equal(after, self.pid.integral)
        ticks.append(float(np.abs(want).max()))
        return want

    for overrides in ([], ["control.follow_vertical=true"]) if scene == "slope" else ([],):
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(JointDrive, "drive", both_joints)
            patch.setattr(BodyFollow, "force", both_force)
            sim = Simulation(load_run(scene, overrides=parse_overrides(overrides)))
            _step_by_step(sim).execute(SECONDS)
    assert len(ticks) > 250 and max(ticks) > 0.0


@pytest.mark.parametrize("scene", ["thread", "branch"])
def test_compiled_grip_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/drive.py `grip_torque` against Grip.torque in numpy, on every tick of a 3 s
    run on a line of footholds, from the same state: the torque within 1e-9 of its size
    (to the bit where numpy's BLAS fuses its dot products, as it does here), and the grip
    acting on most ticks."""
    from skitter.control.drive import Grip

    torque = Grip.torque
    sizes = []

    class Applied:
        def apply_grip_torque(self, t: np.ndarray, held: np.ndarray) -> None:
            pass

    def both(self: Grip, backend: Any, posture: Any, weight: float, *rest: Any) -> np.ndarray:
        before, gripping, compiled = self.prev_kin_up, self.gripping, self.compiled
        assert compiled is not None
        got = torque(self, Applied(), posture, weight, *rest)
        self.prev_kin_up, self.gripping, self.compiled = before, gripping, None
        want = torque(self, backend, posture, weight, *rest)
        self.compiled = compiled
        size = float(np.abs(want).max())
        assert np.abs(got - want).max() <= TOLERANCE * max(size, 1e-300), (got, want)
        sizes.append(size)
        return want

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(Grip, "torque", both)
        Simulation(load_run(scene)).execute(SECONDS)
    assert len(sizes) == round(SECONDS * 100)
    assert sum(size > 0.0 for size in sizes) > 0.8 * len(sizes)


def _grip_state(world: Any) -> tuple[np.ndarray, ...]:
    return (
        world._torques.copy(), world._gripped.copy(), np.array(world._n_gripped),
        world._grip_held.copy(), world._grip_share.copy(),
    )  # fmt: skip


def _restore_grip(world: Any, state: tuple[np.ndarray, ...]) -> None:
    world._torques[:] = state[0]
    world._gripped[:], world._n_gripped = state[1], int(state[2])
    world._grip_held[:], world._grip_share[:] = state[3], state[4]


def test_compiled_grip_wrenches_equal_numpy_on_every_tick() -> None:
    """kernels/drive.py `grip_wrenches` against MujocoBackend.grip's numpy, on every tick of
    the thread, from the same state: the engine's applied torques and the grips kept, to
    the bit; and with a second creature gripping the same support body, its share added."""
    from skitter.backend.mujoco_backend import MujocoBackend

    grip = MujocoBackend.grip
    held_ticks = []

    def both(self: MujocoBackend, root: int, torque: np.ndarray, index: int, b: Any) -> None:
        before = _grip_state(self)
        grip(self, root, torque, index, b)
        got = _grip_state(self)
        _restore_grip(self, before)
        self.compiled = False
        grip(self, root, torque, index, b)
        self.compiled = True
        want = _grip_state(self)
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
        held_ticks.append(int(self._n_gripped))

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(MujocoBackend, "grip", both)
        sim = Simulation(load_run("thread"))
        sim.execute(SECONDS)
    assert sum(n > 0 for n in held_ticks) > 0.8 * len(held_ticks)
    # Two creatures on one body: the world of the thread, given a second grip's rows.
    world = sim.backend
    body = int(world._gripped[0])
    world._grip_held = np.vstack([world._grip_held, np.full_like(world._grip_held[:1], -1)])
    world._grip_share = np.vstack([world._grip_share, np.zeros((1, 3))])
    torque, bodies = np.array([1e-3, -2e-3, 5e-4]), np.array([body, 0, body])
    results = []
    for compiled in (True, False):
        before = _grip_state(world)
        world.compiled = compiled
        grip(world, 0, torque, 1, bodies)
        results.append(_grip_state(world))
        _restore_grip(world, before)
    world.compiled = True
    assert all(np.array_equal(g, w) for g, w in zip(*results, strict=True))
    # The thread's own creature's share, as often as its feet hold the body, and the
    # second's twice (two of its three feet), a third of its torque each.
    own = int((before[3][0] == body).sum())
    want = own * before[4][0] + 2 * (-torque / 3)
    assert np.allclose(results[0][0][body], want, rtol=0, atol=1e-15)


_WITHOUT_NUMBA = """
import sys
sys.modules["numba"] = None  # numba cannot be imported in this process
from skitter.cli import main
run = ["run", sys.argv[1], "--seconds", "0.3", "--no-video", "--out", sys.argv[2]]
sys.exit(main(run + sys.argv[3:]))
"""


@pytest.mark.parametrize("scene", ["ant_bridge", "scorpion_slope"])
def test_the_numpy_references_run_in_a_process_without_numba(scene: str, tmp_path: Path) -> None:
    """In a fresh process where numba cannot be imported at all, a creature with
    appendages and trunk segments (the ant, the scorpion) runs on the numpy references
    (`sim.kernels = "numpy"`), and the compiled default, without the kernels built ahead
    of time (SKITTER_KERNELS_AOT=0; with them it runs: test_aot.py), stops in one line,
    exit 2."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "SKITTER_KERNELS_AOT": "0"}

    def run(out: str, *extra: str) -> subprocess.CompletedProcess[str]:
        command = [sys.executable, "-c", _WITHOUT_NUMBA, scene, str(tmp_path / out), *extra]
        return subprocess.run(command, capture_output=True, text=True, timeout=300, env=env)

    done = run("numpy", "--set", 'sim.kernels="numpy"')
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "numpy" / "metrics.json").exists()
    done = run("compiled")
    assert done.returncode == 2
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("skitter: error: numba: the compiled kernel ")


def test_every_kernel_builds_from_the_command_line() -> None:
    """`python -m skitter.kernels` (run by `make setup`) builds every kernel module, so a
    first run compiles nothing more, and then the module of them all built ahead of time."""
    import subprocess
    import sys

    from skitter.kernels import MODULES

    done = subprocess.run(
        [sys.executable, "-m", "skitter.kernels"], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("skitter: compiled kernels ready")
    names = {p.stem for p in (Path(__file__).parents[1] / "src/skitter/kernels").glob("*.py")}
    # (constants.py is no kernel: the flat constants' views, which numpy runs too.)
    assert set(MODULES) == names - {"__init__", "__main__", "aot", "aot_build", "constants"}
    aot_line = done.stdout.splitlines()[1]
    assert aot_line.startswith("skitter: ahead-of-time kernels ") and "not built" not in aot_line


@pytest.mark.parametrize("scene", ["bridge", "thread", "steps"])
def test_compiled_arc_points_equal_numpy_on_every_call(scene: str) -> None:
    """kernels/swing.py `arc_points` against the numpy arcs of Swings.targets, on every
    call of a 3 s run: within 1e-9 (numpy's product with the body frame is BLAS's)."""
    from skitter.control import swing as swing_module
    from skitter.gait import smoothstep, swing_arc

    real = swing_module.kernel
    calls = []

    def recording(module: str, name: str) -> Any:
        function = real(module, name)
        if name != "arc_points":
            return function

        def record(*args: Any) -> np.ndarray:
            out = function(*args)
            calls.append(([a.copy() if isinstance(a, np.ndarray) else a for a in args], out))
            return out

        return record

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(swing_module, "kernel", recording)
        _step_by_step(Simulation(load_run(scene))).execute(SECONDS)
    assert len(calls) > 150, len(calls)
    worst = 0.0
    for (position, R, which, u, holds, stride, direction, h, lift, adjust), got in calls:
        rel = holds[which] + swing_arc(u, stride[which], h, direction[which], np.array([0, 0, 1.0]))
        w = smoothstep(u)[:, None]
        want = position + (rel + (1.0 - w) * lift[which]) @ R.T + w * adjust[which]
        worst = max(worst, float(np.abs(got - want).max()))
    assert worst <= TOLERANCE, worst


@pytest.mark.parametrize("scene", ["bridge", "square", "thread"])
def test_compiled_lift_off_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/stepping.py against stepping.lift_off in numpy, on every tick of a 3 s run:
    the same legs lift."""
    from skitter.control import stepping

    real = stepping.kernel
    decisions = []

    def recording(module: str, name: str) -> Any:
        function = real(module, name)

        def both(*args: Any) -> np.ndarray:
            got = function(*args)
            want = stepping.lift_off(*args)
            assert np.array_equal(got, want)
            decisions.append(int(want.sum()))
            return got

        return both if name == "lift_off" else function

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(stepping, "kernel", recording)
        sim = Simulation(load_run(scene))
        sim.walkers[0].controller.stepper.compiled_clock = None  # every tick decides here
        sim.walkers[0].controller.walked = None  # (walk_tick's clock: test_rigid_tick.py)
        sim.execute(SECONDS)
    assert len(decisions) >= 200 and sum(decisions) > 10, (len(decisions), sum(decisions))


def test_compiled_lift_off_equals_numpy_when_legs_lift_early() -> None:
    """The early lifts (a foot carried out of reach while half the legs stay down), which
    the shipped walks rarely need: random stances, phases and drifts, the same legs lift."""
    from skitter.control.stepping import lift_off
    from skitter.kernels import kernel

    compiled = kernel("stepping", "lift_off")
    rng = np.random.default_rng(4)
    early = 0
    for _ in range(2000):
        n = int(rng.integers(2, 12))
        stance = rng.uniform(size=n) < 0.8
        old, new = rng.uniform(size=n), rng.uniform(size=n)
        holds = rng.normal(0.0, 0.1, (n, 3))
        feet = holds + rng.normal(0.0, 0.06, (n, 3))
        stride = rng.uniform(0.0, 0.1, n) * (rng.uniform(size=n) < 0.5)
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        args = (stance, old, new, 0.6, feet @ R.T, np.zeros(3), R, holds, stride, 0.1)
        got, want = compiled(*args), lift_off(*args)
        assert np.array_equal(got, want)
        early += int((want & ~(stance & (old < 0.6) & (new >= 0.6))).sum())
    assert early > 100, early


def test_a_whole_run_with_the_kernels_equals_the_numpy_run() -> None:
    """The bridge walked 3 s with every kernel on and with `sim.kernels = "numpy"`: the same
    footholds at the same ticks, and the bodies within a micrometre (the bridge is a walk
    that does not amplify rounding; its figures' spread is under a millimetre)."""
    runs = []
    for kernels in ("compiled", "numpy"):
        run = load_run("bridge", overrides={"sim.kernels": kernels})
        runs.append(Simulation(run).execute(SECONDS).arrays)
    compiled, numpy_run = runs
    assert np.array_equal(compiled["foot_attached"], numpy_run["foot_attached"])
    for key in ("body_pos", "kin_body_pos", "kin_foot_pos", "support_pos"):
        assert float(np.abs(compiled[key] - numpy_run[key]).max()) < 1e-6, key


@pytest.mark.parametrize("scene", ["bridge", "square", "thread"])
def test_compiled_clock_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/stepping.py `clock` against `Stepper.advance`'s numpy steps: the phases
    before and after the clock moves and the legs landing, on every tick of a 3 s run, to
    the bit; and where none lands, the legs lifting (`stepping.lift_off`). Its last flag
    holds on every tick a swing is late by `aim_late`'s rule, and not on most others."""
    from skitter.control.legs import SEARCH, SWING
    from skitter.control.stepping import Stepper, lift_off, swing_progress
    from skitter.geometry import clamp

    landings, lifts, lates = [], [], []
    sim = Simulation(load_run(scene))
    # The gait's steps one by one (walk_tick calls the clock inside: test_rigid_tick.py).
    sim.walkers[0].controller.walked = None
    stepper: Stepper = sim.walkers[0].controller.stepper
    legs, clock = sim.walkers[0].controller.legs, stepper.clock
    compiled = stepper.compiled_clock
    assert compiled is not None

    def both(*args: Any) -> Any:
        landing_any, lifting, late = compiled(*args)
        (old, new), landing, lift = args[-3:]  # written in place
        assert landing_any == landing.any() and lifting == lift.any()
        new_cycles, tick = args[3], args[4]
        u = clamp(swing_progress(legs, clock, new_cycles), 0.0, 1.0)
        due = (legs.mode == SWING) & ((u >= 0.85) | ((u >= 0.5) & (tick % 3 == 0)))
        assert late or not due.any(), tick
        lates.append(late)
        assert np.array_equal(old, clock.phases())
        assert np.array_equal(new, clock.phases(new_cycles))
        want = legs.airborne & (
            (legs.mode == SEARCH) | (swing_progress(legs, clock, new_cycles) >= 1.0 - 1e-9)
        )
        assert np.array_equal(landing, want)
        landings.append(int(want.sum()))
        if not want.any():
            assert np.array_equal(lift, lift_off(legs.stance, old, new, clock.duty, *args[7:-3]))
            lifts.append(int(lift.sum()))
        return landing_any, lifting, late

    stepper.compiled_clock = both
    sim.execute(SECONDS)
    assert len(landings) >= 200 and sum(landings) > 10, (len(landings), sum(landings))
    # Most lifts come on a tick when other legs land (asked again after them), some not.
    assert len(lifts) >= 150 and sum(lifts) > 0, (len(lifts), sum(lifts))
    # A swing is late on a fifth to a half of the ticks (its last 15%, a third of the ticks
    # past half way); the flag, with its margin, on no more than that.
    assert 0.1 < np.mean(lates) < 0.6, np.mean(lates)


@pytest.mark.parametrize("scene", ["bridge", "steps"])
def test_searches_skipped_when_no_swing_is_late_change_nothing(scene: str) -> None:
    """The rigid tick skips the late foothold searches where the gait clock's kernel says
    no swing is late (they would search no leg): the same run with them called on every
    tick gives the same trajectory, to the bit."""
    arrays = []
    for skip in (True, False):
        sim = Simulation(load_run(scene))
        stepper = sim.walkers[0].controller.stepper
        compiled = stepper.compiled_clock
        assert compiled is not None
        if not skip:
            stepper.compiled_clock = lambda *args, clock=compiled: (*clock(*args)[:2], True)
        arrays.append(sim.execute(SECONDS).arrays)
    skipped, called = arrays
    for key in called:
        same_nan = skipped[key].dtype.kind == "f"
        assert np.array_equal(skipped[key], called[key], equal_nan=same_nan), key


@pytest.mark.parametrize("scene", ["bridge", "grass", "thread", "steps"])
def test_compiled_late_aims_equal_numpy_on_every_tick(scene: str) -> None:
    """kernels/landing.py `aim_late` (which swings search again, their ends, the search,
    the bends), with numpy's settling past a gap, against `Swings.aim_late` with the kernels
    off, on every tick of a 3 s run, from the same state: within 1e-9."""
    from skitter.control.legs import SWING
    from skitter.geometry import clamp

    sim = Simulation(load_run(scene))
    c = sim.walkers[0].controller
    assert c.rigid is not None
    c.walked = None  # the searches one by one (walk_tick's inside: test_rigid_tick.py)
    compiled, legs, landing = c.rigid.searches.aim_late, c.legs, c.landing
    searched = []

    def both(*args: Any) -> Any:
        swing_start, cycles, span, tick = args[1:5]
        progress = (cycles - swing_start) / span  # stepping.swing_progress
        target = c._placed().target
        saved = _aimed(legs)
        count, lost_any = compiled(*args)
        which, ends, found, point, lost = (x[:count] for x in args[-5:])  # written in place
        if lost_any:
            landing.settle(legs, which, ends, target, found, point, lost)
        got = _aimed(legs)
        _put_back(legs, saved)
        kept, landing.compiled_aim = landing.compiled_aim, None
        c.backend.compiled = False
        try:
            swing = np.flatnonzero(legs.mode == SWING)
            if len(swing):
                c.swings.aim_late(legs, swing, clamp(progress[swing], 0.0, 1.0), target, tick)
        finally:
            landing.compiled_aim, c.backend.compiled = kept, True
        _assert_aimed_alike(got, legs, tick)
        searched.append(len(which))
        return count, False  # settled already

    c.rigid.searches.aim_late = both
    clock = c.stepper.compiled_clock
    assert clock is not None  # called on every tick, even where no swing is late:
    c.stepper.compiled_clock = lambda *args: (*clock(*args)[:2], True)
    sim.execute(SECONDS)
    assert len(searched) >= 250 and sum(n > 0 for n in searched) > 50, searched


@pytest.mark.parametrize(("scene", "creature"), [("bridge", None), ("bridge", "stick_insect")])
def test_compiled_display_segments_equal_numpy_on_every_tick(scene: str, creature: str) -> None:
    """kernels/display.py against `KinematicDisplay._segments` (numpy), the kinematic copy
    posed on every tick of a 2 s run (as for a video frame): each leg segment's start and
    turn within 1e-12, on the spider and on the six-legged stick insect."""
    from skitter.control.display import KinematicDisplay

    sim = Simulation(load_run(scene, creature))
    display: KinematicDisplay = sim.walkers[0].controller.display
    compiled = display.compiled
    assert compiled is not None
    compared = []

    def both(*args: Any) -> tuple[np.ndarray, np.ndarray]:
        starts, quats = compiled(*args)
        body = sim.walkers[0].controller._placed()
        want_starts, want_quats = display._segments(body)
        assert np.allclose(starts, want_starts, rtol=0.0, atol=1e-12)
        assert np.allclose(quats, want_quats, rtol=0.0, atol=1e-12)
        compared.append(float(np.abs(quats[..., 2:]).max()))
        return starts, quats

    display.compiled = both
    sim.hooks.after_tick.append(lambda sim, *_: sim.ticking.controller.pose_display())
    sim.execute(2.0)
    assert len(compared) >= 190 and max(compared) > 0.1


@pytest.mark.parametrize(
    ("scene", "creature"), [("bridge", None), ("scorpion_slope", None), ("flat", "spider3")]
)
def test_compiled_recorded_poses_equal_numpy_on_every_tick(
    scene: str, creature: str | None, tmp_path: Path
) -> None:
    """kernels/display.py `record_poses`, as the recording's compiled call makes it
    (kernels/record.py `record_row`), against `KinematicDisplay._record` (numpy), on every
    tick of a 2 s run: the parts' engine poses equal, their kinematic copies' within single
    precision's rounding (NaN where a part has none), on the spider, the scorpion (its claws
    and tail are appendages, in numpy either way) and a spider whose front legs have a
    joint fewer (padding slots with no copy). And each tick the copy recorded is the copy
    posed: the engine's mocap bodies, posed by `pose`, hold the same poses."""
    from skitter.control.display import KinematicDisplay

    if creature == "spider3":
        import test_leg_joints

        creature = str(test_leg_joints._three_jointed_front(tmp_path))
    sim = Simulation(load_run(scene, creature))
    controller = sim.walkers[0].controller
    display: KinematicDisplay = controller.display
    assert sim._record_tables(sim.walkers[0]) is not None  # the compiled recording
    P = len(sim.backend.part_names)
    wanted: list[list[np.ndarray]] = []

    def reference(sim: Simulation, *_: object) -> None:
        # An after-tick hook added before the run's: the engine and the body as recorded.
        xpos, xquat, parts = sim.backend.part_pose_tables()
        want = [np.zeros((P, n), np.float32) for n in (3, 4, 3, 4)]
        display._record(controller._placed(), xpos, xquat, parts, *want)
        display.record_copies(controller._placed(), want[2], want[3])
        wanted.append(want)

    sim.hooks.after_tick.append(reference)
    result = sim.execute(2.0)
    arrays = result.arrays
    assert len(wanted) == len(arrays["t"]) >= 190
    for k, (part_pos, part_quat, kin_pos, kin_quat) in enumerate(wanted):
        assert np.array_equal(arrays["part_pos"][k], part_pos), k
        assert np.array_equal(arrays["part_quat"][k], part_quat), k
        assert np.array_equal(np.isnan(arrays["kin_part_pos"][k]), np.isnan(kin_pos)), k
        kept = ~np.isnan(kin_pos[:, 0])
        assert kept.sum() >= 1 + sim.chains.lengths.astype(bool).sum()
        assert np.allclose(arrays["kin_part_pos"][k][kept], kin_pos[kept], rtol=0.0, atol=1e-6)
        assert np.allclose(arrays["kin_part_quat"][k][kept], kin_quat[kept], rtol=0.0, atol=1e-6)
    # The last tick's copy, posed in the engine now, is the copy recorded.
    controller.pose_display()
    _, _, kin_pos, kin_quat = sim.backend.part_poses()
    kept = ~np.isnan(kin_pos[:, 0])
    assert np.array_equal(kept, ~np.isnan(arrays["kin_part_pos"][-1][:, 0]))
    assert np.allclose(arrays["kin_part_pos"][-1][kept], kin_pos[kept], atol=1e-6)
    assert np.allclose(arrays["kin_part_quat"][-1][kept], kin_quat[kept], atol=1e-6)


@pytest.mark.parametrize("scene", ["scorpion_slope", "ant_bridge"])
def test_compiled_appendage_copies_equal_numpy_on_every_tick(scene: str) -> None:
    """kernels/display.py `chain_poses` against `Appendages.copy_poses_reference` (numpy),
    on every tick of a 2 s run: each appendage segment's start and turn within 1e-12, on
    the scorpion (claws of three joints, a tail of five) and the ant (antennae)."""
    sim = Simulation(load_run(scene))
    appendages = sim.walkers[0].controller.appendages
    assert appendages.count
    compiled = appendages._compiled
    compared = []

    def both(*args: Any) -> tuple[np.ndarray, np.ndarray]:
        starts, quats = compiled(*args)
        posture = sim.walkers[0].controller._placed().posture
        want_starts, want_quats = appendages.copy_poses_reference(posture)
        assert np.allclose(starts, want_starts, rtol=0.0, atol=1e-12)
        assert np.allclose(quats, want_quats, rtol=0.0, atol=1e-12)
        compared.append(len(starts))
        return starts, quats

    appendages._compiled = both
    sim.execute(2.0)
    assert len(compared) >= 190 and min(compared) >= 2


@pytest.mark.parametrize("scene", ["centipede_bridge", "centipede_curve", "ant_bridge"])
def test_compiled_trunk_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/trunk.py against TrunkTrain.update in numpy, on every tick of a 3 s run of
    a trunk whose segments stand over their feet (the centipede's, straight and turning)
    and of one whose segments only follow (the ant's): the same track kept, the joints,
    frames and angles within 1e-9."""
    import copy

    from skitter.control.trunk import TrunkTrain

    # (The centipede's one compiled call updates its trunk too: here its step-by-step
    # path runs, which calls this kernel, as where the caster cannot see every support.)
    sim = _step_by_step(Simulation(load_run(scene)))
    train = sim.walkers[0].controller.trunk
    assert train.count and train._follow is not None
    compiled = train.update
    worst, ticks, standing = 0.0, 0, 0

    def both(root: Posture, touched: Any = None, floor: Any = None) -> None:
        nonlocal worst, ticks, standing
        twin = copy.copy(train)
        twin._follow = None
        twin.track, twin.rot, twin.q = train.track.copy(), train.rot.copy(), train.q.copy()
        twin._before = np.empty_like(train._before)
        TrunkTrain.update(twin, root, touched, floor)
        compiled(root, touched, floor)
        assert train.track.shape == twin.track.shape
        for got, want in ((train.track, twin.track), (train.pos, twin.pos),
                          (train.rot, twin.rot), (train.q, twin.q)):  # fmt: skip
            worst = max(worst, float(np.abs(got - want).max()))
        ticks += 1
        standing += touched is not None

    train.update = both  # type: ignore[method-assign]
    sim.execute(SECONDS)
    assert ticks >= 290, ticks
    assert (standing > 0) == train.stands, (standing, train.stands)
    assert worst <= TOLERANCE, worst


@pytest.mark.parametrize("scene", ["centipede_bridge", "ant_bridge"])
def test_compiled_trunk_drive_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/trunk.py `drive` against TrunkTrain.drive in numpy, on every tick of a 2 s
    run (the centipede's trunk standing over its feet, the ant's following): the joints'
    targets and the segments' pulls the engine is given, and the integral, within 1e-9."""
    from skitter.control.trunk import TrunkTrain

    sim = Simulation(load_run(scene))
    train = sim.walkers[0].controller.trunk
    backend = sim.walkers[0].controller.backend
    assert train.count and train._drive is not None
    compiled = train.drive
    worst, ticks = 0.0, 0

    assert train._tables is not None
    bodies = train._tables[3]  # the segments' rows of the engine's forces

    def engine() -> tuple[np.ndarray, np.ndarray]:
        inputs = backend.inputs()
        return inputs.trunk_targets.copy(), inputs.wrenches[bodies, :3].copy()

    def both(state: Any, dt: float) -> None:
        nonlocal worst, ticks
        integral = train.integral.copy()
        last = None if train.last_error is None else train.last_error.copy()
        compiled(state, dt)
        got = (*engine(), train.integral.copy(), train.last_error.copy())
        train.integral, train.last_error = integral, last
        kept, train._drive = train._drive, None
        try:
            TrunkTrain.drive(train, state, dt)
        finally:
            train._drive = kept
        want = (*engine(), train.integral, train.last_error)
        for g, w in zip(got, want, strict=True):
            worst = max(worst, float(np.abs(g - w).max()))
        train.integral = got[2]  # go on from the compiled result, as a run would
        train._error[...] = got[3]
        train.last_error = train._error
        backend.set_trunk_targets(got[0])
        backend.apply_segment_forces(got[1])
        ticks += 1

    train.drive = both  # type: ignore[method-assign]
    sim.execute(2.0)
    assert ticks >= 190, ticks
    assert worst <= TOLERANCE, worst


def test_least_axis_is_the_least_eigenvector_of_every_scatter() -> None:
    """kernels/segments.py `least_axis` (Jacobi rotations) against numpy's `eigh` on the
    scatter of random point clouds: flat ones (a plane's feet, as the centipede's root
    fits), round ones, lines, a single point and axis-aligned ones with tied eigenvalues:
    the least eigenvector within 1e-12 (up to its sign), or where eigenvalues tie, a
    unit vector of the least eigenvalue's space."""
    from skitter.kernels.segments import least_axis

    rng = np.random.default_rng(7)
    clouds = [rng.normal(size=(9, 3)) * [1.0, 1.0, 0.01] for _ in range(200)]
    clouds += [rng.normal(size=(6, 3)) for _ in range(200)]
    clouds += [rng.normal(size=(5, 1)) * rng.normal(size=3) for _ in range(50)]  # lines
    clouds += [np.ones((4, 3)), np.diag([1.0, 2.0, 2.0]), np.eye(3)]
    for points in clouds:
        spread = points - points.mean(axis=0)
        m = spread.T @ spread
        values, vectors = np.linalg.eigh(m)
        got = least_axis(m)
        assert abs(np.linalg.norm(got) - 1.0) < 1e-12
        scale = max(values[-1], 1e-300)
        # Of the least eigenvalue: m v = λ v (relative to the scatter's size).
        assert np.linalg.norm(m @ got - values[0] * got) <= 1e-12 * scale + 1e-300
        if values[1] - values[0] > 1e-6 * scale:  # a distinct least axis: numpy's, to a sign
            want = vectors[:, 0]
            assert np.abs(got - np.sign(got @ want) * want).max() < 1e-12


@pytest.mark.parametrize("scene", ["scorpion_slope", "ant_bridge"])
def test_compiled_sway_equals_numpy_on_every_tick(scene: str) -> None:
    """kernels/drive.py `sway` against `Appendages.angles` (numpy), on every tick of a 1 s
    run: the angles and the engine's targets to the bit; and a tick's angles hold through
    the next tick (two arrays in turn)."""
    sim = Simulation(load_run(scene))
    appendages = sim.walkers[0].controller.appendages
    backend = sim.walkers[0].controller.backend
    assert appendages.count and appendages._sway_kernel is not None
    compiled = appendages.drive
    kept: list[tuple[np.ndarray, np.ndarray]] = []

    def both(time: float) -> None:
        compiled(time)
        want = appendages.angles(time)
        assert np.array_equal(appendages.q, want)
        assert np.array_equal(backend.inputs().appendage_targets, want)
        if kept:  # the last tick's array is not this tick's, and still holds its angles
            last, values = kept[-1]
            assert last is not appendages.q and np.array_equal(last, values)
        kept.append((appendages.q, appendages.q.copy()))

    appendages.drive = both  # type: ignore[method-assign]
    sim.execute(1.0)
    assert len(kept) >= 95
    assert len({id(q) for q, _ in kept}) == 2
