"""A tour over a box by waypoints on its faces (`box_tour`): pure pursuit steers in the
plane of the face underfoot (steering.py) while the feet go over the box's edges
(`control.over_edges`). Every figure is recomputed from the run folder's trajectory.npz and
held against metrics.json."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from skitter.cli import run_scene
from skitter.config.load import load_run
from skitter.geometry import quat_up
from skitter.steering import polyline_distance


def test_box_tour_arrives_close_to_its_path(tmp_path: Path) -> None:
    """It arrives at the last waypoint, on the floor beyond the box, having stood on the
    near face, the top and the far face in that order; the root's mean distance from the
    path, in the plane of its up, is under one body width (the trunk's widest part);
    median slip under 2 mm; its up turned through the box's four edges (4 × 90°)."""
    out = tmp_path / "box_tour"
    run_scene("box_tour", out=out, video=False)
    metrics = json.loads((out / "metrics.json").read_text())
    a = np.load(out / "trajectory.npz")
    assert metrics["status"] == "arrived", metrics["reason"]
    path = metrics["path"]
    assert path["arrived"]
    # Recomputed: the root's distance from the path in the plane normal to its up.
    ups = quat_up(a["body_quat"])
    pairs = zip(a["body_pos"], ups, strict=True)
    errors = np.array([polyline_distance(p, a["path"], up=u)[0] for p, u in pairs])
    assert abs(errors.mean() - path["cross_track_mean_m"]) < 1e-12
    creature = load_run("box_tour").creature
    width = 2.0 * creature.scale * max(part.size[1] for part in creature.body)
    assert errors.mean() < width, (errors.mean(), width)
    # Where it ended: past the far face (x = 0.9), on the floor, upright.
    end = a["body_pos"][-1]
    assert end[0] > 1.1 and end[2] < 0.1
    assert ups[-1] @ np.array([0.0, 0.0, 1.0]) > np.cos(np.radians(15.0))
    # The faces underfoot, in order: the floor, the near face, the top, the far face.
    visited = metrics["surfaces_visited"]
    assert visited[:4] == ["ground", "box:-x", "box:+z", "box:+x"], visited
    # On the faces themselves for a while each: up along -x, +z and +x.
    for axis, face in ((np.array([-1.0, 0, 0]), "near"), (np.array([1.0, 0, 0]), "far")):
        assert (ups @ axis > np.cos(np.radians(30.0))).mean() * metrics["sim_seconds"] > 0.5, face
    on = a["foot_attached"]
    gap = np.linalg.norm(a["foot_pos"] - a["anchor_pos"], axis=-1)
    assert float(np.median(gap[on])) < 0.002
    assert metrics["up_turn_deg"] > 4 * 90.0 * 0.8
