"""Edge awareness (control/edge.py): at the far landing's end of the bridge the spider stops
with its feet planted on the landing (`control.at_edge = "stop"`), or turns back ("turn");
either is an event in metrics.json. Measured from the run folder's arrays."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.config.load import load_run, parse_overrides


def _run(out: Path, *overrides: str, seconds: float | None = None) -> tuple[dict, Any]:
    run_scene("edge_stop", seconds=seconds, out=out, video=False,
              overrides=parse_overrides(list(overrides)))  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    return metrics, np.load(out / "trajectory.npz")


@pytest.fixture(scope="module")
def stopped(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    return _run(tmp_path_factory.mktemp("edge") / "stop")


@pytest.fixture(scope="module")
def turned(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    return _run(tmp_path_factory.mktemp("edge") / "turn", 'control.at_edge="turn"', seconds=18.0)


def test_it_stops_at_the_drop_with_its_feet_on_the_landing(stopped: tuple[dict, Any]) -> None:
    metrics, a = stopped
    run = load_run("edge_stop")
    bridge = run.scene.bridge
    assert bridge is not None
    assert metrics["status"] == "ok"
    edges = [e for e in metrics["events"] if e["kind"] == "edge"]
    assert [e["action"] for e in edges] == ["stop"]
    t, x = a["t"], a["body_pos"][:, 0]
    # It stopped on the far landing, and stands: under 5 mm moved in the last 3 s.
    late = t >= t[-1] - 3.0
    assert np.ptp(x[late]) < 0.005
    assert edges[0]["t"] < t[-1] - 3.0
    # Every foot on the landing at the end: none lower than its top less a foot radius,
    # and all planted.
    feet = a["foot_pos"][-1]
    assert feet[:, 2].min() >= bridge.height - run.creature.foot_radius
    assert a["foot_attached"][-1].all()
    # ...and it walked the bridge to get there: past the far post's edge, from the first
    # landing over the boards in their order to the second.
    assert x[-1] > x[0] + 1.3
    seen = metrics["surfaces_visited"]
    assert seen[0] == "landing_a:+z" and "landing_b:+z" in seen
    boards = [int(s[5:].split(":")[0]) for s in seen if s.startswith("board")]
    firsts = [boards.index(k) for k in range(bridge.boards)]
    assert firsts == sorted(firsts)
    assert seen.index("landing_b:+z") > seen.index(f"board{bridge.boards - 1}:+z")


def test_turning_back_walks_it_toward_the_start(turned: tuple[dict, Any]) -> None:
    metrics, a = turned
    assert metrics["status"] == "ok"
    assert [e["action"] for e in metrics["events"] if e["kind"] == "edge"] == ["turn"]
    walk_dir = a["walk_dir"]
    t, pos = a["t"], a["body_pos"]
    # It faces back the way it came and, over the last 2 s, walks that way at over
    # half its commanded 0.2 m/s.
    assert a["kin_forward"][-1] @ walk_dir < -0.9
    late = t >= t[-1] - 2.0
    back = -(pos[late][-1] - pos[late][0]) @ walk_dir / (t[late][-1] - t[late][0])
    assert back > 0.1


def test_the_wall_climb_run_on_stops_below_the_top(tmp_path: Path) -> None:
    """The `wall` scene run past its 8 s reaches the wall's top edge, where it used to
    flail and fall (1.47 m at 11.9 s): now it stops there, every foot planted on the face
    below the top (1.8 m), and stands."""
    run_scene("wall", seconds=13.0, out=tmp_path / "wall", video=False)
    metrics = json.loads((tmp_path / "wall" / "metrics.json").read_text())
    a = np.load(tmp_path / "wall" / "trajectory.npz")
    assert metrics["status"] == "ok"
    assert [e["action"] for e in metrics["events"] if e["kind"] == "edge"] == ["stop"]
    assert metrics["surfaces_visited"] == ["wall:-x"]
    feet = a["foot_pos"][-1]
    assert a["foot_attached"][-1].all() and feet[:, 2].max() < 1.8
    assert np.abs(feet[:, 0] - 0.5).max() < 0.002  # on the face (x = 0.5), not off it
    late = a["t"] >= a["t"][-1] - 2.0
    assert np.ptp(a["body_pos"][late], axis=0).max() < 0.002
    assert a["body_pos"][-1, 2] > 1.5  # it climbed to the top first
