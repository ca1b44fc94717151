"""Every packaged creature crosses the hanging board bridge, walking its declared gait.

The spider walks the `bridge` scene, the scorpion too but for 10 s; the ant its own
(`ant_bridge`: the bridge, the ant, 8.5 s); the crab `crab_bridge` (sideways, 11 s); the
stick insect, slower, the `bridge` scene for 42 s (it passes the last board at about 35 s);
the centipede `centipede_bridge` (16 s).
Each run is shared by the tests of its creature. The figures are recomputed from the
trajectory arrays, as in test_bridge_physics.py, not read from the metrics.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from skitter.backend.mjcf import bridge_layout
from skitter.config.load import load_run, packaged_names
from skitter.metrics import compute_metrics, gait_metrics
from skitter.simulation import RunResult, Simulation

# creature -> (scene, creature override, seconds)
RUNS = {
    "spider": ("bridge", None, None),
    "ant": ("ant_bridge", None, None),
    "stick_insect": ("bridge", "stick_insect", 42.0),
    "crab": ("crab_bridge", None, None),
    "scorpion": ("bridge", "scorpion", 10.0),
    "centipede": ("centipede_bridge", None, None),
}

Run = tuple[str, RunResult, dict[str, Any], Simulation]


@pytest.fixture(scope="module", params=sorted(RUNS))
def walk(request: pytest.FixtureRequest) -> Run:
    """One run of the creature across its scene, shared by this module's tests."""
    scene, creature, seconds = RUNS[request.param]
    sim = Simulation(load_run(scene, creature))
    result = sim.execute(seconds if seconds is not None else sim.run.scene.seconds)
    return request.param, result, compute_metrics(result.arrays, result.info), sim


def _legs(arrays: dict[str, np.ndarray], names: tuple[str, ...]) -> list[int]:
    leg_names = [str(n) for n in arrays["leg_names"]]
    return [leg_names.index(n) for n in names]


def test_every_packaged_creature_is_walked_here() -> None:
    assert sorted(RUNS) == sorted(packaged_names("creatures"))


def test_packaged_creatures_are_six_legged_with_their_root_among_the_legs() -> None:
    """Three leg pairs of one joint count each; the first trunk part is the one the legs
    surround (the mesosoma, the thorax), and the ant's trunk is head, mesosoma, petiole and
    gaster."""
    ant = load_run("ant_bridge").creature
    assert [p.name for p in ant.body] == ["mesosoma", "head", "petiole", "gaster"]
    stick = load_run("bridge", "stick_insect").creature
    assert stick.body[0].name == "thorax"
    for creature in (ant, stick):
        assert len(creature.legs) == 3
        assert len({len(leg.segment_lengths) for leg in creature.legs}) == 1
        hips = np.array([leg.attach for leg in creature.legs])
        root = creature.body[0]
        assert np.all(np.abs(hips[:, 0] - root.pos[0]) <= root.size[0] + 0.01)


def test_crosses_the_bridge(walk: Run) -> None:
    """Status ok, net distance (recomputed) >= 80% of the bridge's post-to-post gap, and
    the root ends past the last board, over the far landing."""
    _, result, metrics, sim = walk
    a = result.arrays
    gap = bridge_layout(sim.run.scene.bridge).gap
    assert result.status == "ok", result.reason
    distance = float(np.dot(a["body_pos"][-1] - a["body_pos"][0], a["walk_dir"]))
    assert abs(distance - metrics["distance_m"]) < 1e-9
    assert distance >= 0.8 * gap
    assert a["body_pos"][-1, 0] > sim.run.scene.bridge.start[0] + gap
    # It kept to the boards (0.36 m wide) and to its heading.
    assert np.abs(a["body_pos"][:, 1]).max() < 0.1


def test_the_supports_carry_its_weight(walk: Run) -> None:
    """While walking, the supports carry 90-110% of m·g (recomputed from support_force)."""
    _, result, metrics, _ = walk
    a = result.arrays
    vertical = a["support_force"][a["walking"]] @ a["world_up"]
    weight = result.info["creature_mass_kg"] * result.info["gravity"]
    ratio = float(vertical.mean() / weight)
    assert abs(ratio - metrics["weight_support_ratio"]) < 1e-9
    assert 0.9 <= ratio <= 1.1


def test_feet_hold_their_anchors(walk: Run) -> None:
    """Median distance of planted dynamic feet from their anchors under 2 mm (recomputed)."""
    _, result, metrics, _ = walk
    a = result.arrays
    planted = a["foot_attached"]
    slip = np.linalg.norm(a["foot_pos"][planted] - a["anchor_pos"][planted], axis=-1)
    assert abs(float(np.median(slip)) - metrics["foot_slip_m"]["median"]) < 1e-9
    assert np.median(slip) < 0.002


def test_gait_pattern(walk: Run) -> None:
    """The ant on the tripod: L1 R2 L3 stand together, against R1 L2 R3, each half the
    time. The stick insect on the tetrapod: four feet down most of the time, two of a
    segment seldom both up, and each side's wave running back to front a third of a
    cycle apart."""
    name, result, metrics, _ = walk
    a = result.arrays
    att = a["foot_attached"][a["walking"]]
    if name not in ("ant", "stick_insect"):
        return  # the eight-legged ones: test_walks_its_declared_gait
    if name == "ant":
        group_a = att[:, _legs(a, ("L1", "R2", "L3"))]
        group_b = att[:, _legs(a, ("R1", "L2", "R3"))]
        assert (group_a == group_a[:, :1]).mean() > 0.95
        assert (group_b == group_b[:, :1]).mean() > 0.95
        assert (group_a[:, 0] != group_b[:, 0]).mean() > 0.85
        for value in metrics["stance_fraction"].values():
            assert 0.4 < value < 0.6
        return
    assert (att.sum(axis=1) >= 4).mean() > 0.9
    for pair in ("1", "2", "3"):
        left, right = _legs(a, (f"L{pair}", f"R{pair}"))
        assert (~att[:, left] & ~att[:, right]).mean() < 0.05
    for value in metrics["stance_fraction"].values():
        assert 0.6 < value < 0.75
    t = a["t"][a["walking"]]
    period = float(a["gait_period"])
    for side in "LR":
        lifts = {}
        for leg in ("1", "2", "3"):
            x = att[:, _legs(a, (f"{side}{leg}",))[0]].astype(int)
            lifts[leg] = t[1:][np.diff(x) == -1]
        # After a hind-leg lift-off the middle leg lifts a third of a cycle later, then the
        # front leg another third later (the median over the walk: a foot that searched
        # for its foothold holds the clock back once in a while).
        for leg, lag in (("2", 1 / 3), ("1", 2 / 3)):
            waits = [
                lifts[leg][lifts[leg] > start][0] - start
                for start in lifts["3"][:-2]
                if (lifts[leg] > start).any()
            ]
            assert len(waits) > 20
            assert abs(np.median(waits) - lag * period) < 0.1 * period


def test_walks_its_declared_gait(walk: Run) -> None:
    """Every leg's measured phase (its touch-downs, circular mean, relative to the first
    leg's) within 0.05 cycle of the declared one, and its measured duty (whole cycles after
    the first) within 0.05 of the declared duty factor; recomputed from the arrays."""
    _, result, metrics, _ = walk
    gait = gait_metrics(result.arrays)
    assert gait == metrics["gait"]
    duty = gait["declared_duty"]
    for leg, declared in gait["declared_phase"].items():
        measured = gait["measured_phase"][leg]
        assert measured is not None, leg
        assert abs((measured - declared + 0.5) % 1.0 - 0.5) < 0.05, (leg, measured, declared)
        assert abs(gait["measured_duty"][leg] - duty) < 0.05, (leg, gait["measured_duty"][leg])
