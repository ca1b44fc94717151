"""Scene and creature files: loading, overrides, and rejection of bad values."""

from __future__ import annotations

import pytest

from skitter.config.load import load_creature, load_run, packaged_names, parse_overrides
from skitter.errors import ConfigError


def test_packaged_files_load() -> None:
    for scene in packaged_names("scenes"):
        run = load_run(scene)
        assert run.scene.name == scene
    spider, _ = load_creature("spider")
    assert len(spider.legs) == 4  # four pairs, mirrored to eight legs
    assert all(len(leg.segment_lengths) >= 4 for leg in spider.legs)


def test_overrides_reach_scene_and_creature() -> None:
    run = load_run(
        "bridge",
        overrides=parse_overrides(
            [
                "creature.mass_scale=2",
                "control.follow_vertical=true",
                "bridge.boards=6",
                "creature.legs.0.rest_yaw_deg=40",
            ]
        ),
    )
    assert run.creature.mass_scale == 2.0
    assert run.scene.control.follow_vertical is True
    assert run.scene.bridge is not None and run.scene.bridge.boards == 6
    assert run.creature.legs[0].rest_yaw_deg == 40.0


@pytest.mark.parametrize(
    ("override", "field", "reason"),
    [
        ("creature.body.0.mass=-1", "body[0].mass", "greater than 0"),
        ("creature.legs=[]", "legs", "at least 1"),
        ("creature.gait.stride_length=0.5", "gait.stride_length", "out of reach"),
        ("sim.control_hz=2000", "sim.control_hz", "at most 1000"),
        ("sim.control_hz=300", "sim.control_hz", "whole multiple"),
        ("bridge.boards=2.5", "bridge.boards", "expected an integer"),
        ("control.follow_vertical=3", "control.follow_vertical", "true or false"),
        ("bridge.colour=1", "bridge.colour", "unknown key"),
        ("creature.wings=2", "wings", "unknown key"),
        ("creature.gait.duty_factor=1.5", "gait.duty_factor", "less than 1"),
        ("creature.body.0.shape=cube", "body[0].shape", "not one of"),
        ("start.direction=[0, 0]", "start.direction", "non-zero"),
        ("creature.legs.0.rest_angles_deg=[0, -40, 75]", "legs[0].rest_angles_deg", "per joint"),
        ("creature.gait.phase_offsets.X9=0.1", "gait.phase_offsets.X9", "no leg"),
        ("creature.gait.pattern=tripod", "gait.pattern", "exactly 3 pairs"),
        ("creature.gait.pattern=gallop", "gait.pattern", "not one of"),
        ("creature.gait.duty_factor=0.3", "gait.phase_offsets", "feet down"),
        ("creature.gait.wave_lag=0.2", "gait.wave_lag", "metachronal"),
        ('control.at_edge="jump"', "control.at_edge", "not one of"),
    ],
)
def test_bad_values_name_file_field_and_reason(override: str, field: str, reason: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_run("bridge", overrides=parse_overrides([override]))
    message = str(err.value)
    assert field in message and reason in message
    assert "bridge" in message or "spider" in message


def test_unknown_names_and_missing_files() -> None:
    with pytest.raises(ConfigError, match="no packaged scene"):
        load_run("no_such_scene")
    with pytest.raises(ConfigError, match="file not found"):
        load_run("missing/scene.toml")
    with pytest.raises(ConfigError, match="no packaged creature"):
        load_run("bridge", "centipede_9000")


def test_malformed_toml(tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[sim\nphysics_hz = 1000\n")
    with pytest.raises(ConfigError, match="malformed TOML") as err:
        load_run(str(bad))
    assert str(bad) in str(err.value)
