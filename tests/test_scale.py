"""The spider from ant size to dog size: it walks truthfully at every scale (similarity.py),
and a scale the scene cannot hold is refused in one line.

Tolerances, as fractions of the body length: median foot slip under 1.5%, mean kinematic-
dynamic divergence under 5%; the supports carry 0.9-1.1 of the weight.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from skitter.cli import main

SCALES = (0.03, 0.1, 1.0, 3.0, 10.0)
BRIDGE_LARGEST = 1.15  # the spider's feet span 0.311 m x scale; the boards are 0.36 m wide
NOMINAL_SPEED = 0.2  # m/s at scale 1: stride_length / (duty_factor x period)


def _run(capsys, tmp_path: Path, scene: str, scale: float, seconds: float, *sets: str) -> dict:
    out = tmp_path / f"{scene}_{scale:g}"
    args = ["run", scene, "--no-video", "--seconds", str(seconds), "--out", str(out)]
    for item in (f"creature.scale={scale}", *sets):
        args += ["--set", item]
    code = main(args)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads((out / "metrics.json").read_text())


def _assert_walks(m: dict, scale: float, missed: int = 0) -> None:
    length = m["body_length_m"]
    assert length == pytest.approx(0.159 * scale)
    assert m["status"] == "ok", m["reason"]
    assert m["foot_slip_m"]["median"] < 0.015 * length
    assert m["kin_dyn_divergence_m"]["mean"] < 0.05 * length
    assert 0.9 <= m["weight_support_ratio"] <= 1.1
    assert sum(m["footholds_missed"].values()) <= missed, m["footholds_missed"]


@pytest.mark.parametrize("scale", SCALES)
def test_flat_at_every_scale(capsys, tmp_path: Path, scale: float) -> None:
    # The flat scene's 0.15 m/s is 75% of the nominal speed at scale 1; the same Froude
    # number at every scale is 75% of the nominal speed there, which goes with sqrt(scale).
    speed = 0.75 * NOMINAL_SPEED * math.sqrt(scale)
    m = _run(capsys, tmp_path, "flat", scale, 3.5, f"command.forward={speed:.6g}")
    _assert_walks(m, scale)
    # It walks: more than half the commanded distance over the 3 s after standing.
    assert m["distance_m"] > 0.5 * speed * 3.0


def test_bridge_at_ant_size_crosses_a_seam_between_boards(capsys, tmp_path: Path) -> None:
    # Started on the middle board, 1 cm before its seam with the next (x = 0.61 m): the
    # 2.4 mm seam is half the 4.8 mm spider's length, and its feet step across it. (It
    # cannot step from the first landing onto the boards: see the refusal below.)
    m = _run(capsys, tmp_path, "bridge", 0.03, 4.0, "start.position=[0.6, 0.0]")
    _assert_walks(m, 0.03)
    assert m["distance_m"] > 0.08


def test_bridge_at_the_largest_scale_it_holds(capsys, tmp_path: Path) -> None:
    m = _run(capsys, tmp_path, "bridge", BRIDGE_LARGEST, 9.0)
    # The outer feet stand 6 mm inside the boards' edges: one may miss a foothold there.
    _assert_walks(m, BRIDGE_LARGEST, missed=2)
    assert m["distance_m"] > 1.2  # across the hanging boards
    assert m["support_sag_m"]["loaded_max"] > m["support_sag_m"]["rest"] + 0.03


@pytest.mark.parametrize(
    ("scale", "needles"),
    [
        (1.2, ["spider: scale:", "0.36 m boards", "largest scale that fits is 1.15"]),
        (3.0, ["spider: scale:", "bridge.board_size[1]"]),
        (0.03, ["spider: scale:", "mm gap", "bridge.rope_stiffness", "start it on the boards"]),
    ],
)
def test_bridge_refuses_a_scale_it_cannot_hold(
    capsys, tmp_path: Path, scale: float, needles: list[str]
) -> None:
    out = tmp_path / "refused"
    code = main(
        ["run", "bridge", "--no-video", "--out", str(out), "--set", f"creature.scale={scale}"]
    )
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("skitter: error: ")
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not out.exists()
