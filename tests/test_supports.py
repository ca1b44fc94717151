"""Supports beyond the bridge: slopes, walls, ceilings, a pole, a bending branch; and every
shipped scene runs to its end and renders."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from skitter.cli import run_scene
from skitter.config.load import load_run, packaged_names, parse_overrides
from skitter.metrics import compute_metrics
from skitter.simulation import Simulation

# How far each scene's default run must carry the spider: three body lengths, or the
# whole support where it is shorter.
MIN_DISTANCE = {
    "bridge": 0.9,
    "slope": 0.48,
    "wall": 0.48,
    "ceiling": 0.48,
    "pole": 0.48,
    "branch": 0.55,
    "flat": 0.48,
    "bridge_slalom": 0.9,
    "thread_under": 0.48,
    "grass": 0.48,
    "hammock": 0.42,  # the cloth's walk moves by 5-15% with rounding alone (453-523 mm seen)
    "thread": 0.48,
    "steps": 0.48,
}
# Median foot slip bound; a thin thread that swings under the feet lets them drift more
# (on top of it, 4.5-5.3 mm with the start moved by a nanometre).
SLIP_LIMIT = {"thread_under": 0.012, "thread": 0.007}
# Footholds a leg may miss in the run: a swinging thread now and then slips from under one.
# The centipede's 42 feet cross the bridge's six seams: a swing that ends over one misses
# now and then (the stick insect's too; see its test), and the foot hangs until its next.
# Round the thin edge of `table_edge` the rear feet's swings can find nothing as the body
# turns over (L4 and R4 once each on the default run; on `table_tour`, round two edges, twice).
MISS_LIMIT = {"thread_under": 3, "centipede_bridge": 12, "table_edge": 2, "table_tour": 4}


# Each shipped scene's figures as recorded by scripts/record_figures.py, with their spread:
# how far they moved when the start was moved 1 or 2 nm (some walks amplify rounding into
# centimetres). A run that differs from them by more than FIGURE_TOLERANCE, or more than
# SPREAD_FACTOR × that spread where it is larger, is a change to the physics, to be made on
# purpose and said, not by accident.
FIGURES = Path(__file__).parent / "data" / "scene_figures.json"
FIGURE_TOLERANCE = 0.02  # relative
FIGURE_FLOOR_M = 0.0002
SPREAD_FACTOR = 1.5  # four nearby starts see most of the spread, not all of it


def _figures(metrics: dict) -> dict:
    return {
        "status": metrics["status"],
        "distance_m": metrics["distance_m"],
        "weight_support_ratio": metrics["weight_support_ratio"],
        "sag_m": metrics["support_sag_m"]["loaded_max"],
        "slip_m": metrics["foot_slip_m"]["median"],
    }


def _check_figures(scene: str, figures: dict) -> None:
    recorded = json.loads(FIGURES.read_text())
    assert scene in recorded, f"no recorded figures for {scene}: run scripts/record_figures.py"
    was = recorded[scene]
    assert figures["status"] == was["status"]
    for key in ("distance_m", "weight_support_ratio", "sag_m", "slip_m"):
        # Slip and sag pass within 0.2 mm, distance within 5 mm (bridge_turn comes back to
        # within a centimetre of its start: 2% of that is no measure).
        floor = {"slip_m": FIGURE_FLOOR_M, "sag_m": FIGURE_FLOOR_M, "distance_m": 0.005}.get(
            key, 0.0
        )
        spread = SPREAD_FACTOR * was["spread"][key]
        allowed = max(FIGURE_TOLERANCE * abs(was[key]), floor, spread)
        assert abs(figures[key] - was[key]) <= allowed, (key, figures[key], was[key], allowed)


def _run(scene: str, *overrides: str, seconds: float | None = None):
    sim = Simulation(load_run(scene, overrides=parse_overrides(list(overrides))))
    result = sim.execute(seconds if seconds is not None else sim.run.scene.seconds)
    return result, compute_metrics(result.arrays, result.info), sim


# Scenes of several creatures, walked to their end and measured by tests/test_colony.py.
CROWDS = {"colony"}


@pytest.mark.parametrize("scene", [s for s in packaged_names("scenes") if s not in CROWDS])
def test_every_shipped_scene_runs_to_its_end(scene: str) -> None:
    result, metrics, _ = _run(scene)
    assert result.status in ("ok", "arrived"), result.reason
    if scene in MIN_DISTANCE:
        assert metrics["distance_m"] >= MIN_DISTANCE[scene]
    assert metrics["foot_slip_m"]["median"] < SLIP_LIMIT.get(scene, 0.005)
    assert sum(metrics["footholds_missed"].values()) <= MISS_LIMIT.get(scene, 0)
    metrics["status"] = result.status
    _check_figures(scene, _figures(metrics))


@pytest.mark.parametrize("scene", packaged_names("scenes"))
def test_every_shipped_scene_renders(scene: str, tmp_path) -> None:
    metrics = run_scene(scene, seconds=0.3, out=tmp_path / scene, video=True)
    assert metrics["status"] == "ok"
    assert (tmp_path / scene / "video.mp4").stat().st_size > 5000


def test_ceiling_holds_only_with_foot_constraints() -> None:
    """10 s upside down without falling; with friction only, it falls."""
    result, metrics, _ = _run("ceiling", seconds=10.0)
    assert result.status == "ok"
    assert metrics["distance_m"] > 0.48
    up = result.arrays["kin_forward"]  # it walked along the ceiling, not off it
    assert np.abs(result.arrays["body_pos"][:, 2] - 0.55).max() < 0.05
    assert np.allclose(up[-1], [1, 0, 0], atol=0.2)
    fallen, _, _ = _run("ceiling", "control.foot_constraints=false", seconds=10.0)
    assert fallen.status == "fell"


def test_steps_are_climbed() -> None:
    """Up three 4 cm steps: the body ends a body height above the top step (12 cm)."""
    result, _, _ = _run("steps")
    assert result.arrays["body_pos"][-1, 2] > 0.12 + 0.04


def test_wall_climb_goes_up_the_wall() -> None:
    result, _, _ = _run("wall")
    z = result.arrays["body_pos"][:, 2]
    assert z[-1] - z[0] > 0.48
    assert np.abs(result.arrays["body_pos"][:, 0] - 0.44).max() < 0.03  # stays on the face


def test_pole_feet_grasp_the_flanks() -> None:
    """On an 8 cm pole, left feet stand on its left flank and right feet on its right."""
    result, _, _ = _run("pole")
    a = result.arrays
    names = list(a["leg_names"])
    planted = a["foot_attached"]
    for i, name in enumerate(names):
        y = a["anchor_pos"][planted[:, i], i, 1]
        assert (np.sign(y) == (1 if name.startswith("L") else -1)).mean() > 0.95
    # ...on the pole's surface, within 3 mm of its radius from its axis (y = 0, z = 0.4).
    r = np.hypot(a["anchor_pos"][planted][:, 1], a["anchor_pos"][planted][:, 2] - 0.4)
    assert np.median(np.abs(r - 0.04)) < 0.003


def test_branch_bends_like_the_cantilever_it_is() -> None:
    """Standing still near the tip, the spider bends the branch within 25% of the rod
    model's static deflection under the same weight hung at the tip (no creature)."""
    settle = "sim.settle_seconds=3"
    free = Simulation(load_run("branch", overrides=parse_overrides([settle])))
    mass = free.backend.creature_mass
    hung = Simulation(
        load_run("branch", overrides=parse_overrides([settle, f"rods.0.tip_mass={mass}"]))
    )
    tip_free = free.rest_state.support_pos[-1, 2]
    static = tip_free - hung.rest_state.support_pos[-1, 2]
    result, _, _ = _run(
        "branch",
        settle,
        "start.position=[0.85, 0.0]",
        "command.forward=0",
        "sim.stand_seconds=10",
        seconds=3.0,
    )
    standing = tip_free - result.arrays["support_pos"][-50:, -1, 2].mean()
    assert static > 0.02
    assert abs(standing - static) < 0.25 * static


def _weight_and_sag(scene: str, more_sag: float, dent: float = 0.0, standing: bool = False):
    """Run `scene` at mass_scale 1 and 2: the supports carry 85-115% of the weight in both,
    the heavier spider sags them `more_sag` deeper (95th percentile of the depth over the
    run), and the lighter one `dent` below rest. `standing`: for 3 s, standing still."""
    still = ("command.forward=0",) if standing else ()
    seconds = 3.0 if standing else None
    run, light, _ = _run(scene, *still, seconds=seconds)
    _, heavy, _ = _run(scene, "creature.mass_scale=2", *still, seconds=seconds)
    assert 0.85 <= light["weight_support_ratio"] <= 1.15
    assert 0.85 <= heavy["weight_support_ratio"] <= 1.15
    assert light["support_sag_m"]["loaded_max"] > light["support_sag_m"]["rest"] + dent
    # The 95th percentile: one blade knocked flat or one jolt does not decide it.
    assert heavy["support_sag_m"]["loaded_p95"] > light["support_sag_m"]["loaded_p95"] + more_sag
    return run


def test_branch_carries_the_weight_and_sags_more_under_more() -> None:
    _weight_and_sag("branch", more_sag=0.01)


def test_thread_carries_the_weight_and_sags_more_under_more() -> None:
    """Hanging under a stretchy thread: the thread carries the weight and stretches, more
    under a heavier spider (12 mm more at the 95th percentile). Standing still: walking, the
    sag's spread from rounding alone (1 nm moved at the start) is wider than that difference
    (95th percentile 49-68 mm at mass_scale 2 against 50-53 mm at 1), while standing it is
    the same to the micrometre."""
    _weight_and_sag("thread_under", more_sag=0.008, dent=0.02, standing=True)


def test_grass_carries_the_spider_on_its_blades() -> None:
    """Across the field the feet stand on blades (the body stays well above the ground),
    the blades carry the weight, and they bend more under a heavier spider."""
    a = _weight_and_sag("grass", more_sag=0.005).arrays
    planted = a["foot_attached"]
    # Feet grip the blades (the ground offers no footholds here), mostly well up the stems.
    assert np.median(a["anchor_pos"][planted][:, 2]) > 0.04
    # Standing on the ground the body would be at its body height, 5 cm.
    assert a["body_pos"][a["walking"], 2].min() > 0.065


def test_hammock_dents_under_the_spider() -> None:
    """The cloth carries the weight through its nodes, dents below its rest shape under the
    spider, and more under a heavier one."""
    run = _weight_and_sag("hammock", more_sag=0.01, dent=0.03)
    # The feet stood on the cloth: anchors lie on the sheet, well below its pinned edges.
    a = run.arrays
    assert np.median(a["anchor_pos"][a["foot_attached"]][:, 2]) < 0.5 - 0.1
