"""Blender opens the export: bpy (Blender 5.2 as a Python module, in its own Python 3.13
venv, `.venv-blender`, built by `make blender`) imports a short bridge run's animation.glb
and skeleton.bvh (tests/blender/check_import.py), and the motion it reads is the run's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skitter.export.frames import key_frames

ROOT = Path(__file__).resolve().parents[1]
BLENDER_PYTHON = ROOT / ".venv-blender" / "bin" / "python"
SCRIPT = ROOT / "tests" / "blender" / "check_import.py"
ENV = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
FPS = 30.0
TOLERANCE = 2e-3  # metres


def skitter(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "skitter", *args], capture_output=True,
                          text=True, env=ENV, timeout=600)  # fmt: skip


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray, dict]:
    """A 3 s bridge run, exported, and what Blender read from it at five key frames."""
    assert BLENDER_PYTHON.is_file(), "no .venv-blender: `make blender` builds it"
    folder = tmp_path_factory.mktemp("blender") / "bridge"
    proc = skitter("run", "bridge", "--seconds", "3", "--no-video", "--out", str(folder))
    assert proc.returncode == 0, proc.stderr
    proc = skitter("export", str(folder), "--format", "all", "--fps", str(int(FPS)))
    assert proc.returncode == 0, proc.stderr
    t = np.load(folder / "trajectory.npz")["t"]
    keys = key_frames(t, FPS)
    picks = np.linspace(0, len(keys) - 1, 5).round().astype(int)
    times = t[keys[picks]] - t[keys[0]]
    proc = subprocess.run(
        [str(BLENDER_PYTHON), str(SCRIPT), str(folder), str(FPS), *[f"{x:.9f}" for x in times]],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return folder, keys[picks], json.loads(line.removeprefix("RESULT "))


def test_blender_plays_the_glb_where_the_feet_went(
    imported: tuple[Path, np.ndarray, dict],
) -> None:
    folder, picks, got = imported
    a = np.load(folder / "trajectory.npz")
    keys = key_frames(a["t"], FPS)
    glb = got["glb"]
    # One action, keyed from frame 0 (the clip's start) to the last key frame at 30 fps: the
    # run's length in frames, within one frame of the simulated time.
    duration = float(a["t"][keys[-1]] - a["t"][keys[0]])
    assert glb["action_range"][0] == pytest.approx(0.0, abs=1e-6)
    assert glb["action_range"][1] == pytest.approx(duration * FPS, abs=1e-3)
    sim = json.loads((folder / "metrics.json").read_text())["sim_seconds"]
    assert abs(glb["action_range"][1] - sim * FPS) <= 1.0
    # Blender's world is z up, as the engine's: the importer turned the glb's y up back.
    leg = list(a["leg_names"]).index("L1")
    want = a["kin_foot_pos"][picks, leg]
    error = np.linalg.norm(np.array(glb["positions"]) - want, axis=1)
    assert error.max() < TOLERANCE, error
    assert np.linalg.norm(want[-1] - want[0]) > 0.05  # it walked: not a still pose


def test_blender_reads_the_bvh_skeleton_and_the_root_path(
    imported: tuple[Path, np.ndarray, dict],
) -> None:
    folder, _, got = imported
    a = np.load(folder / "trajectory.npz")
    keys = key_frames(a["t"], FPS)
    bvh = got["bvh"]
    text = (folder / "skeleton.bvh").read_text()
    joints = text.count("ROOT ") + text.count("JOINT ")
    # One bone per BVH joint (the root, each leg segment, trunk and appendage), one frame
    # per key frame from frame 1, at the file's rate.
    assert bvh["bones"] == joints and bvh["root"] == "creature"
    assert bvh["action_range"] == [1, len(keys)]
    assert bvh["frame_start"] == 1 and bvh["frame_end"] >= len(keys)
    assert bvh["fps"] == pytest.approx(FPS, rel=1e-4)
    error = np.linalg.norm(np.array(bvh["root_path"]) - a["kin_body_pos"][keys], axis=1)
    assert error.max() < TOLERANCE, error
    assert np.linalg.norm(a["kin_body_pos"][keys[-1]] - a["kin_body_pos"][keys[0]]) > 0.1
