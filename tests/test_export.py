"""Export: the glb passes the Khronos validator, three.js plays it where the run went, the
BVH reads back to the same motion, the cloth deforms, bad run folders are one line."""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
JS = ROOT / "tests" / "js"
ENV = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
FPS = 30.0


def skitter(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "skitter", *args],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=600,
    )


def node(script: str, *args: str) -> dict:
    proc = subprocess.run(
        ["node", str(JS / script), *args], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Short runs exported at their end (`run --export all`)."""
    base = tmp_path_factory.mktemp("export")
    out = {}
    for scene, seconds in (("bridge", "2"), ("hammock", "2"), ("colony", "1")):
        folder = base / scene
        proc = skitter("run", scene, "--seconds", seconds, "--no-video", "--out", str(folder),
                       "--export", "all")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        out[scene] = folder
    return out


def _y_up(p: np.ndarray) -> np.ndarray:
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], -1)


@pytest.mark.parametrize("scene", ["bridge", "hammock", "colony"])
def test_the_validator_finds_no_error(runs: dict[str, Path], scene: str) -> None:
    report = node("validate.mjs", str(runs[scene] / "animation.glb"))
    assert report["numErrors"] == 0, report["messages"]


def _key_times(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from skitter.export.frames import key_frames

    keys = key_frames(t, FPS)
    return keys, t[keys] - t[0]


def test_three_plays_the_bridge_where_the_feet_went(runs: dict[str, Path]) -> None:
    folder = runs["bridge"]
    a = np.load(folder / "trajectory.npz")
    metrics = json.loads((folder / "metrics.json").read_text())
    keys, times = _key_times(a["t"])
    picks = np.linspace(0, len(keys) - 1, 5).round().astype(int)
    got = node("sample_node.mjs", str(folder / "animation.glb"), "L1_tip",
               *[f"{times[k]:.9f}" for k in picks])  # fmt: skip
    # The clip lasts the simulated time within one frame.
    assert abs(got["duration"] - metrics["sim_seconds"]) <= 1.0 / FPS
    leg = list(a["leg_names"]).index("L1")
    want = _y_up(a["kin_foot_pos"][keys[picks], leg])
    error = np.linalg.norm(np.array(got["positions"]) - want, axis=1)
    assert error.max() < 1e-3, error
    # It walked: the tip moved, so the match is not of a still pose.
    assert np.linalg.norm(want[-1] - want[0]) > 0.05


def test_a_crowd_names_each_tip_after_its_creature(runs: dict[str, Path]) -> None:
    folder = runs["colony"]
    a = np.load(folder / "trajectory.npz")
    keys, times = _key_times(a["t"])
    picks = [0, len(keys) // 2, len(keys) - 1]
    got = node("sample_node.mjs", str(folder / "animation.glb"), "ant3_L1_tip",
               *[f"{times[k]:.9f}" for k in picks])  # fmt: skip
    leg = list(a["ant3.leg_names"]).index("L1")
    want = _y_up(a["ant3.kin_foot_pos"][keys[picks], leg])
    assert np.linalg.norm(np.array(got["positions"]) - want, axis=1).max() < 1e-3
    names = _glb_json(folder / "animation.glb")["nodes"]
    for n in names:
        assert re.fullmatch(r"[A-Za-z0-9_-]+", n["name"]), n["name"]


def _glb_json(path: Path) -> dict:
    data = path.read_bytes()
    magic, version, total = struct.unpack_from("<4sII", data)
    assert (magic, version, total) == (b"glTF", 2, len(data))
    length, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    return json.loads(data[20 : 20 + length])


def _glb_accessor(path: Path, doc: dict, index: int) -> np.ndarray:
    data = path.read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    binary = data[20 + length + 8 :]
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
    raw = binary[view["byteOffset"] : view["byteOffset"] + view["byteLength"]]
    return np.frombuffer(raw, dtype=np.float32).reshape(acc["count"], width)


def test_the_hammock_cloth_deforms_as_the_run_sagged(runs: dict[str, Path]) -> None:
    """The cloth is skinned: its middle node's track in the glb dips as the cloth did."""
    folder = runs["hammock"]
    a = np.load(folder / "trajectory.npz")
    path = folder / "animation.glb"
    doc = _glb_json(path)
    assert doc["skins"] and len(doc["skins"][0]["joints"]) == a["cloth_pos"].shape[1]
    n = a["cloth_pos"].shape[1]
    side = round(np.sqrt(n))
    middle = (side // 2) * side + side // 2
    joint = doc["skins"][0]["joints"][middle]
    channel = next(
        c for c in doc["animations"][0]["channels"]
        if c["target"] == {"node": joint, "path": "translation"}
    )  # fmt: skip
    sampler = doc["animations"][0]["samplers"][channel["sampler"]]
    track = _glb_accessor(path, doc, sampler["output"])  # (K, 3), y up
    keys, _ = _key_times(a["t"])
    want = _y_up(a["cloth_pos"][keys, middle])
    assert np.abs(track - want).max() < 1e-6
    # Its depth below the pinned ends: at the start, the settled sag metrics.json reports;
    # at its deepest, the loaded maximum, each within 10%.
    sag = json.loads((folder / "metrics.json").read_text())["support_sag_m"]
    anchor = float(a["support_anchor_height"])
    assert abs((anchor - track[0, 1]) - sag["rest"]) <= 0.1 * sag["rest"]
    assert abs((anchor - track[:, 1].min()) - sag["loaded_max"]) <= 0.1 * sag["loaded_max"]
    assert track[0, 1] - track[:, 1].min() > 0.01  # it visibly deforms under the spider


def _parse_bvh(text: str) -> tuple[list[dict], np.ndarray, float]:
    """Joints (name, parent, offset, channels, end site) in file order, motion, frame time."""
    head, motion = text.split("MOTION")
    joints: list[dict] = []
    stack: list[int] = []
    pending_end = False
    for line in head.splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] in ("ROOT", "JOINT"):
            joints.append({"name": words[1], "parent": stack[-1] if stack else None, "end": None})
        elif words[0] == "End":
            pending_end = True
        elif words[0] == "{":
            stack.append(len(joints) - 1 if not pending_end else -1)
        elif words[0] == "}":
            stack.pop()
        elif words[0] == "OFFSET":
            v = np.array([float(x) for x in words[1:4]])
            if pending_end:
                joints[[s for s in stack if s >= 0][-1]]["end"] = v
                pending_end = False
            else:
                joints[-1]["offset"] = v
        elif words[0] == "CHANNELS":
            joints[-1]["channels"] = words[2:]
    lines = motion.strip().splitlines()
    frames = int(lines[0].split(":")[1])
    frame_time = float(lines[1].split(":")[1])
    values = np.array([[float(x) for x in ln.split()] for ln in lines[2:]])
    assert values.shape[0] == frames
    return joints, values, frame_time


def _axis(axis: str, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros((*angle.shape, 3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R[..., i, i] = 1
    R[..., j, j], R[..., j, k], R[..., k, j], R[..., k, k] = c, -s, s, c
    return R


def test_the_bvh_reads_back_to_the_recorded_motion(runs: dict[str, Path]) -> None:
    folder = runs["bridge"]
    a = np.load(folder / "trajectory.npz")
    joints, values, frame_time = _parse_bvh((folder / "skeleton.bvh").read_text())
    keys, _ = _key_times(a["t"])
    assert values.shape[0] == len(keys) and abs(frame_time - 1.0 / FPS) < 1e-6
    assert len(joints) == len(a["part_names"])
    # Forward kinematics of the file: the root's path and L1's foot where the run had them.
    column, world = 0, []
    for j in joints:
        n = len(j["channels"])
        v = values[:, column : column + n]
        column += n
        rot = np.eye(3)
        for name, angle in zip(j["channels"][-3:], np.radians(v[:, -3:].T), strict=True):
            rot = rot @ _axis(name[0], angle)
        if j["parent"] is None:
            assert j["channels"][:3] == ["Xposition", "Yposition", "Zposition"]
            world.append((v[:, :3], rot))
        else:
            pp, pr = world[j["parent"]]
            world.append((pp + pr @ j["offset"], pr @ rot))
    assert column == values.shape[1]
    root = world[0][0]
    assert np.abs(root - _y_up(a["kin_body_pos"][keys])).max() < 1e-4
    last = next(i for i, j in enumerate(joints) if j["name"] == "L1_seg3")
    pos, rot = world[last]
    tip = pos + rot @ joints[last]["end"]
    leg = list(a["leg_names"]).index("L1")
    error = np.linalg.norm(tip - _y_up(a["kin_foot_pos"][keys, leg]), axis=1)
    assert error.max() < 1e-3, error.max()


def _assert_one_line_exit_2(proc: subprocess.CompletedProcess[str], needle: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("skitter: error:"), proc.stderr
    assert needle in lines[0], lines[0]


def test_a_bad_run_folder_is_one_line(runs: dict[str, Path], tmp_path: Path) -> None:
    _assert_one_line_exit_2(skitter("export", str(tmp_path / "none")), "no such folder")
    empty = tmp_path / "empty"
    empty.mkdir()
    _assert_one_line_exit_2(skitter("export", str(empty)), "trajectory.npz")
    # A run recorded before export existed: its trajectory lacks the poses.
    old = tmp_path / "old"
    shutil.copytree(runs["bridge"], old)
    with np.load(old / "trajectory.npz") as data:
        kept = {k: data[k] for k in data.files if k != "kin_part_pos"}
    np.savez(old / "trajectory.npz", **kept)
    before = (old / "animation.glb").read_bytes()
    _assert_one_line_exit_2(skitter("export", str(old)), "kin_part_pos")
    assert (old / "animation.glb").read_bytes() == before  # nothing half-written over it
    _assert_one_line_exit_2(skitter("export", str(runs["bridge"]), "--fps", "0"), "--fps")
    assert not list(runs["bridge"].glob(".animation*"))  # no temporary file left


def test_export_writes_where_asked(runs: dict[str, Path], tmp_path: Path) -> None:
    target = tmp_path / "walk.glb"
    proc = skitter("export", str(runs["bridge"]), "--model", "dynamic", "--fps", "10",
                   "--out", str(target))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    doc = _glb_json(target)
    t = np.load(runs["bridge"] / "trajectory.npz")["t"]
    times = _glb_accessor(target, doc, doc["animations"][0]["samplers"][0]["input"])
    assert len(times) == int((t[-1] - t[0]) * 10 + 1e-9) + 1 + 1  # every 0.1 s, and the end
