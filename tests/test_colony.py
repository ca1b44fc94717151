"""Many creatures in one scene: ten ants cross the bridge in a column (`colony`), and two
spiders share open ground (`tests/data/pair.toml`).

The colony is run once, through the command's own path (`run_scene`, no video), and every
figure is recomputed from its trajectory.npz, as in test_creatures.py: each ant crosses
with status ok, the supports carry the whole column's weight, and the bridge sags deeper
under the column than under the lone ant of `ant_bridge`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from skitter.backend import make_backend
from skitter.backend.mjcf import bridge_layout
from skitter.cli import main, run_scene
from skitter.config.load import find_file, load_run
from skitter.kinematics import LegChains
from skitter.metrics import compute_metrics, creature_arrays, support_sag
from skitter.morphology import resolve
from skitter.simulation import Simulation

DATA = Path(__file__).parent / "data"
PAIR = str(DATA / "pair.toml")
ANTS = [f"ant{i}" for i in range(10)]

Run = tuple[dict[str, Any], dict[str, np.ndarray], Path]


@pytest.fixture(scope="module")
def colony(tmp_path_factory: pytest.TempPathFactory) -> Run:
    """The colony scene run to its end, its metrics.json and trajectory.npz read back."""
    out = tmp_path_factory.mktemp("colony") / "run"
    run_scene("colony", out=out, video=False)
    metrics = json.loads((out / "metrics.json").read_text())
    with np.load(out / "trajectory.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    return metrics, arrays, out


def test_all_ten_cross_the_bridge(colony: Run) -> None:
    """Every ant ends ok, its root walks from before the first post to past the far one
    (the whole span), its net distance (recomputed) is at least 80% of the post gap, and it
    keeps to the 0.36 m boards."""
    metrics, a, _ = colony
    scene = load_run("colony").scene
    assert scene.bridge is not None
    gap, x0 = bridge_layout(scene.bridge).gap, scene.bridge.start[0]
    assert metrics["status"] == "ok", metrics["reason"]
    assert [str(n) for n in a["creature_names"]] == ANTS
    assert [c["name"] for c in metrics["creatures"]] == ANTS
    for entry in metrics["creatures"]:
        name = entry["name"]
        assert entry["status"] == "ok", (name, entry["reason"])
        body = a[f"{name}.body_pos"]
        distance = float((body[-1] - body[0]) @ a[f"{name}.walk_dir"])
        assert abs(distance - entry["distance_m"]) < 1e-9
        assert distance >= 0.8 * gap, name
        assert body[0, 0] < x0 and body[-1, 0] > x0 + gap, name
        assert np.abs(body[:, 1]).max() < 0.1, name
    # The bridge goes on: an ant that took a fold of the sagging boards for a drop walked on
    # once it looked again (control/edge.py `recheck`); none ends standing mid-bridge.
    for name in ANTS:
        actions = [e["action"] for e in metrics["events"] if e.get("creature") == name]
        assert actions.count("stop") == actions.count("resume"), (name, actions)


def test_the_supports_carry_the_whole_column(colony: Run) -> None:
    """The top-level ratio is the supports' force on all ten over the weight of all ten,
    in [0.9, 1.1]; recomputed from the arrays (the crowd's support force is the sum of the
    ants' own), and each ant's own ratio is in that range too."""
    metrics, a, _ = colony
    up = a["world_up"]
    g = 9.81
    own = [a[f"{name}.support_force"] for name in ANTS]
    assert np.allclose(a["support_force"], np.sum(own, axis=0))
    walking = a["walking"]
    assert np.array_equal(walking, np.any([a[f"{n}.walking"] for n in ANTS], axis=0))
    mass = sum(c["creature_mass_kg"] for c in metrics["creatures"])
    assert abs(mass - metrics["creature_mass_kg"]) < 1e-12
    ratio = float((a["support_force"][walking] @ up).mean() / (mass * g))
    assert abs(ratio - metrics["weight_support_ratio"]) < 1e-9
    assert 0.9 <= ratio <= 1.1
    for entry in metrics["creatures"]:
        assert 0.9 <= entry["weight_support_ratio"] <= 1.1, entry["name"]


def test_each_ants_metrics_are_its_arrays_alone(colony: Run) -> None:
    """An ant's entry in metrics.json is what `compute_metrics` gives for its own arrays
    (the shared ones and its prefixed ones), as for a scene with it alone; its start delay
    kept it standing until then."""
    metrics, a, _ = colony
    for entry in metrics["creatures"]:
        own = creature_arrays(a, entry["name"])
        info = {**entry, "gravity": 9.81}
        again = compute_metrics(own, info)
        for key in ("distance_m", "weight_support_ratio", "foot_slip_m", "gait"):
            assert json.loads(json.dumps(again[key])) == entry[key], (entry["name"], key)
        walking_from = float(own["t"][own["walking"]][0])
        assert walking_from == pytest.approx(0.5 + entry["start_delay_s"], abs=0.011)


def test_the_bridge_sags_deeper_under_the_column(colony: Run) -> None:
    """The deepest sag of the loaded bridge exceeds the lone ant's on ant_bridge, both
    recomputed from the support points; at the deepest moment several ants are on it."""
    metrics, a, _ = colony
    sag = support_sag(a)
    assert sag == pytest.approx(metrics["support_sag_m"])
    lone = Simulation(load_run("ant_bridge"))
    alone = support_sag(lone.execute(lone.run.scene.seconds).arrays)
    assert sag["rest"] == pytest.approx(alone["rest"], abs=1e-3)  # the same bridge
    assert sag["loaded_max"] > alone["loaded_max"] + 0.01
    deepest = int(np.argmax(a["support_anchor_height"] - (a["support_pos"] @ a["world_up"]).min(1)))
    x = np.array([a[f"{n}.body_pos"][deepest, 0] for n in ANTS])
    scene = load_run("colony").scene
    assert scene.bridge is not None
    gap = bridge_layout(scene.bridge).gap
    assert ((x > 0.0) & (x < gap)).sum() >= 3


def test_the_run_folder_reproduces_the_run(colony: Run, tmp_path: Path) -> None:
    """scene.resolved.toml names one resolved creature file for the ten ants; run again
    from the folder, it gives the same arrays (its first second, bit for bit)."""
    _, a, out = colony
    files = sorted(p.name for p in out.iterdir() if p.suffix == ".toml")
    assert files == ["creature.ant.resolved.toml", "scene.resolved.toml"]
    again = tmp_path / "again"
    cwd = Path.cwd()
    try:
        os.chdir(out)
        run_scene("scene.resolved.toml", seconds=1.0, out=again, video=False)
    finally:
        os.chdir(cwd)
    with np.load(again / "trajectory.npz") as npz:
        n = len(npz["t"])
        for key in npz.files:
            if npz[key].ndim and len(npz[key]) == n and len(a[key]) > n:
                assert np.array_equal(npz[key], a[key][:n], equal_nan=True), key


def test_creature_and_its_overrides_reach_every_entry() -> None:
    """`--creature` replaces every entry's creature and `--set creature.*` changes every
    creature file; `--set creatures.<i>.*` one entry."""
    run = load_run(PAIR, "ant", {"creature.mass_scale": 2.0, "creatures.1.start_delay": 0.2})
    assert [m.run.creature.name for m in run.members] == ["ant", "ant"]
    assert all(m.run.creature.mass_scale == 2.0 for m in run.members)
    assert [m.start_delay for m in run.members] == [0.0, 0.2]
    assert run.members[0].run.scene.goal is not None and run.members[1].run.scene.goal is None


def test_the_model_prefixes_each_creature_and_none_touch() -> None:
    """Every element of each creature in a model of several begins with its name, and the
    creatures' collision bits never pair one creature with another."""
    sim = Simulation(load_run(PAIR))
    m = sim.backend.model
    bodies = [m.body(i).name for i in range(m.nbody)]
    geoms = [m.geom(i).name for i in range(m.ngeom)]
    creature = np.zeros(m.ngeom, dtype=bool)
    for view, name in zip(sim.backend.creatures, ("left", "right"), strict=True):
        h = view.handle
        mine = [n for n, inside in zip(bodies, h.in_creature, strict=True) if inside]
        assert mine and all(n.startswith(f"{name}_") for n in mine)
        assert all(
            n.startswith(f"{name}_") for n, c in zip(geoms, h.creature_geom, strict=True) if c and n
        )
        creature |= h.creature_geom
    a, b = m.geom_contype[creature], m.geom_conaffinity[creature]
    assert not ((a[:, None] & b[None, :]) != 0).any()


def test_one_creature_in_creatures_runs_as_a_scene_of_its_own(tmp_path: Path) -> None:
    """A [[creatures]] list of one is not prefixed: its model is byte for byte that of the
    same scene written with one creature, and it walks the same, bit for bit."""
    entry = {"name": "solo", "start": {"position": [0.0, 0.0]}, "command": {"forward": 0.15}}
    listed = Simulation(load_run(PAIR, overrides={"creatures": [entry]}))
    text = (DATA / "pair.toml").read_text().split("[[creatures]]")[0]
    single = tmp_path / "pair.toml"
    single.write_text(
        text
        + "[start]\nposition = [0.0, 0.0]\n[command]\nforward = 0.15\n[video]\ndistance = 1.4\n"
    )
    own = Simulation(load_run(str(single)))
    assert listed.backend.xml == own.backend.xml
    a, b = listed.execute(1.0).arrays, own.execute(1.0).arrays
    for key, value in b.items():
        mine = a[f"solo.{key}"] if f"solo.{key}" in a else a[key]
        assert np.array_equal(mine, value, equal_nan=value.dtype.kind == "f"), key


def test_two_simulations_side_by_side() -> None:
    """Two simulations of the two-spider scene, ticked in turn in one process, each end in
    exactly the engine state one run alone ends in: nothing is shared between them."""
    alone = Simulation(load_run(PAIR))
    alone.execute(1.5)
    one, two = Simulation(load_run(PAIR)), Simulation(load_run(PAIR))
    for _ in range(150):
        for sim in (one, two):
            _, tick, _ = sim.control_tick()
            sim.physics_steps(tick)
    for sim in (one, two):
        assert np.array_equal(sim.backend.data.qpos, alone.backend.data.qpos)
        assert np.array_equal(sim.backend.data.qvel, alone.backend.data.qvel)


def test_an_arrived_creature_stands_while_the_other_walks(tmp_path: Path) -> None:
    """In the pair, `left` reaches its waypoint and stands there (status arrived) while
    `right`, which started 0.5 s later, walks on; the run ends ok at its time."""
    out = tmp_path / "pair"
    metrics = run_scene(PAIR, out=out, video=False)
    assert metrics["status"] == "ok"
    left, right = metrics["creatures"]
    assert (left["status"], right["status"]) == ("arrived", "ok")
    arrived = left["path"]["time_to_arrive_s"]
    assert left["path"]["arrived"] and 1.0 < arrived < 2.6
    with np.load(out / "trajectory.npz") as a:
        t, pos = a["t"], a["left.body_pos"]
        # Within the arrive radius of its waypoint, it slows (the command ramps) and stands.
        assert np.hypot(*(pos[t >= arrived][0, :2] - [0.3, 0.3])) < 0.06 + 0.01
        assert np.ptp(pos[t >= arrived + 0.4, 0]) < 0.01
        right_x = a["right.body_pos"][:, 0]
        start = int(np.searchsorted(t, 1.0 - 1e-9))
        assert np.ptp(right_x[:start]) < 0.01  # it stood through its delay
        assert right_x[-1] - right_x[start] > 0.15


ENTRY = '[[creatures]]\nname = "c"\n[creatures.start]\nposition = [0.0, 0.9]\n'


@pytest.mark.parametrize(
    ("where", "edit", "field"),
    [
        (
            "end",
            '[[creatures]]\nname = "left"\n[creatures.start]\nposition = [0, 1]',
            "creatures[2].name",
        ),
        (
            "end",
            '[[creatures]]\nname = "a/b"\n[creatures.start]\nposition = [0, 1]',
            "creatures[2].name",
        ),
        ("end", "[start]\nposition = [0.0, 0.0]", "start"),
        ("top", 'creature = "ant"', "creature"),
        ("top", "creatures = []", "creatures"),
        (
            "end",
            ENTRY.replace("[creatures.start]", "start_delay = -1.0\n[creatures.start]"),
            "creatures[2].start_delay",
        ),
        (
            "end",
            ENTRY.replace("[creatures.start]", "foo = 1\n[creatures.start]"),
            "creatures[2].foo",
        ),
        ("end", ENTRY.replace("[creatures.start]", 'creature = "nope"\n[creatures.start]'), "nope"),
        ("end", ENTRY + "[creatures.command]\nforward = 5.0", "creatures[2].command"),
        ("end", ENTRY + "direction = [0.0, 0.0]", "creatures[2].start.direction"),
        (
            "end",
            ENTRY.replace("name", "start_delay = 0.1\nname") + "[creatures.goal]\n"
            "waypoints = [[1.0, 1.0]]",
            "creatures[2].goal.waypoints[0]",
        ),
    ],
)
def test_bad_creatures_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str, edit: str, field: str
) -> None:
    """Bad [[creatures]] input: exit 2, one line naming the file and the field, no output."""
    text = (DATA / "pair.toml").read_text()
    if where == "top":
        text = text.replace("seconds = 3.0\n", f"seconds = 3.0\n{edit}\n")
        if edit.startswith("creatures"):
            text = text.split("[[creatures]]")[0] + "[video]\ndistance = 1.4\n"
    else:
        text += "\n" + edit + "\n"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["run", str(path), "--no-video", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("skitter: error: "), err
    assert field in err[0], err[0]
    assert not (tmp_path / "o").exists()


def test_creatures_of_two_scales_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The creatures of one scene share a scale (contacts and rates follow it)."""
    small = tmp_path / "small.toml"
    small.write_text(
        find_file("spider", "creatures").read_text().replace("scale = 1.0", "scale = 0.5", 1)
    )
    text = (
        (DATA / "pair.toml").read_text().replace('creature = "spider"', f'creature = "{small}"', 1)
    )
    path = tmp_path / "scales.toml"
    path.write_text(text)
    code = main(["run", str(path), "--no-video", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1 and "share one scale" in err[0], err


def test_the_first_creature_to_fail_ends_the_run_and_the_record_is_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`right`, started under a ceiling with friction alone (no foot constraints), drops
    from it: the run ends there (exit 1, status fell), the reason names it, `left` on the
    ground is still ok, and everything recorded until then is published, for both."""
    out = tmp_path / "out"
    code = main(
        [
            "run", PAIR, "--no-video", "--out", str(out),
            "--set", 'terrain=[{name="roof", pos=[0.8, -1.0, 0.62], size=[1.4, 0.6, 0.02]}]',
            "--set", "creatures.1.start={position=[0.0, -1.0, 0.5], up=[0.0, 0.0, -1.0]}",
            "--set", "control.foot_constraints=false",
        ]
    )  # fmt: skip
    err = capsys.readouterr().err.splitlines()
    assert code == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "fell"
    assert metrics["reason"].startswith("right: the body dropped")
    assert err == [f"run ended early: {metrics['reason']}"]
    left, right = metrics["creatures"]
    assert (left["status"], right["status"]) == ("ok", "fell")
    assert right["reason"] == metrics["reason"].removeprefix("right: ")
    with np.load(out / "trajectory.npz") as a:
        n = len(a["t"])
        assert 5 < n < 300
        assert a["left.body_pos"].shape == a["right.body_pos"].shape == (n, 3)
        assert a["right.body_pos"][-1, 2] < a["right.body_pos"][0, 2] - 0.05  # dropping


def test_grips_on_a_shared_support_add_up() -> None:
    """Two creatures gripping the same board: its torque is the sum of both reactions, and
    each creature's next grip replaces only its own."""
    run = load_run("colony")
    morph = resolve(run.creature)
    chains = LegChains.of(morph)
    world = make_backend("mujoco", run.scene, crowd=[("a_", morph, chains), ("b_", morph, chains)])
    a, b = world.creatures
    board = [world.model.body(f"board{i}").id for i in (1, 2)]
    torques = world.data.xfrc_applied[:, 3:]
    ta, tb = np.array([0.0, 0.2, 0.0]), np.array([0.1, 0.0, 0.4])
    a.apply_grip_torque(ta, np.array([board[0], board[0]]))
    b.apply_grip_torque(tb, np.array([board[0], board[1]]))
    assert np.allclose(torques[board[0]], -ta - tb / 2)
    assert np.allclose(torques[board[1]], -tb / 2)
    a.apply_grip_torque(np.zeros(3), np.zeros(0, dtype=int))
    assert np.allclose(torques[board[0]], -tb / 2) and np.allclose(torques[board[1]], -tb / 2)
    assert np.allclose(torques[a.handle.root_body], 0.0)
    assert np.allclose(torques[b.handle.root_body], tb)
