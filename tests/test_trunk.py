"""An articulated trunk: segments behind the root follow its path (the ant's waist and
gaster). Figures are recomputed from the recorded `trunk_pos`."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from skitter.config.load import load_run, parse_overrides
from skitter.errors import ConfigError
from skitter.geometry import quat_to_matrix
from skitter.metrics import compute_metrics
from skitter.simulation import RunResult, Simulation
from skitter.steering import polyline_distance

Run = tuple[RunResult, dict[str, Any], Simulation]


def _run(
    scene: str, *overrides: str, creature: str | None = "ant", seconds: float | None = None
) -> Run:
    sim = Simulation(load_run(scene, creature, overrides=parse_overrides(list(overrides))))
    result = sim.execute(seconds if seconds is not None else sim.run.scene.seconds)
    return result, compute_metrics(result.arrays, result.info), sim


@pytest.fixture(scope="module")
def square() -> Run:
    return _run("square")


def test_the_trunk_is_recorded_segment_by_segment(square: Run) -> None:
    """trunk_pos (T, B, 3): the root, then each segment's joint; named by trunk_names."""
    result, _, sim = square
    a = result.arrays
    assert list(a["trunk_names"]) == ["mesosoma", "waist", "gaster"]
    assert a["trunk_pos"].shape == (len(a["t"]), 3, 3)
    assert np.array_equal(a["trunk_pos"][:, 0], a["body_pos"])
    assert sim.backend.creature_mass == pytest.approx(sim.morphology.total_mass, rel=1e-9)


def test_the_segments_follow_the_roots_path_and_bend(square: Run) -> None:
    """Around the square (status arrived), each segment's joint stays within 25% of the
    body's width of the path the root traced (once the root has walked further than the
    trunk is long), and the gaster bends against the waist by more than 5° in the turns."""
    result, _, sim = square
    assert result.status == "arrived", result.reason
    tp = result.arrays["trunk_pos"]
    path = tp[:, 0]
    walked = np.concatenate(
        [[0.0], np.cumsum(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1))]
    )
    width = 2.0 * max(p.size[1] for seg in sim.morphology.segments for p in seg.parts)
    ticks = np.nonzero(walked > 0.05)[0]
    for k in (1, 2):
        off = [polyline_distance(tp[i, k], path[: i + 1])[0] for i in ticks]
        assert max(off) < 0.25 * width, (k, max(off), width)
    waist = tp[:, 0, :2] - tp[:, 1, :2]
    gaster = tp[:, 1, :2] - tp[:, 2, :2]
    cos = (waist * gaster).sum(axis=1) / (
        np.linalg.norm(waist, axis=1) * np.linalg.norm(gaster, axis=1)
    )
    assert float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max()) > 5.0


def test_the_segments_copies_turn_as_their_reference(square: Run) -> None:
    """The kinematic copy's segment turns (kernels/display.py `frame_quats`) are
    `geometry.matrix_to_quat` of their frames to within rounding (1e-12), unit and w >= 0,
    on the frames the segments have at the end of the square."""
    _, _, sim = square
    trunk = sim.controller.trunk
    _, quats = trunk.copy_poses()
    reference = trunk.copy_quats_reference()
    assert quats.shape == reference.shape == (2, 4)
    assert np.abs(quats - reference).max() < 1e-12
    assert np.allclose(np.linalg.norm(quats, axis=1), 1.0) and (quats[:, 0] >= 0.0).all()
    assert np.allclose(quat_to_matrix(quats), trunk.rot, atol=1e-9)


def test_walking_backward_the_trunk_stays_behind() -> None:
    """Backing up for 3 s, the segments stay behind the root in its frame (they retrace
    the track instead of folding over it)."""
    result, _, _ = _run("flat", "command.forward=-0.1", seconds=3.0)
    a = result.arrays
    assert result.status == "ok", result.reason
    R = quat_to_matrix(a["body_quat"])
    for k in (1, 2):
        rel = np.einsum("tji,tj->ti", R, a["trunk_pos"][:, k] - a["trunk_pos"][:, 0])
        assert float(rel[:, 0].max()) < -0.01, k


def test_a_rigid_trunk_records_one_segment() -> None:
    result, _, _ = _run("flat", creature=None, seconds=0.5)
    assert result.arrays["trunk_pos"].shape[1:] == (1, 3)


def _edited(tmp_path, body: dict[int, str] | None = None, segments: Any = None) -> str:
    """The packaged ant with parts moved to other segments (`body`: index -> segment) or
    other `segments`, written to a file."""
    from dataclasses import replace

    from skitter.config.creature import BodySegment
    from skitter.config.dump import dump_toml

    ant = load_run("flat", "ant").creature
    parts = tuple(
        replace(p, segment=(body or {}).get(i, p.segment)) for i, p in enumerate(ant.body)
    )
    segs = ant.segments if segments is None else tuple(BodySegment(**x) for x in segments)
    path = tmp_path / "ant.toml"
    path.write_text(dump_toml(replace(ant, body=parts, segments=segs)))
    return str(path)


WAIST = {"name": "waist", "attach": (-0.025, 0.0, 0.0)}
GASTER = {"name": "gaster", "attach": (-0.012, 0.0, 0.0)}


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        ({"body": {0: "waist"}}, "body[0].segment"),
        ({"body": {2: "tail"}}, "body[2].segment"),
        ({"segments": [{**WAIST, "attach": (0.01, 0.0, 0.0)}, GASTER]}, "segments[0].attach"),
        (
            {"segments": [WAIST, GASTER, {"name": "sting", "attach": (-0.01, 0.0, 0.0)}]},
            "segments[2]",
        ),
        ({"segments": [WAIST, WAIST]}, "segments"),
    ],
)
def test_bad_segments_are_refused(edit: dict[str, Any], field: str, tmp_path) -> None:
    with pytest.raises(ConfigError) as err:
        load_run("flat", _edited(tmp_path, **edit))
    assert err.value.field.startswith(field), str(err.value)
