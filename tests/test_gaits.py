"""Gait presets by name, their checks, the gait metrics, and the run's resolved files."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.config.creature import CreatureConfig, Gait
from skitter.config.dump import dump_toml
from skitter.config.load import load_creature, load_run, load_scene, parse_overrides
from skitter.errors import ConfigError
from skitter.gaits import (
    PATTERNS,
    feet_down,
    fewest_feet_down,
    gait_duty,
    gait_offsets,
    gait_pattern,
    gait_problem,
    least_duty,
    preset,
    preset_offsets,
)
from skitter.metrics import gait_metrics
from skitter.morphology import resolve

GAIT = {"stride_length": 0.05, "step_height": 0.02, "period": 0.5}
CLEAR = "creature.gait.phase_offsets={}"  # drop the spider's own offsets


def _names(pairs: int) -> list[str]:
    return [f"{side}{k + 1}" for side in "LR" for k in range(pairs)]


def _gait(**fields: Any) -> Gait:
    return Gait(**GAIT, **fields)


def _circular(a: float, b: float) -> float:
    """|a - b| in cycles, the short way round."""
    return abs((a - b + 0.5) % 1.0 - 0.5)


def _swinging(offsets: tuple[float, ...], duty: float) -> np.ndarray:
    """(N, L) legs in the air at N cycle times, none on an event."""
    cycles = (np.arange(4000) + 0.5) / 4000
    return np.mod(cycles[:, None] + np.asarray(offsets), 1.0) >= duty


@pytest.mark.parametrize("legs", [6, 8, 42])
@pytest.mark.parametrize("pattern", [p for p in PATTERNS if p != "tripod"])
def test_presets_keep_three_feet_down_on_any_leg_count(pattern: str, legs: int) -> None:
    g = _gait(pattern=pattern)
    names = _names(legs // 2)
    offsets, duty = gait_offsets(g, names), gait_duty(g, legs)
    assert len(offsets) == legs and offsets[0] == 0.0
    assert all(0.0 <= o < 1.0 for o in offsets)
    assert gait_problem(g, names) is None
    down, _ = fewest_feet_down(offsets, duty)
    assert down >= 3
    assert feet_down(offsets, duty, (np.arange(1000) + 0.37) / 1000).min() >= down  # off events
    assert gait_pattern(g, names) == pattern


def test_tripod_alternates_two_sets_of_three_without_neighbours() -> None:
    g = _gait(pattern="tripod")
    names = _names(3)
    offsets = dict(zip(names, gait_offsets(g, names), strict=True))
    assert gait_duty(g, 6) == 0.5
    sets = [{n for n, o in offsets.items() if o == v} for v in (0.0, 0.5)]
    assert sets == [{"L1", "L3", "R2"}, {"R1", "R3", "L2"}]
    for k in range(1, 4):  # a pair's two legs, and ipsilateral neighbours, never share a set
        assert offsets[f"L{k}"] != offsets[f"R{k}"]
        if k < 3:
            assert offsets[f"L{k}"] != offsets[f"L{k + 1}"]
    assert fewest_feet_down(tuple(offsets.values()), 0.5)[0] == 3


@pytest.mark.parametrize("legs", [8, 42])
def test_tripod_is_refused_without_exactly_three_pairs(legs: int) -> None:
    field, reason = gait_problem(_gait(pattern="tripod"), _names(legs // 2)) or ("", "")
    assert field == "gait.pattern" and "exactly 3 pairs" in reason and "metachronal" in reason


@pytest.mark.parametrize("legs", [6, 8, 42])
def test_wave_swings_one_leg_at_a_time(legs: int) -> None:
    g = _gait(pattern="wave")
    offsets, duty = gait_offsets(g, _names(legs // 2)), gait_duty(g, legs)
    assert duty == pytest.approx(1.0 - 1.0 / legs)
    assert (_swinging(offsets, duty).sum(axis=1) == 1).all()


@pytest.mark.parametrize("legs", [6, 8, 42])
def test_tetrapod_swings_diagonal_twos(legs: int) -> None:
    P = legs // 2
    g = _gait(pattern="tetrapod")
    offsets, duty = gait_offsets(g, _names(P)), gait_duty(g, legs)
    assert duty == pytest.approx(1.0 - 1.0 / P)
    swinging = _swinging(offsets, duty)
    assert (swinging.sum(axis=1) == 2).all()
    for p in range(P):  # the right leg of a pair swings with the left leg of the pair behind
        assert offsets[P + p] == offsets[(p + 1) % P]


@pytest.mark.parametrize("legs", [6, 8, 42])
def test_ripple_swings_one_leg_per_side_half_a_swing_apart(legs: int) -> None:
    P = legs // 2
    g = _gait(pattern="ripple")
    offsets, duty = gait_offsets(g, _names(P)), gait_duty(g, legs)
    swinging = _swinging(offsets, duty)
    assert (swinging[:, :P].sum(axis=1) == 1).all() and (swinging[:, P:].sum(axis=1) == 1).all()
    # The right legs lag the left ones by a whole number of swings and a half.
    lag = np.mod(np.asarray(offsets[:P]) - np.asarray(offsets[P:]), 1.0 / P)
    assert np.allclose(lag, 0.5 / P)
    if P == 3:
        assert duty == pytest.approx(2 / 3)
        assert np.allclose(np.mod(np.subtract(offsets[P:], offsets[:P]), 1.0), 0.5)


@pytest.mark.parametrize("legs", [6, 8, 42])
@pytest.mark.parametrize("direction", ["front_to_back", "back_to_front"])
def test_metachronal_wave_lags_each_pair_with_sides_in_antiphase(legs: int, direction: str) -> None:
    P = legs // 2
    lag = 0.1
    g = _gait(pattern="metachronal", wave_lag=lag, wave_direction=direction)
    offsets = np.asarray(gait_offsets(g, _names(P)))
    ahead, behind = offsets[:-1], offsets[1:]
    # A leg that lags by Δ has an offset smaller by Δ.
    step = ahead - behind if direction == "front_to_back" else behind - ahead
    for side in (slice(0, P - 1), slice(P, 2 * P - 1)):
        assert np.allclose(np.mod(step[side] + 1e-12, 1.0), lag)
    assert np.allclose(np.mod(offsets[P:] - offsets[:P], 1.0), 0.5)
    assert gait_duty(g, legs) == 0.5
    assert fewest_feet_down(tuple(offsets), 0.5)[0] == P  # one foot of every pair down


def test_metachronal_default_lag_and_range() -> None:
    g = _gait(pattern="metachronal")
    assert preset("metachronal", 4).pair_lag == -0.25
    assert gait_problem(g, _names(4)) is None
    field, reason = gait_problem(_gait(pattern="metachronal", wave_lag=0.7), _names(4)) or ("", "")
    assert field == "gait.wave_lag" and "wave_lag = 0.3" in reason and "front_to_back" in reason
    field, reason = gait_problem(_gait(pattern="ripple", wave_lag=0.2), _names(4)) or ("", "")
    assert field == "gait.wave_lag" and "metachronal" in reason


def test_least_duty_is_the_threshold_of_three_feet_down() -> None:
    rng = np.random.default_rng(7)
    for legs in (4, 6, 8, 12):
        for _ in range(50):
            offsets = tuple(np.round(rng.random(legs), 3) % 1.0)
            need = least_duty(offsets)
            if need is None:  # legs landing together leave too few
                assert fewest_feet_down(offsets, 0.999)[0] < 3
                continue
            assert fewest_feet_down(offsets, min(need + 1e-6, 0.999999))[0] >= 3
            if need > 0.01:
                assert fewest_feet_down(offsets, need - 0.005)[0] < 3
    assert least_duty((0.0, 0.5)) is None  # two legs never make three feet


def test_too_few_feet_down_names_the_fix() -> None:
    field, reason = gait_problem(_gait(pattern="tetrapod", duty_factor=0.5), _names(3)) or ("", "")
    assert field == "gait.pattern" and "only 2 feet down" in reason
    assert "duty_factor ≥ 0.67 (the preset's own is 0.667)" in reason
    # Four legs in a tetrapod trot: two land together, so no duty factor helps.
    field, reason = gait_problem(_gait(pattern="tetrapod"), _names(2)) or ("", "")
    assert field == "gait.pattern" and "no duty factor below 1 helps" in reason
    spider = {n: 0.0 for n in ("L1", "R2", "L3", "R4")} | {n: 0.5 for n in ("R1", "L2", "R3", "L4")}
    field, reason = gait_problem(_gait(duty_factor=0.4, phase_offsets=spider), _names(4)) or (
        "",
        "",
    )
    assert field == "gait.phase_offsets" and "only 0 feet down" in reason and "≥ 0.5" in reason


def test_explicit_offsets_override_the_preset() -> None:
    spider, _ = load_creature("spider")
    written = spider.gait.phase_offsets
    # Every leg given: used as they are, whatever the pattern.
    m = resolve(load_creature("spider", parse_overrides(["gait.pattern='tetrapod'"]))[0])
    assert m.gait.phase_offsets == tuple(written[leg.name] for leg in m.legs)
    assert m.gait.pattern == "custom" and m.gait.duty_factor == 0.5
    # Some given: those override the preset's values, the others keep them.
    some = ["gait.pattern='tetrapod'", "gait.phase_offsets={L1 = 0.1, R4 = 0.9}"]
    m = resolve(load_creature("spider", parse_overrides(some))[0])
    tetrapod = preset_offsets(preset("tetrapod", 4))
    expect = [0.1, *tetrapod[1:7], 0.9]
    assert m.gait.phase_offsets == tuple(expect)
    assert m.gait.pattern == "custom"
    # None given: the preset, and its name.
    m = resolve(
        load_creature(
            "spider", parse_overrides(["gait.pattern='ripple'", "gait.phase_offsets={}"])
        )[0]
    )
    assert m.gait.phase_offsets == preset_offsets(preset("ripple", 4))
    assert m.gait.pattern == "ripple" and m.gait.duty_factor == 0.5  # the file's duty factor


def test_the_spiders_own_gait_is_unchanged() -> None:
    spider, _ = load_creature("spider")
    m = resolve(spider)
    assert spider.gait.pattern == ""
    assert m.gait.phase_offsets == (0.0, 0.5, 0.0, 0.5, 0.5, 0.0, 0.5, 0.0)
    assert m.gait.duty_factor == 0.5 and m.gait.pattern == "custom"


def _spider_file(tmp_path: Path, legs: tuple[int, ...] | None = None, **gait: Any) -> str:
    """The spider with some of its leg pairs and gait fields replaced, as a file."""
    c, _ = load_creature("spider")
    pairs = c.legs if legs is None else tuple(c.legs[i] for i in legs)
    c = dataclasses.replace(c, legs=pairs, gait=dataclasses.replace(c.gait, **gait))
    path = tmp_path / "creature.toml"
    path.write_text(dump_toml(c))
    return str(path)


def test_a_six_legged_creature_walks_a_tripod_by_name(tmp_path: Path) -> None:
    path = _spider_file(tmp_path, (0, 1, 3), pattern="tripod", phase_offsets={}, duty_factor=None)
    c, _ = load_creature(path)
    m = resolve(c)
    assert m.gait.pattern == "tripod" and m.gait.duty_factor == 0.5
    assert m.gait.phase_offsets == (0.0, 0.5, 0.0, 0.5, 0.0, 0.5)


@pytest.mark.parametrize(
    ("gait", "field", "reason"),
    [
        ({"duty_factor": None}, "gait.duty_factor", "required without a gait.pattern"),
        ({"phase_offsets": {"L1": 0.0}}, "gait.phase_offsets", "gait.pattern"),
        ({"pattern": "tetrapod", "phase_offsets": {}, "duty_factor": 0.2}, "gait.pattern", "feet"),
        ({"pattern": "metachronal", "phase_offsets": {}, "wave_lag": 0.6}, "gait.wave_lag", "0.4"),
    ],
)
def test_bad_gaits_are_refused_with_field_and_fix(
    tmp_path: Path, gait: dict[str, Any], field: str, reason: str
) -> None:
    with pytest.raises(ConfigError) as err:
        load_creature(_spider_file(tmp_path, **gait))
    assert err.value.field == field and reason in err.value.reason


def test_a_bad_pattern_is_one_line_and_exit_2(tmp_path: Path) -> None:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    out = tmp_path / "o"
    args = ["run", "flat", "--no-video", "--out", str(out), "--set", "creature.gait.pattern=tripod"]
    proc = subprocess.run(
        [sys.executable, "-m", "skitter", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "spider" in lines[0] and "gait.pattern" in lines[0] and "exactly 3 pairs" in lines[0]
    assert not out.exists()


def _synthetic(offsets: tuple[float, ...], duty: float, period: float = 0.8) -> dict[str, Any]:
    """Trajectory arrays of a creature whose feet follow the clock exactly (no engine)."""
    dt, stand, cycles, speed = period / 10_000, 0.5, 6, 0.03
    t = np.arange(round((stand + cycles * period) / dt)) * dt
    walking = t >= stand - 1e-12
    clock = np.maximum(t - stand, 0.0) / period
    attached = (np.mod(clock[:, None] + np.asarray(offsets), 1.0) < duty) | ~walking[:, None]
    body = np.zeros((len(t), 3))
    body[:, 0] = speed * np.maximum(t - stand, 0.0)
    return {
        "t": t,
        "walking": walking,
        "foot_attached": attached,
        "leg_names": np.array(_names(len(offsets) // 2)),
        "gait_period": np.array(period),
        "control_dt": np.array(dt),
        "gait_phase_offsets": np.array(offsets),
        "gait_duty": np.array(duty),
        "gait_pattern": np.array("custom"),
        "body_pos": body,
        "walk_dir": np.array([1.0, 0.0, 0.0]),
        "body_length": np.array(0.15),
    }


@pytest.mark.parametrize(("pattern", "legs"), [("ripple", 6), ("tetrapod", 8), ("wave", 42)])
def test_measured_phase_and_duty_equal_the_declared(pattern: str, legs: int) -> None:
    g = _gait(pattern=pattern)
    offsets, duty = gait_offsets(g, _names(legs // 2)), gait_duty(g, legs)
    # Offsets relative to a first leg that is not at 0, to check the reference.
    shifted = tuple(float(np.mod(o + 0.3, 1.0)) for o in offsets)
    gm = gait_metrics(_synthetic(shifted, duty))
    assert gm["period_s"] == 0.8 and gm["declared_duty"] == duty
    for name, declared in gm["declared_phase"].items():
        assert 0.0 <= declared < 1.0
        assert _circular(declared, offsets[_names(legs // 2).index(name)]) < 1e-9
        assert _circular(gm["measured_phase"][name], declared) < 1e-3, name
        assert abs(gm["measured_duty"][name] - duty) < 1e-3, name
    assert gm["speed_body_lengths_per_s"] == pytest.approx(0.03 / 0.15)


def test_a_leg_that_never_lands_twice_has_no_measured_phase() -> None:
    arrays = _synthetic(preset_offsets(preset("metachronal", 3)), 0.5)
    arrays["foot_attached"][:, 4] = True  # R2 never lifts
    phases = gait_metrics(arrays)["measured_phase"]
    assert phases["R2"] is None and phases["L1"] == 0.0 and phases["R1"] is not None
    arrays["foot_attached"][:, 0] = True  # nor L1, the reference
    assert all(v is None for v in gait_metrics(arrays)["measured_phase"].values())


def _tuples(value: Any) -> Any:
    """`value` with every list a tuple: a config's default lists load back as tuples."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: _tuples(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return dataclasses.replace(value, **fields)
    if isinstance(value, (list, tuple)):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def test_every_packaged_file_writes_back_to_an_equal_config(tmp_path: Path) -> None:
    from skitter.config.load import packaged_names

    for name in packaged_names("scenes"):
        scene, _ = load_scene(name)
        path = tmp_path / f"{name}.toml"
        path.write_text(dump_toml(scene, "a comment\nover two lines"))
        # Both sides as tuples: a scene with [[creatures]] writes no top-level command, which
        # loads back as its default (its lists lists).
        assert _tuples(load_scene(str(path))[0]) == _tuples(scene), name
    for name in packaged_names("creatures"):
        creature, _ = load_creature(name)
        path = tmp_path / f"{name}.creature.toml"
        path.write_text(dump_toml(creature))
        assert load_creature(str(path))[0] == _tuples(creature), name
    odd = dataclasses.replace(creature, description='a "quoted"\\ line\nand\ttab \x7f é')
    path.write_text(dump_toml(odd))
    assert load_creature(str(path))[0].description == odd.description


def test_a_tetrapod_walk_measures_its_declared_gait(tmp_path: Path) -> None:
    """The spider walking the tetrapod preset on flat ground: the touch-downs keep the
    declared phases within 0.05 cycle and the duty factor within 0.05; the metrics are
    those of trajectory.npz alone; the resolved files load back to the run's configs."""
    from skitter.cli import run_scene

    overrides = ["creature.gait.pattern='tetrapod'", CLEAR]
    out = tmp_path / "run"
    run_scene("flat", seconds=3.0, out=out, video=False, overrides=parse_overrides(overrides))
    metrics = json.loads((out / "metrics.json").read_text())
    gm = metrics["gait"]
    assert metrics["status"] == "ok" and gm["pattern"] == "tetrapod" and gm["period_s"] == 0.5
    expect = preset_offsets(preset("tetrapod", 4))
    for name, declared in gm["declared_phase"].items():
        assert _circular(declared, expect[_names(4).index(name)]) < 1e-9
        assert _circular(gm["measured_phase"][name], declared) < 0.05, name
        assert abs(gm["measured_duty"][name] - gm["declared_duty"]) < 0.05, name
    assert gm["speed_body_lengths_per_s"] == pytest.approx(
        metrics["mean_speed_mps"] / metrics["body_length_m"]
    )
    with np.load(out / "trajectory.npz") as npz:
        again = gait_metrics({k: npz[k] for k in npz.files})
    assert json.loads(json.dumps(again)) == gm
    # The resolved files are the run's scene and creature.
    run = load_run("flat", overrides=parse_overrides(overrides))
    scene, _ = load_scene(str(out / "scene.resolved.toml"))
    creature, _ = load_creature(str(out / "creature.resolved.toml"))
    assert scene == _tuples(dataclasses.replace(run.scene, seconds=3.0))
    assert isinstance(creature, CreatureConfig) and creature == _tuples(run.creature)
    rerun = load_run(str(out / "scene.resolved.toml"), str(out / "creature.resolved.toml"))
    assert resolve(rerun.creature).gait == resolve(run.creature).gait
