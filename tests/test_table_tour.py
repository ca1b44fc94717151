"""The `table_tour` scene (issue 12's route for `table`, which stops under the top): along
the floor, up a cylindrical table leg, along the underside of the top, round its -x edge
onto the top, along the top and round its +x edge back onto the underside, to a waypoint
there (`control.over_edges`, pure pursuit with `goal.next_within`, `goal.straight_across`
and `goal.straight_round`; round the slab's edges `control/fold.py`). Every figure is
recomputed from the run folder's trajectory.npz and held against metrics.json."""

from __future__ import annotations

import json
from collections import Counter
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.geometry import quat_up
from support_load import assert_supports_carry_it

UNDERSIDE_Z, TOP_Z = 0.4, 0.43  # the top's underside and its upper face (table_tour.toml)
TOP_X = (-0.49, 1.31)  # the top's extent along x (and y in [-0.75, 0.75])
TOP_Y = 0.75


@pytest.fixture(scope="module")
def table_tour(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    out = tmp_path_factory.mktemp("table_tour") / "table_tour"
    run_scene("table_tour", out=out, video=False)
    return json.loads((out / "metrics.json").read_text()), np.load(out / "trajectory.npz")


def _stood_on(a: Any) -> list[str]:
    """The faces the planted feet stood on, in order: on each sample the face most of them
    stand on, a change recorded when it changes."""
    names = [str(n) for n in a["surface_names"]]
    seq: list[str] = []
    for row, on in zip(a["foot_surface"], a["foot_attached"], strict=True):
        here = row[(row >= 0) & on]
        if len(here) == 0:
            continue
        name = names[Counter(here.tolist()).most_common(1)[0][0]]
        if not seq or seq[-1] != name:
            seq.append(name)
    return seq


def _over_the_top(pos: np.ndarray) -> np.ndarray:
    """Whether each body position lies within the top's extent, seen from above."""
    return (pos[:, 0] > TOP_X[0]) & (pos[:, 0] < TOP_X[1]) & (np.abs(pos[:, 1]) < TOP_Y)


def test_it_tours_the_top_and_arrives_under_it(table_tour: tuple[dict, Any]) -> None:
    """It arrives at the waypoint on the underside, having stood on the floor, the leg, the
    underside, the top (round the -x edge) and the underside again (round the +x edge) in
    that order, and ends upside down under the top, held there."""
    metrics, a = table_tour
    assert metrics["status"] == "arrived", metrics.get("reason")
    assert metrics["path"]["arrived"]
    assert _stood_on(a) == ["ground", "leg", "top:-z", "top:+z", "top:-z"]
    names = [str(n) for n in a["surface_names"]]
    first: dict[str, int] = {}
    for i, row in enumerate(a["foot_surface"]):
        for s in row[row >= 0]:
            first.setdefault(names[s], i)
    assert first["ground"] < first["leg"] < first["top:-z"] < first["top:-x"] < first["top:+z"]
    assert first["top:+z"] < first["top:+x"]
    assert metrics["surfaces_visited"][:6] == [
        "ground", "leg", "top:-z", "top:-x", "top:+z", "top:+x"
    ]  # fmt: skip
    # At the end: under the top (a body height below its underside), near the last
    # waypoint (x = 1.0), every planted foot on the underside.
    end = a["body_pos"][-1]
    assert UNDERSIDE_Z - 0.1 < end[2] < UNDERSIDE_Z
    assert abs(end[0] - 1.0) < 0.1 and abs(end[1]) < 0.1
    planted = a["foot_attached"][-1]
    assert planted.sum() >= 4
    # (within 8 mm: on the longer top one planted foot ends 5.6 mm off the underside)
    assert np.abs(a["foot_pos"][-1][planted][:, 2] - UNDERSIDE_Z).max() < 0.008
    # Never through the slab nor the floor: the body's centre outside the top's box.
    pos = a["body_pos"]
    inside = _over_the_top(pos) & (pos[:, 2] > UNDERSIDE_Z) & (pos[:, 2] < TOP_Z)
    assert not inside.any()
    assert pos[:, 2].min() > 0.0


def test_it_hangs_under_the_top_stands_on_it_and_the_supports_carry_it(
    table_tour: tuple[dict, Any],
) -> None:
    """The issue's figures: for at least 2 s the body's up within 30° of -z under the top,
    for at least 1 s within 30° of +z on it; the supports' force along up over the weight
    (every support, the foot constraints under the top included) in [0.9, 1.1] over the
    walk; feet held (median slip < 2 mm)."""
    metrics, a = table_tour
    up = quat_up(a["body_quat"])
    pos = a["body_pos"]
    dt = float(a["control_dt"])
    cos30 = np.cos(np.radians(30.0))
    over = _over_the_top(pos)
    under = (up[:, 2] < -cos30) & (pos[:, 2] > UNDERSIDE_Z - 0.15) & (pos[:, 2] < UNDERSIDE_Z)
    assert (under & over).sum() * dt >= 2.0, (under & over).sum() * dt
    on_top = (up[:, 2] > cos30) & (pos[:, 2] > TOP_Z) & (pos[:, 2] < TOP_Z + 0.15)
    assert (on_top & over).sum() * dt >= 1.0, (on_top & over).sum() * dt
    # Under the top twice: before the -x edge and after the +x edge, the top between.
    first_top = int(np.argmax(on_top & over))
    assert (under & over)[:first_top].sum() * dt >= 1.0
    assert (under & over)[first_top:].sum() * dt >= 0.5
    assert_supports_carry_it("table_tour", metrics, a)
    # Up turned through the two concave edges (180°), round the two slab edges (360°),
    # and more (measured: 577°, as it rolls to and fro on the round leg).
    assert metrics["up_turn_deg"] > 450.0
    # The edge watch may stop the walk at an edge, but never for good: every stop resumes.
    actions = [e["action"] for e in metrics["events"] if e["kind"] == "edge"]
    assert actions.count("stop") == actions.count("resume")
