"""Surface transitions (`control.over_edges`, control/landing.py): walking a command from
the floor into a vertical wall, the spider plants its front feet on the wall, turns its up
through the 90° concave edge and climbs (`floor_wall`). Every figure is recomputed from
the run folder's trajectory.npz and held against metrics.json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.config.load import load_run
from skitter.geometry import quat_up
from skitter.kinematics import LegChains


def _run(out: Path, scene: str) -> tuple[dict, Any]:
    run_scene(scene, out=out, video=False)
    metrics = json.loads((out / "metrics.json").read_text())
    return metrics, np.load(out / "trajectory.npz")


@pytest.fixture(scope="module")
def floor_wall(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    return _run(tmp_path_factory.mktemp("transitions") / "floor_wall", "floor_wall")


def _ups(a: Any) -> np.ndarray:
    return np.array([quat_up(q) for q in a["body_quat"]])


def _visited(a: Any) -> list[str]:
    """The surfaces the feet touched, in the order they first touched them."""
    surface, names = a["foot_surface"], a["surface_names"]
    seen: list[str] = []
    for row in surface:
        for s in row[row >= 0]:
            name = str(names[s])
            if name not in seen:
                seen.append(name)
    return seen


def _median_slip(a: Any) -> float:
    on = a["foot_attached"]
    gap = np.linalg.norm(a["foot_pos"] - a["anchor_pos"], axis=-1)
    return float(np.median(gap[on]))


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(u @ v, -1.0, 1.0))))


def _joint_limits(scene: str) -> np.ndarray:
    """(L, J, 2) radians, the legs' joint limits as the engine model has them."""
    run = load_run(scene)
    return LegChains.from_config(run.creature).limits


def test_floor_to_wall_turns_up_through_the_edge_and_climbs(floor_wall: tuple[dict, Any]) -> None:
    metrics, a = floor_wall
    assert metrics["status"] == "ok"
    # The feet touched the floor, then the wall's face, and nothing else.
    assert _visited(a) == ["ground", "wall:-x"] == metrics["surfaces_visited"]
    up = _ups(a)
    # It ends on the wall, its up the face's normal within 15°, well up it (the face is
    # x = 0.5, 1.2 m tall; it starts on the floor at x = 0.1).
    assert _angle_deg(up[-1], np.array([-1.0, 0.0, 0.0])) < 15.0
    assert a["body_pos"][-1, 2] > 0.5
    assert 0.4 < a["body_pos"][-1, 0] < 0.5
    feet = a["foot_pos"][-1][a["foot_attached"][-1]]
    assert len(feet) >= 4 and np.abs(feet[:, 0] - 0.5).max() < 0.003  # on the face
    # Up turned once through 90°, smoothly: no flip (at most 25° in any 0.1 s), no roll
    # off the walking plane (the up's sideways part under 0.3).
    assert abs(metrics["up_turn_deg"] - 90.0) < 15.0
    turn = np.degrees(np.arccos(np.clip((up[10:] * up[:-10]).sum(axis=1), -1.0, 1.0)))
    assert turn.max() < 25.0
    assert np.abs(up[:, 1]).max() < 0.3
    # Never fell off: the body stays in front of the wall, and the feet held.
    assert a["body_pos"][:, 2].min() > 0.03
    slip = _median_slip(a)
    assert slip < 0.002
    assert slip == pytest.approx(metrics["foot_slip_m"]["median"], rel=1e-9)
    assert sum(metrics["footholds_missed"].values()) == 0
    assert not [e for e in metrics["events"] if e["kind"] == "edge"]


def test_floor_to_wall_legs_stay_within_their_joint_limits(
    floor_wall: tuple[dict, Any],
) -> None:
    _, a = floor_wall
    limits = _joint_limits("floor_wall")
    q = a["kin_q"]
    real = np.isfinite(q)
    lo = np.broadcast_to(limits[None, ..., 0], q.shape)
    hi = np.broadcast_to(limits[None, ..., 1], q.shape)
    assert (q[real] >= lo[real] - 1e-6).all() and (q[real] <= hi[real] + 1e-6).all()
    # ...and the dynamic joints follow them within a few degrees past the limits.
    dq = a["q"]
    assert (dq[real] >= lo[real] - 0.1).all() and (dq[real] <= hi[real] + 0.1).all()
