"""Truthful status through solid geometry: feet never step through a support, and a run in
which the dynamic creature ends up inside one ends `penetrated` (exit 1), never `ok`.

The regression case is a 60° ramp built like the packaged slope's 4 cm plate: the feet
once stepped through it onto the ground beneath, the body was dragged after them, and the
run ended `ok`. The same ramp as a thick block made the spider fall: the outcome hung on a
thickness nobody sees.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from skitter.backend import make_backend
from skitter.cli import main
from skitter.config.load import load_run
from skitter.errors import EXIT_FAILED_RUN
from skitter.footholds import find_footholds
from skitter.kinematics import LegChains

DATA = Path(__file__).resolve().parent / "data"
RAMP_DEG = 60.0
RAMP_FOOT_X = 0.3  # the top face meets the ground here
RAMP_LENGTH = 1.2
# The top face of the ramp: a point on it, its normal (toward the creature), its rise.
_A = math.radians(RAMP_DEG)
TOP_POINT = np.array([RAMP_FOOT_X, 0.0, 0.0])
TOP_NORMAL = np.array([-math.sin(_A), 0.0, math.cos(_A)])
TOP_ALONG = np.array([math.cos(_A), 0.0, math.sin(_A)])


def above_top(points: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points above the plane of the ramp's top face."""
    return (points - TOP_POINT) @ TOP_NORMAL


def over_ramp(points: np.ndarray) -> np.ndarray:
    """Points whose foot on the top face's plane lies on the ramp."""
    along = (points - TOP_POINT) @ TOP_ALONG
    return (along >= 0.0) & (along <= RAMP_LENGTH) & (np.abs(points[..., 1]) <= 0.4)


def _run(scene: Path, out: Path) -> tuple[int, dict, dict[str, np.ndarray]]:
    code = main(["run", str(scene), "--no-video", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    with np.load(out / "trajectory.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    return code, metrics, arrays


@pytest.fixture(scope="module")
def ramp_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[int, dict, dict]]:
    base = tmp_path_factory.mktemp("ramps")
    return {kind: _run(DATA / f"slope60_{kind}.toml", base / kind) for kind in ("plate", "block")}


@pytest.mark.parametrize("kind", ["plate", "block"])
def test_steep_ramp_never_ends_ok_under_its_surface(ramp_runs, kind: str) -> None:
    """An `ok` run keeps the dynamic root on the top side of the ramp's top face wherever
    it is over the ramp (by at least half the body height: it walks on the face, not in
    it), and its feet within a foot's radius of the face; any other end is a failure
    status with exit 1 and a reason."""
    code, metrics, arrays = ramp_runs[kind]
    status = metrics["status"]
    assert status in ("ok", "fell", "penetrated"), metrics["reason"]
    if status != "ok":
        assert code == EXIT_FAILED_RUN and metrics["reason"]
        return
    assert code == 0
    root = arrays["body_pos"]
    over = over_ramp(root)
    assert over.sum() > 100  # it did get onto the ramp
    assert above_top(root[over]).min() > 0.025  # body height 0.05
    feet = arrays["foot_pos"].reshape(-1, 3)
    on = over_ramp(feet)
    assert above_top(feet[on]).min() > -0.004 - 0.003  # foot radius, soft contact


@pytest.mark.parametrize("kind", ["plate", "block"])
def test_no_foot_is_planted_beyond_the_ramp_face(ramp_runs, kind: str) -> None:
    """Every anchor a foot is planted on over the ramp lies on its top face (within a
    millimetre), never on the ground beneath a plate or inside a block."""
    _, _, arrays = ramp_runs[kind]
    anchors = arrays["anchor_pos"][arrays["foot_attached"]]
    on = over_ramp(anchors)
    assert on.sum() > 100
    assert np.abs(above_top(anchors[on])).max() < 1e-3


def test_thin_plate_and_thick_block_end_alike(ramp_runs) -> None:
    """The hidden thickness decides nothing: the same status class, the same distance
    within 5% (3 cm)."""
    (_, plate, _), (_, block, _) = ramp_runs["plate"], ramp_runs["block"]
    good = ("ok", "arrived")
    assert (plate["status"] in good) == (block["status"] in good)
    assert plate["distance_m"] == pytest.approx(block["distance_m"], abs=0.03)


def test_a_body_inside_a_box_is_penetrated(tmp_path: Path) -> None:
    """Stood with its cephalothorax inside a crate, the run ends `penetrated` at once,
    exit 1, with its outputs written and a reason naming the part and the support."""
    code, metrics, arrays = _run(DATA / "body_in_crate.toml", tmp_path / "crate")
    assert code == EXIT_FAILED_RUN
    assert metrics["status"] == "penetrated"
    assert "cephalothorax" in metrics["reason"] and "terrain crate" in metrics["reason"]
    assert metrics["sim_seconds"] < 0.05
    assert len(arrays["t"]) >= 1


def test_penetration_depth_is_measured_and_scaled_to_the_part(tmp_path: Path) -> None:
    """The backend's check on a posed creature: its abdomen (half-height 3.2 cm, all of it
    allowed: its centre stays on the slab's side) 4.1 cm into a slab is `penetrated`, depth
    to 0.5 mm; 2.5 cm into it is not, and its depth is measured all the same."""
    run = load_run(str(DATA / "body_in_crate.toml"))
    chains = LegChains.from_config(run.creature)
    abdomen = next(p for p in run.creature.body if p.name == "abdomen")
    bottom = 1.0 + abdomen.pos[2] - abdomen.size[2]  # the abdomen's lowest point, root at 1 m
    for sunk, expect in ((0.041, True), (0.025, False)):
        scene_text = (DATA / "body_in_crate.toml").read_text()
        slab_top = bottom + sunk
        scene_text = scene_text.replace(
            "pos = [0.0, 0.0, 0.035]", f"pos = [{abdomen.pos[0]}, 0.0, {slab_top - 0.03}]"
        ).replace("size = [0.045, 0.035, 0.035]", "size = [0.03, 0.03, 0.03]")
        path = tmp_path / f"slab_{sunk}.toml"
        path.write_text(scene_text)
        posed = load_run(str(path))
        backend = make_backend("mujoco", posed.scene, posed.creature, chains)
        backend.set_creature_pose(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0, 0, 0]), chains.rest)
        found = backend.penetration()
        deepest = backend.deepest_contact(0.0)
        assert deepest is not None
        assert deepest.part == "the abdomen" and deepest.support == "terrain crate"
        assert deepest.depth == pytest.approx(sunk, abs=5e-4)
        assert deepest.threshold == pytest.approx(abdomen.size[2])
        if expect:
            assert found == deepest
            assert "4.1 cm inside terrain crate" in found.reason
        else:
            assert found is None
        backend.close()


def _grid_queries(tilt_deg: float) -> tuple[np.ndarray, ...]:
    """Nominal footholds on the ground before, at and under the ramp, for a body tilted
    `tilt_deg` up the slope, with hips where such a body has them (on the creature's side:
    above the ramp's top face)."""
    a = math.radians(tilt_deg)
    up = np.array([-math.sin(a), 0.0, math.cos(a)])
    forward = np.array([math.cos(a), 0.0, math.sin(a)])
    xs, ys = np.meshgrid(np.linspace(0.1, 0.9, 33), [-0.12, -0.05, 0.05, 0.12])
    nominal = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    hips = nominal - 0.12 * forward + 0.06 * up
    hips[:, 1] *= 0.2
    keep = above_top(hips) > 0.01
    toward = np.zeros_like(nominal)
    toward[:, 1] = -np.sign(nominal[:, 1])
    return nominal[keep], up, toward[keep], hips[keep]


@pytest.mark.parametrize("kind", ["plate", "block"])
def test_footholds_never_lie_beyond_the_surface(kind: str) -> None:
    """Whatever the nominal point (on the ground in front of the ramp, under its plate,
    inside its block) and the body's tilt, every foothold found lies on the creature's side
    of the ramp's top face: never on the ground under the plate, its underside, or inside
    the block."""
    run = load_run(str(DATA / f"slope60_{kind}.toml"))
    backend = make_backend("mujoco", run.scene)
    found_any = 0
    for tilt in (0.0, 30.0, 60.0):
        nominal, up, toward, hips = _grid_queries(tilt)
        holds = find_footholds(
            backend, nominal, up, toward, np.full(len(nominal), np.inf), hips,
            np.full(len(nominal), 0.22), 0.055,
            np.zeros(1, int), None, 0.004,
        )  # fmt: skip
        points = holds.point[holds.found]
        assert above_top(points).min() > -1e-3, tilt
        found_any += int(holds.found.sum())
        assert holds.found.mean() > 0.8
    assert found_any > 100
    backend.close()


def test_footholds_are_never_under_a_table() -> None:
    """A 4 cm slab raised over the ground, hips above it, nominal points on the ground
    under it: the feet stand on the slab's top (never its underside, never the ground
    beneath)."""
    scene = load_run(str(DATA / "body_in_crate.toml")).scene
    table = replace(scene.terrain[0], pos=(0.4, 0.0, 0.05), size=(0.2, 0.3, 0.02))
    backend = make_backend("mujoco", replace(scene, terrain=(table,)))
    xs, ys = np.meshgrid(np.linspace(0.25, 0.55, 13), [-0.1, 0.1])
    nominal = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    hips = nominal + np.array([-0.1, 0.0, 0.12])
    toward = np.zeros_like(nominal)
    toward[:, 1] = -np.sign(nominal[:, 1])
    holds = find_footholds(
        backend, nominal, np.array([0.0, 0.0, 1.0]), toward, np.full(len(nominal), np.inf), hips,
        np.full(len(nominal), 0.22), 0.055, np.zeros(1, int), None, 0.004,
    )  # fmt: skip
    assert holds.found.all()
    assert np.allclose(holds.point[:, 2], 0.07, atol=1e-6)  # the slab's top face
    backend.close()


def test_lengths_read_at_every_scale() -> None:
    from skitter.units import length

    assert length(0.0048) == "4.8 mm"
    assert length(0.16) == "16 cm"
    assert length(1.6) == "1.6 m"
