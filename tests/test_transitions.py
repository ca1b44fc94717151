"""Surface transitions (`control.over_edges`, control/landing.py): walking a command from
the floor into a vertical wall, the spider plants its front feet on the wall, turns its up
through the 90° concave edge and climbs (`floor_wall`), and on up onto a ceiling, walking
upside down under it (`wall_ceiling`); over a block, it goes up its near
face, over the convex top edge, along the top, over the far edge, down the far face and
onto the floor again (`wall_over`); at a real drop, the end of a 1 cm plate with no face
around its edge within reach, it still stops or turns back (`tests/data/plate_drop.toml`).
Every figure is recomputed from the run folder's trajectory.npz and held against
metrics.json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.config.load import load_run, parse_overrides
from skitter.geometry import quat_up
from skitter.kinematics import LegChains

PLATE = Path(__file__).parent / "data" / "plate_drop.toml"


def _run(out: Path, scene: str, *overrides: str, seconds: float | None = None) -> tuple[dict, Any]:
    run_scene(scene, seconds=seconds, out=out, video=False,
              overrides=parse_overrides(list(overrides)))  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    return metrics, np.load(out / "trajectory.npz")


@pytest.fixture(scope="module")
def floor_wall(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    return _run(tmp_path_factory.mktemp("transitions") / "floor_wall", "floor_wall")


@pytest.fixture(scope="module")
def wall_ceiling(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    return _run(tmp_path_factory.mktemp("transitions") / "wall_ceiling", "wall_ceiling")


@pytest.fixture(scope="module")
def wall_over(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Any]:
    return _run(tmp_path_factory.mktemp("transitions") / "wall_over", "wall_over")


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


def test_floor_to_wall_to_ceiling_ends_upside_down(wall_ceiling: tuple[dict, Any]) -> None:
    """Two concave edges: the floor onto the wall (its face x = 0.5), the wall onto the
    ceiling (its underside z = 0.8); it ends walking upside down under the ceiling, back
    over where it started, its weight on the supports throughout."""
    metrics, a = wall_ceiling
    assert metrics["status"] == "ok"
    assert _visited(a) == ["ground", "wall:-x", "ceiling:-z"] == metrics["surfaces_visited"]
    up = _ups(a)
    down = np.array([0.0, 0.0, -1.0])
    # Under the ceiling: up within 30° of -z for over 2 s, within 15° at the end, the body
    # a body height below it, walked back past x = 0.1 along it, every planted foot on it.
    under = (up @ down > np.cos(np.radians(30.0))) & (a["body_pos"][:, 2] > 0.7)
    assert under.sum() * float(a["control_dt"]) > 2.0
    assert _angle_deg(up[-1], down) < 15.0
    assert 0.7 < a["body_pos"][-1, 2] < 0.8 and a["body_pos"][-1, 0] < 0.1
    planted = a["foot_attached"][-1]
    assert planted.sum() >= 4
    assert np.abs(a["foot_pos"][-1][planted][:, 2] - 0.8).max() < 0.003
    # Up turned through 180° in two edges, smoothly; the supports carried the weight
    # (foot constraints under the ceiling included: 0.9-1.1 of it over the walk).
    assert abs(metrics["up_turn_deg"] - 180.0) < 25.0
    turn = np.degrees(np.arccos(np.clip((up[10:] * up[:-10]).sum(axis=1), -1.0, 1.0)))
    assert turn.max() < 25.0 and np.abs(up[:, 1]).max() < 0.3
    assert 0.9 <= metrics["weight_support_ratio"] <= 1.1
    slip = _median_slip(a)
    assert slip < 0.002
    assert slip == pytest.approx(metrics["foot_slip_m"]["median"], rel=1e-9)
    assert sum(metrics["footholds_missed"].values()) == 0


def _first_touch(a: Any, name: str) -> int:
    """The first sample at which a planted foot stands on surface `name`, -1 if none."""
    names = [str(n) for n in a["surface_names"]]
    rows = np.nonzero((a["foot_surface"] == names.index(name)).any(axis=1))[0]
    return int(rows[0]) if len(rows) else -1


def test_over_the_block_and_down_to_the_floor(wall_over: tuple[dict, Any]) -> None:
    """The issue's figures for `wall_over`: status ok; the feet visit the near face, the
    top and the far face, then the floor; the final up within 15° of +z on the floor
    beyond the block; median slip under 2 mm; no fall."""
    metrics, a = wall_over
    assert metrics["status"] == "ok"
    seen = _visited(a)
    assert seen == metrics["surfaces_visited"]
    assert seen == ["ground", "block:-x", "block:+z", "block:+x"]
    near, top, far = (_first_touch(a, s) for s in ("block:-x", "block:+z", "block:+x"))
    assert 0 < near < top < far
    # ...then the floor: beyond the far face (x = 0.9), after the far face was touched.
    ground = names_index(a, "ground")
    after = (a["foot_surface"][far:] == ground) & (a["anchor_pos"][far:, :, 0] > 0.9)
    assert after.any()
    # It ends on the floor beyond the block, upright, every planted foot on the floor.
    up = _ups(a)
    assert _angle_deg(up[-1], np.array([0.0, 0.0, 1.0])) < 15.0
    assert a["body_pos"][-1, 0] > 1.1 and a["body_pos"][-1, 2] < 0.1
    planted = a["foot_attached"][-1]
    assert planted.sum() >= 4 and (a["foot_surface"][-1][planted] == ground).all()
    # It stood on each face on the way: on the near face (up along -x), on the top (up
    # along +z, the body above the top at 0.5 m) and on the far face (up along +x), each
    # for over a second; up turned through four 90° edges, smoothly (no flip: at most 30°
    # in any 0.1 s, and its sideways part under 0.3).
    c20 = np.cos(np.radians(20.0))
    for axis, where in ((np.array([-1.0, 0, 0]), None), (np.array([0, 0, 1.0]), 0.5),
                        (np.array([1.0, 0, 0]), None)):  # fmt: skip
        on = up @ axis > c20
        if where is not None:
            on &= a["body_pos"][:, 2] > where
        assert on.sum() * float(a["control_dt"]) > 1.0, axis
    assert abs(metrics["up_turn_deg"] - 360.0) < 45.0
    turn = np.degrees(np.arccos(np.clip((up[10:] * up[:-10]).sum(axis=1), -1.0, 1.0)))
    assert turn.max() < 30.0
    assert np.abs(up[:, 1]).max() < 0.3
    # No fall: the feet held (slip), the body never dropped to the floor, nothing missed.
    slip = _median_slip(a)
    assert slip < 0.002
    assert slip == pytest.approx(metrics["foot_slip_m"]["median"], rel=1e-9)
    assert a["body_pos"][:, 2].min() > 0.03
    assert sum(metrics["footholds_missed"].values()) == 0
    assert not [e for e in metrics["events"] if e["kind"] == "edge"]


def names_index(a: Any, name: str) -> int:
    return [str(n) for n in a["surface_names"]].index(name)


@pytest.mark.parametrize("scene", ["floor_wall", "wall_ceiling", "wall_over"])
def test_legs_stay_within_their_joint_limits(scene: str, request: pytest.FixtureRequest) -> None:
    _, a = request.getfixturevalue(scene)
    limits = _joint_limits(scene)
    # The kinematic legs (the displayed model, posed by the IK, which clamps) never leave
    # their joint limits, reaching around an edge or not...
    q = a["kin_q"]
    real = np.isfinite(q)
    lo = np.broadcast_to(limits[None, ..., 0], q.shape)
    hi = np.broadcast_to(limits[None, ..., 1], q.shape)
    assert (q[real] >= lo[real] - 1e-6).all() and (q[real] <= hi[real] + 1e-6).all()
    # ...and the dynamic joints, driven toward them and held by the engine's soft limits,
    # follow: past a limit by more than 2° in under 0.5% of the samples (measured: 0.09%
    # on wall_over, 0.02% on floor_wall, none on flat ground), never by more than 25°
    # (measured: 20° at the first top edge of wall_over, a foot pressed on the edge; 7° on
    # floor_wall; 1.5° on flat ground).
    over = np.maximum(a["q"] - hi, lo - a["q"])[real]
    assert (over > np.radians(2.0)).mean() < 0.005
    assert over.max() < np.radians(25.0)


def test_a_real_drop_still_stops_it_over_edges(tmp_path: Path) -> None:
    """With `over_edges` the spider walks off the end of a thin raised plate only as far
    as the edge: no face continues around it within reach (its end face is 1 cm, the rays
    around start 2.75 cm and more below the plane), so it is a drop and the walk stops
    there, the body on the plate, standing; with `at_edge = "turn"` it walks back."""
    metrics, a = _run(tmp_path / "stop", str(PLATE))
    assert metrics["status"] == "ok"
    edges = [e for e in metrics["events"] if e["kind"] == "edge"]
    assert [e["action"] for e in edges] == ["stop"]
    t, pos = a["t"], a["body_pos"]
    late = t >= t[-1] - 1.5
    assert edges[0]["t"] < t[-1] - 1.5
    assert np.ptp(pos[late][:, :2], axis=0).max() < 0.005  # it stands
    # On the plate (its top z = 0.305, its end x = 0.8): the body over it, most feet planted
    # and every planted one on it (its top or its end face), none below it.
    assert pos[-1, 0] < 0.8 and pos[-1, 2] > 0.305
    planted = a["foot_attached"][-1]
    assert planted.sum() >= 6
    feet = a["foot_pos"][-1][planted]
    assert feet[:, 2].min() > 0.295 - 0.004 and feet[:, 0].max() < 0.8 + 0.004
    assert set(metrics["surfaces_visited"]) <= {"plate:+z", "plate:+x"}
    turned, b = _run(tmp_path / "turn", str(PLATE), 'control.at_edge="turn"', seconds=14.0)
    assert turned["status"] == "ok"
    assert [e["action"] for e in turned["events"] if e["kind"] == "edge"] == ["turn"]
    assert b["kin_forward"][-1] @ b["walk_dir"] < -0.9
    late = b["t"] >= b["t"][-1] - 2.0
    back = -(b["body_pos"][late][-1] - b["body_pos"][late][0]) @ b["walk_dir"] / 2.0
    assert back > 0.1
