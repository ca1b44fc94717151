"""The `branch_around` scene (issue 12): out along a bending branch on its top, then
sideways, rolling round it (`control.over_edges`) onto its underside and on round onto its
top again. Every figure is recomputed from the run folder's trajectory.npz and held
against metrics.json."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.geometry import quat_up


@pytest.fixture(scope="module")
def around(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    out = tmp_path_factory.mktemp("branch_around") / "branch_around"
    run_scene("branch_around", out=out, video=False)
    return json.loads((out / "metrics.json").read_text()), np.load(out / "trajectory.npz")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The [start, end) rows of each run of True in `mask`."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True))


def test_goes_under_the_branch_and_back_on_top(around: tuple[dict, Any]) -> None:
    """Status ok; its up below the horizontal (under the branch) for over a second at a
    stretch, and after that within 30° of +z again (on top) for over half a second; its
    feet on the branch's segments only, held (median slip under 2 mm); the supports carry
    its weight (0.9-1.1)."""
    metrics, a = around
    assert metrics["status"] == "ok", metrics.get("reason")
    up = quat_up(a["body_quat"])
    dt = float(a["control_dt"])
    under = [(s, e) for s, e in _runs(up[:, 2] < 0.0) if (e - s) * dt > 1.0]
    assert under, "never under the branch for a second"
    end_under = under[0][1]
    on_top = up[end_under:, 2] > np.cos(np.radians(30.0))
    assert on_top.sum() * dt > 0.5
    # It rolled right round: the up's angle about the branch (x) turned through 360°.
    roll = np.degrees(np.unwrap(np.arctan2(-up[:, 1], up[:, 2])))
    assert abs(roll[-1] - roll[0]) > 300.0
    # On the branch, not the ground or the trunk: every foothold on a branch segment.
    names = [str(n) for n in a["surface_names"]]
    touched = {names[s] for s in a["foot_surface"][a["foot_surface"] >= 0]}
    assert touched and all(n.startswith("branch") for n in touched), touched
    on = a["foot_attached"]
    gap = np.linalg.norm(a["foot_pos"] - a["anchor_pos"], axis=-1)
    assert float(np.median(gap[on])) < 0.002
    assert 0.9 <= metrics["weight_support_ratio"] <= 1.1
    assert a["body_pos"][:, 2].min() > 0.3  # never fell toward the ground


def test_the_tip_deflects_while_the_spider_is_out_on_it(around: tuple[dict, Any]) -> None:
    """The branch's tip (the middle of its last segment) stands lower while the spider is
    out on the branch (past 0.4 m) than the branch settled without it: by over a
    centimetre (measured: 1.9 cm); and it was walked out there (body past x = 0.4)."""
    metrics, a = around
    out = a["body_pos"][:, 0] > 0.4
    assert out.sum() * float(a["control_dt"]) > 5.0
    tip_rest = a["support_rest_pos"][-1, 2]
    tip = a["support_pos"][out, -1, 2]
    assert tip_rest - tip.min() > 0.01
    assert tip_rest - np.median(tip) > 0.005
    assert metrics["support_sag_m"]["loaded_max"] > 0.1
