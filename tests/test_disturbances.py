"""Disturbances (`[[disturbances]]`): a push gives the impulse it states, to the creature or
to a board; wind is seeded and bends a branch downwind as far as its weight bends it down;
a shake moves the bridge at the amplitude and frequency asked; each is an event; bad
entries are one line with exit 2. Each run is 2 s or less, against a twin run without the
disturbance (a scene runs bit for bit the same each time)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from skitter.config.load import load_run, parse_overrides
from skitter.errors import ConfigError
from skitter.simulation import Simulation
from test_cli import skitter


def _run(scene: str, *overrides: str, seconds: float) -> dict[str, np.ndarray]:
    sim = Simulation(load_run(scene, overrides=parse_overrides(list(overrides))))
    result = sim.execute(seconds)
    assert result.status == "ok", result.reason
    return {**result.arrays, "events": np.array(sim.events, dtype=object)}


def _disturb(*entries: str) -> str:
    return f"disturbances=[{', '.join(entries)}]"


def test_a_push_changes_the_creatures_momentum_by_its_impulse() -> None:
    """The walking spider pushed on the bridge: between the samples either side of the push
    its momentum (recorded: support_force is the momentum change per control period less
    gravity and the body force) steps by the impulse more than its twin's, within 5%
    (the twin's frames are one physics step older than the pushed run's at that sample);
    everything before the push is bit for bit the twin's. And at the moment itself the
    engine's momentum of the creature changes by the impulse to rounding."""
    impulse = np.array([0.03, 0.08, 0.0])  # N·s; 1.6 × its momentum at walking speed
    push = f'{{t = 1.2, kind = "push", impulse = {impulse.tolist()}}}'
    twin = _run("bridge", seconds=1.5)
    pushed = _run("bridge", _disturb(push), seconds=1.5)
    k = int(np.searchsorted(pushed["t"], 1.2 - 1e-9))  # the first sample after the push
    assert np.array_equal(pushed["support_force"][: k - 1], twin["support_force"][: k - 1])
    dt = float(pushed["control_dt"])
    step = (pushed["support_force"][k - 1] - twin["support_force"][k - 1]) * dt
    assert np.linalg.norm(step - impulse) < 0.05 * np.linalg.norm(impulse), step
    (event,) = pushed["events"]
    assert event["kind"] == "push" and event["target"] == "trunk"
    assert event["impulse"] == impulse.tolist() and abs(event["t"] - 1.2) < 1e-6

    sim = Simulation(load_run("bridge"))
    for _ in range(120):
        _, tick, _ = sim.control_tick()
        sim.physics_steps(tick)
    trunk = sim.backend.body_id("creature")
    sim.backend.push(trunk, np.zeros(3))  # the derived quantities of the state now
    before = sim.backend.creature_momentum()
    sim.backend.push(trunk, impulse)
    after = sim.backend.creature_momentum()
    assert np.allclose(after - before, impulse, rtol=0, atol=1e-12)


def test_a_push_on_a_board_moves_the_board() -> None:
    """Board 3 pushed down while the spider stands on the landing: it drops against its
    twin by over 2 mm within 0.1 s, more than any other board, and then swings back."""
    push = '{t = 0.3, kind = "push", target = "board3", impulse = [0.0, 0.0, -0.03]}'
    twin = _run("bridge", seconds=1.0)
    pushed = _run("bridge", _disturb(push), seconds=1.0)
    names = list(pushed["support_names"])
    k = int(np.searchsorted(pushed["t"], 0.3 - 1e-9))
    dz = pushed["support_pos"][:, :, 2] - twin["support_pos"][:, :, 2]
    assert np.all(dz[:k] == 0.0)
    drop = -dz[k : k + 10].min(axis=0)
    assert drop[names.index("board3")] > 0.002
    assert names[int(np.argmax(drop))] == "board3"
    assert abs(dz[-1, names.index("board3")]) < 0.5 * drop[names.index("board3")]
    (event,) = pushed["events"]
    assert event["target"] == "board3" and event["impulse"] == [0.0, 0.0, -0.03]


def test_wind_is_seeded_and_bends_the_branch_downwind_as_its_weight_bends_it_down() -> None:
    """The wind is a uniform field, m·a on every body: along y at a = 5 m/s² it must bend
    the cantilevered branch sideways by a/g of its settled sag under its weight (the rod's
    bending stiffness is the same both ways), within 15% (the standing spider loads it
    too), and push the spider downwind. Gusts from one seed give the same run bit for bit,
    another seed another run."""
    stand = ("command.forward=0", "sim.stand_seconds=10")
    steady = '{t = 0.0, t_end = 2.0, kind = "wind", acceleration = 5.0, direction = [0, 1, 0]}'
    calm = _run("branch", *stand, seconds=1.5)
    windy = _run("branch", *stand, _disturb(steady), seconds=1.5)
    sag = float(windy["support_anchor_height"]) - windy["support_rest_pos"][-1, 2]
    sideways = windy["support_pos"][-30:, -1, 1].mean() - calm["support_pos"][-30:, -1, 1].mean()
    assert sag > 0.02
    assert abs(sideways - 5.0 / 9.81 * sag) < 0.15 * 5.0 / 9.81 * sag
    assert (windy["body_pos"][-50:, 1] - calm["body_pos"][-50:, 1]).mean() > 0.0
    (event,) = windy["events"]
    assert event["kind"] == "wind" and event["t_end"] == 2.0

    def gusty(seed: int) -> dict[str, np.ndarray]:
        gust = (
            '{t = 0.2, t_end = 1.0, kind = "wind", acceleration = 3.0, direction = [0, 1, 0], '
            f"gust = 0.8, gust_seconds = 0.1, seed = {seed}}}"
        )
        return _run("branch", *stand, _disturb(gust), seconds=1.0)

    one, again, other = gusty(1), gusty(1), gusty(2)
    assert np.array_equal(one["support_pos"], again["support_pos"])
    assert np.array_equal(one["body_pos"], again["body_pos"])
    assert not np.array_equal(one["support_pos"], other["support_pos"])


def test_a_shake_moves_the_bridge_at_the_amplitude_and_frequency_asked() -> None:
    """The bridge's anchors shaken sideways, 8 mm at 2 Hz over [0.5, 1.4] s (rounded up to
    1.5 s, a whole half period): the boards, which cannot bend sideways, move with them;
    measured against the twin, their displacement's amplitude (least squares at the
    frequency asked) is within 10% of 8 mm, its zero crossings are half a period apart
    within 3%, and after the shake it is back within 1 mm. (The anchors are set once a
    control period: a staircase of the sinusoid.)"""
    amplitude, frequency = 0.008, 2.0
    shake = (
        '{t = 0.5, t_end = 1.4, kind = "shake", target = "bridge", '
        f"amplitude = {amplitude}, frequency = {frequency}, axis = [0, 1, 0]}}"
    )
    twin = _run("bridge", seconds=2.0)
    shaken = _run("bridge", _disturb(shake), seconds=2.0)
    t = shaken["t"]
    dy = (shaken["support_pos"][:, :, 1] - twin["support_pos"][:, :, 1]).mean(axis=1)
    during = (t > 0.6) & (t < 1.45)
    phase = 2.0 * math.pi * frequency * (t[during] - 0.5)
    basis = np.stack([np.sin(phase), np.cos(phase)], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, dy[during], rcond=None)
    assert abs(math.hypot(a, b) - amplitude) < 0.1 * amplitude
    y = dy[during]
    crossing = np.flatnonzero(np.sign(y[1:]) != np.sign(y[:-1]))
    times = t[during][crossing] - y[crossing] / (y[crossing + 1] - y[crossing]) * 0.01
    assert abs(np.diff(times).mean() - 0.5 / frequency) < 0.03 * 0.5 / frequency
    assert np.abs(dy[t > 1.7]).max() < 0.001
    (event,) = shaken["events"]
    assert event["kind"] == "shake" and event["t_end"] == 1.5


@pytest.mark.parametrize(
    ("entry", "field", "reason"),
    [
        ('{t = 1.0, kind = "kick"}', "disturbances[0].kind", "not one of"),
        ('{t = 1.0, kind = "push"}', "disturbances[0].impulse", "either impulse"),
        (
            '{t = 1.0, kind = "push", impulse = [0, 0.1, 0], magnitude = 0.1}',
            "disturbances[0].impulse",
            "not both",
        ),
        ('{t = 1.0, kind = "push", impulse = [0, 0.1]}', "disturbances[0].impulse", "3 values"),
        (
            '{t = 1.0, kind = "push", impulse = [0, 0.1, 0], amplitude = 1}',
            "disturbances[0].amplitude",
            "takes no",
        ),
        ('{t = 1.0, kind = "wind", acceleration = 1, direction = [1, 0, 0]}', "t_end", "needs"),
        (
            '{t = 1.0, t_end = 0.5, kind = "wind", acceleration = 1, direction = [1, 0, 0]}',
            "disturbances[0].t_end",
            "after t",
        ),
        (
            '{t = 1.0, t_end = 2, kind = "wind", acceleration = 1, direction = [0, 0, 0]}',
            "disturbances[0].direction",
            "non-zero",
        ),
        (
            '{t = 1.0, t_end = 2, kind = "shake", target = "ground", amplitude = 0.01, '
            "frequency = 1, axis = [0, 0, 1]}",
            "disturbances[0].target",
            "this scene's: bridge",
        ),
        (
            '{t = 1.0, t_end = 2, kind = "shake", target = "bridge", amplitude = -1, '
            "frequency = 1, axis = [0, 0, 1]}",
            "disturbances[0].amplitude",
            "greater than 0",
        ),
    ],
)
def test_bad_disturbances_name_the_field(entry: str, field: str, reason: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_run("bridge", overrides=parse_overrides([_disturb(entry)]))
    assert field in str(err.value) and reason in str(err.value), str(err.value)


def test_the_issues_push_runs_and_bad_targets_exit_2(tmp_path: Path) -> None:
    """The `--set` of a list of inline tables from the issue (at t = 1 s here, to keep the
    run short) pushes the spider and writes the push to metrics.json's events; a push on a
    body the scene does not have is one line, exit 2, naming the field and the bodies it
    may name."""
    push = '{t = 1.0, kind = "push", impulse = [0.0, 0.02, 0.0]}'
    out = tmp_path / "pushed"
    args = ["run", "bridge", "--seconds", "1.2", "--no-video", "--out", str(out)]
    proc = skitter(*args, "--set", _disturb(push))
    assert proc.returncode == 0, proc.stderr
    (event,) = json.loads((out / "metrics.json").read_text())["events"]
    assert event["kind"] == "push" and event["impulse"] == [0.0, 0.02, 0.0]
    bad = '{t = 1.0, kind = "push", target = "board9", impulse = [0.0, 0.0, -0.01]}'
    proc = skitter(*args, "--set", _disturb(bad))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "disturbances[0].target" in lines[0] and "board6" in lines[0], lines[0]
