"""The `table` scene (issue 12): along the floor, up a cylindrical table leg and along the
underside of the top to a waypoint (`control.over_edges`, pure pursuit with
`goal.next_within` and `goal.straight_across`). Every figure is recomputed from the run
folder's trajectory.npz and held against metrics.json."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.geometry import quat_up
from support_load import assert_supports_carry_it

UNDERSIDE_Z = 0.4  # the top's underside (table.toml)
TOP_X = (-0.19, 1.31)  # the top's extent along x and y (about y = 0)


@pytest.fixture(scope="module")
def table(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    out = tmp_path_factory.mktemp("table") / "table"
    run_scene("table", out=out, video=False)
    return json.loads((out / "metrics.json").read_text()), np.load(out / "trajectory.npz")


def test_table_arrives_under_the_top(table: tuple[dict, Any]) -> None:
    """It arrives at the waypoint on the underside, having stood on the floor, the leg and
    the underside in that order, and ends upside down under the top, held there."""
    metrics, a = table
    assert metrics["status"] == "arrived", metrics.get("reason")
    assert metrics["path"]["arrived"]
    names = [str(n) for n in a["surface_names"]]
    first = {}
    for i, row in enumerate(a["foot_surface"]):
        for s in row[row >= 0]:
            first.setdefault(names[s], i)
    assert first["ground"] < first["leg"] < first["top:-z"]
    assert metrics["surfaces_visited"][:3] == ["ground", "leg", "top:-z"]
    # At the end: under the top (a body height below its underside), near the last
    # waypoint (x = -0.05), every planted foot on the underside.
    end = a["body_pos"][-1]
    assert UNDERSIDE_Z - 0.1 < end[2] < UNDERSIDE_Z
    assert abs(end[0] + 0.05) < 0.1 and abs(end[1]) < 0.1
    planted = a["foot_attached"][-1]
    assert planted.sum() >= 4
    assert np.abs(a["foot_pos"][-1][planted][:, 2] - UNDERSIDE_Z).max() < 0.005


def test_table_hangs_under_the_top_and_the_supports_carry_it(table: tuple[dict, Any]) -> None:
    """The issue's figures: for at least 2 s the body's up within 30° of -z under the top;
    the supports' force along up over the weight (every support, the foot constraints
    under the top included) in [0.9, 1.1] over the walk; feet held (median slip < 2 mm)."""
    metrics, a = table
    up = quat_up(a["body_quat"])
    pos = a["body_pos"]
    dt = float(a["control_dt"])
    under = (up @ np.array([0.0, 0.0, -1.0]) > np.cos(np.radians(30.0))) & (
        (pos[:, 2] > UNDERSIDE_Z - 0.15) & (pos[:, 2] < UNDERSIDE_Z)
    )
    under &= (pos[:, 0] > TOP_X[0]) & (pos[:, 0] < TOP_X[1])
    assert under.sum() * dt >= 2.0, under.sum() * dt
    assert_supports_carry_it("table", metrics, a)
    # It climbed: up turned through the two edges, 180°, and more (measured: 215°, as it
    # rolls to and fro on the round leg).
    assert metrics["up_turn_deg"] > 150.0
