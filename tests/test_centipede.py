"""The centipede: 21 leg pairs on 21 trunk segments, each segment following the head's path
and standing over its own feet. Figures are recomputed from the recorded arrays."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.backend.mjcf import compose
from skitter.config.load import find_file, load_run
from skitter.control.clearance import MARGIN, Clearance
from skitter.control.segment_legs import SegmentLegs
from skitter.control.trunk import TrunkTrain
from skitter.geometry import frame_from_forward_up
from skitter.kinematics import LegChains
from skitter.metrics import compute_metrics
from skitter.morphology import resolve
from skitter.posture import Posture
from skitter.simulation import RunResult, Simulation

ROOT = Path(__file__).resolve().parents[1]


def _generator() -> Any:
    path = ROOT / "scripts" / "make_centipede.py"
    spec = importlib.util.spec_from_file_location("make_centipede", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_packaged_file_is_what_its_generator_writes() -> None:
    assert find_file("centipede", "creatures").read_text() == _generator().text()


def test_a_scolopendra_body_plan() -> None:
    """21 pairs, each on its own segment of a trunk of 21 (at least 15 articulated), a
    front-to-back metachronal wave, antennae and forcipules on the head."""
    m = resolve(load_run("centipede_bridge").creature)
    assert len(m.legs) == 42 and len(m.segments) == 21
    assert [len(seg.legs) for seg in m.segments] == [2] * 21
    for b, seg in enumerate(m.segments):
        assert {m.legs[i].pair for i in seg.legs} == {b}
    assert m.gait.pattern == "metachronal"
    offsets = np.array(m.gait.phase_offsets[:21])
    # Each pair lags the one ahead of it (the wave runs back), by 1/8 of a cycle.
    assert np.allclose((offsets[:-1] - offsets[1:]) % 1.0, 0.125)
    assert {a.name for a in m.appendages} == {
        "L_antenna", "R_antenna", "L_forcipule", "R_forcipule"
    }  # fmt: skip


def test_legs_hang_from_their_segments_in_the_model() -> None:
    """Each leg's first body is nested in its segment's body, at the leg's own attach in
    that segment's frame; the chains' rest hips are the segment's rest joint plus it."""
    run = load_run("centipede_bridge")
    m = resolve(run.creature)
    chains = LegChains.of(m)
    xml, _ = compose(run.scene, m, chains)
    import mujoco

    model = mujoco.MjModel.from_xml_string(xml)
    origins = m.segment_origins
    for i, leg in enumerate(m.legs):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{leg.name}_seg0")
        parent = model.body(model.body_parentid[body]).name
        expect = "creature" if leg.segment == 0 else f"seg_{m.segments[leg.segment].name}"
        assert parent == expect
        assert np.allclose(model.body_pos[body], leg.attach, atol=1e-6)
        assert np.allclose(chains.attach[i], origins[leg.segment] + leg.attach, atol=1e-12)


def test_legs_are_laid_from_where_their_segments_stand() -> None:
    """After the trunk bends, each leg's hip in the root frame is its segment's pose applied
    to its attach (world), within 1e-12."""
    run = load_run("centipede_bridge")
    m = resolve(run.creature)
    chains = LegChains.of(m)
    from skitter.control.params import StepParams

    params = StepParams.of(m, chains, 0.01)
    near = SegmentLegs(chains, m.segment_origins, params.footholds, params.own_footholds)
    rng = np.random.default_rng(3)
    trunk_pos = rng.normal(size=(20, 3))
    trunk_rot = np.stack(
        [frame_from_forward_up(*rng.normal(size=(2, 3))) for _ in range(20)]
    )  # fmt: skip

    class Trunk:
        pos, rot = trunk_pos, trunk_rot

    root = Posture(np.array([0.3, -0.2, 0.5]), np.array([0.6, 0.8, 0.0]), np.array([0, 0, 1.0]))
    attach, frame = chains.attach.copy(), chains.frame.copy()
    holds = params.footholds.copy()
    near.lay(root.position, root.rotation, Trunk(), attach, frame, holds)  # type: ignore[arg-type]
    for i, leg in enumerate(m.legs):
        if leg.segment == 0:
            assert np.array_equal(attach[i], chains.attach[i])
            continue
        R, p = trunk_rot[leg.segment - 1], trunk_pos[leg.segment - 1]
        world = p + R @ leg.attach
        assert np.allclose(root.position + root.rotation @ attach[i], world, atol=1e-12)
        assert np.allclose(root.rotation @ frame[i], R @ chains.frame[i], atol=1e-12)


def test_segments_stand_at_body_height_over_a_plane() -> None:
    """With every foot's last touch on a tilted plane, each segment's joint stands at body
    height above it (within 1e-9 m), whatever the wave's stagger of the feet."""
    run = load_run("centipede_bridge")
    m = resolve(run.creature)
    train = TrunkTrain(m, None, np.array([0.0, 0.0, 1.0]), False)  # type: ignore[arg-type]
    normal = np.array([np.sin(0.3), 0.0, np.cos(0.3)])
    forward = np.array([np.cos(0.3), 0.0, -np.sin(0.3)])
    root = Posture(normal * m.posture.body_height, forward, normal)
    train.place(root)
    chains = LegChains.of(m)
    rng = np.random.default_rng(5)
    left = np.cross(normal, forward)
    along = chains.attach[:, 0] + rng.uniform(-0.01, 0.01, len(m.legs))
    touched = along[:, None] * forward + (chains.side * 0.04)[:, None] * left
    train.update(root, touched)
    height = train.pos @ normal
    assert np.allclose(height, m.posture.body_height, atol=1e-9)


def test_a_segment_rises_off_a_support_under_it() -> None:
    """A trunk part placed 1 mm above the ground: its segment's floor lies above it by what
    its clearance keeps less that millimetre."""
    run = load_run("centipede_bridge")
    m = resolve(run.creature)
    sim = Simulation(load_run("centipede_curve"))  # flat ground
    clearance = Clearance(m)
    B = len(m.segments)
    positions = np.zeros((B, 3))
    positions[:, 0] = -0.0125 * np.arange(B)
    rotations = np.tile(np.eye(3), (B, 1, 1))
    part = m.segments[5].parts[0]
    positions[5, 2] = part.size[2] + 0.001  # its bottom 1 mm above the ground
    positions[np.arange(B) != 5, 2] = 0.05
    floor, _ = clearance.floors(sim.backend, positions, rotations)
    keep = (1.0 + MARGIN) * part.size[2]
    assert floor[5, 2] - positions[5, 2] == pytest.approx(keep - part.size[2] - 0.001, abs=1e-9)
    # The others stand higher than they need: their floors lie below them.
    others = np.arange(B) != 5
    assert np.all(floor[others, 2] < positions[others, 2])


def _to_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Each point's (N, 2) distance to the polyline `path` (M, 2)."""
    a, ab = path[:-1], np.diff(path, axis=0)
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18), 0.0, 1.0)
    gap = rel - t[..., None] * ab
    return np.sqrt((gap * gap).sum(-1)).min(axis=1)


@pytest.fixture(scope="module")
def curve() -> tuple[RunResult, dict[str, Any], Simulation]:
    sim = Simulation(load_run("centipede_curve"))
    result = sim.execute(sim.run.scene.seconds)
    return result, compute_metrics(result.arrays, result.info), sim


def test_the_trunk_follows_the_heads_path_around_the_s_curve(curve: Any) -> None:
    """It arrives; every segment's joint, once the head has passed its place, stays within
    25% of the trunk's width of the path the head traced; and the trunk bends: the largest
    angle between neighbouring segments exceeds 10°."""
    result, metrics, sim = curve
    a = result.arrays
    assert result.status == "arrived", result.reason
    head = a["body_pos"][:, :2]
    joints = a["trunk_pos"][:, 1:, :2]
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(head, axis=0), axis=1))])
    behind = np.linalg.norm(joints[0] - head[0], axis=1)
    width = 2.0 * max(p.size[1] for seg in sim.morphology.segments for p in seg.parts)
    worst = 0.0
    for t in range(0, len(head), 5):
        passed = travelled[t] > behind + 0.01
        if passed.any():
            worst = max(worst, float(_to_path(joints[t, passed], head[: t + 1]).max()))
    assert worst <= 0.25 * width, (worst, width)
    chain = a["trunk_pos"][:, :, :2]
    v = np.diff(chain, axis=1)
    cross = v[:, :-1, 0] * v[:, 1:, 1] - v[:, :-1, 1] * v[:, 1:, 0]
    angle = np.degrees(np.abs(np.arctan2(cross, (v[:, :-1] * v[:, 1:]).sum(-1))))
    assert float(angle[a["walking"]].max()) > 10.0
    assert metrics["gait"]["pattern"] == "metachronal"


def test_a_leg_on_a_segment_that_is_not_there_is_bad_input(tmp_path: Path) -> None:
    """One line naming the file, the field and the reason; the CLI exits 2."""
    text = find_file("centipede", "creatures").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('segment = "t5"', 'segment = "t55"', 1))
    from skitter.cli import main
    from skitter.errors import ConfigError

    with pytest.raises(ConfigError) as caught:
        load_run("centipede_curve", str(bad))
    assert caught.value.field == "legs[4].segment"
    assert "t55" in str(caught.value)
    assert main(["run", "centipede_curve", "--creature", str(bad), "--no-video"]) == 2
