"""The `table_edge` scene (issue 12, "go anywhere"): from a table's top over its convex
edge, round the 3 cm edge face, onto the underside, and along it upside down
(`control.over_edges`; feet on opposite faces at once set up from the faces,
`HybridController._fold`). Every figure is recomputed from the run folder's
trajectory.npz and held against metrics.json."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.geometry import quat_up
from support_load import assert_supports_carry_it

TOP_Z, UNDERSIDE_Z = 0.43, 0.4  # the top's upper face and its underside (table_edge.toml)
TOP_X = (-0.19, 1.31)  # the top's extent along x and y (about y = 0)


@pytest.fixture(scope="module")
def table_edge(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    out = tmp_path_factory.mktemp("table_edge") / "table_edge"
    run_scene("table_edge", out=out, video=False)
    return json.loads((out / "metrics.json").read_text()), np.load(out / "trajectory.npz")


def _first_touch(a: Any) -> dict[str, int]:
    names = [str(n) for n in a["surface_names"]]
    first: dict[str, int] = {}
    for i, row in enumerate(a["foot_surface"]):
        for s in row[row >= 0]:
            first.setdefault(names[s], i)
    return first


def test_from_the_top_over_the_edge_onto_the_underside(table_edge: tuple[dict, Any]) -> None:
    """It stands on the top, its feet touch the edge face and then the underside, and it
    ends upside down under the top, a body height below it, every planted foot on the
    underside; status ok, nothing penetrated, it did not fall."""
    metrics, a = table_edge
    assert metrics["status"] == "ok", metrics.get("reason")
    first = _first_touch(a)
    assert first["top:+z"] == 0
    assert first["top:+z"] < first["top:+x"] < first["top:-z"]
    up = quat_up(a["body_quat"])
    pos = a["body_pos"]
    # It starts upright on the top, a body height above it.
    assert up[0] @ np.array([0.0, 0.0, 1.0]) > np.cos(np.radians(5.0))
    assert TOP_Z < pos[0, 2] < TOP_Z + 0.1
    # It ends under the top, upside down, within the top's extent, walked back along it.
    assert up[-1] @ np.array([0.0, 0.0, -1.0]) > np.cos(np.radians(15.0))
    assert UNDERSIDE_Z - 0.1 < pos[-1, 2] < UNDERSIDE_Z
    assert TOP_X[0] < pos[-1, 0] < 1.0
    planted = a["foot_attached"][-1]
    assert planted.sum() >= 4
    assert np.abs(a["foot_pos"][-1][planted][:, 2] - UNDERSIDE_Z).max() < 0.005


def test_it_hangs_under_the_top_and_the_supports_carry_it(table_edge: tuple[dict, Any]) -> None:
    """The issue's figures: the body's up within 30° of -z under the top for at least 2 s;
    the supports' force along up over the weight in [0.9, 1.1] over the walk; the feet
    held (median slip under 2 mm)."""
    metrics, a = table_edge
    up = quat_up(a["body_quat"])
    pos = a["body_pos"]
    dt = float(a["control_dt"])
    under = (up @ np.array([0.0, 0.0, -1.0]) > np.cos(np.radians(30.0))) & (
        (pos[:, 2] > UNDERSIDE_Z - 0.15) & (pos[:, 2] < UNDERSIDE_Z)
    )
    under &= (pos[:, 0] > TOP_X[0]) & (pos[:, 0] < TOP_X[1])
    assert under.sum() * dt >= 2.0, under.sum() * dt
    assert_supports_carry_it("table_edge", metrics, a)
    # Up turned over the edge: 180° from the top to the underside, and a little more.
    assert metrics["up_turn_deg"] > 150.0
