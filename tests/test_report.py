"""The report: five labelled plots and one self-contained page that fetches nothing."""

from __future__ import annotations

import base64
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest

ENV = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def skitter(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "skitter", *args], capture_output=True, text=True, env=ENV,
        timeout=600,
    )  # fmt: skip


@pytest.fixture(scope="module")
def reported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("report") / "bridge"
    proc = skitter("run", "bridge", "--seconds", "2", "--no-video", "--out", str(folder))
    assert proc.returncode == 0, proc.stderr
    proc = skitter("report", str(folder))
    assert proc.returncode == 0, proc.stderr
    return folder


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_every_plot_is_written(reported: Path) -> None:
    for name in ("gait", "forces", "sag", "slip", "speed"):
        width, height = _png_size((reported / f"{name}.png").read_bytes())
        assert width >= 600 and height >= 300, (name, width, height)


def test_the_page_is_whole_and_offline(reported: Path) -> None:
    page = (reported / "report.html").read_text(encoding="utf-8")
    # Nothing is loaded from elsewhere: no src or href to a file or a network address.
    assert not re.search(r"""<(script|link|img|iframe)[^>]+(src|href)=["'](?!data:)""", page)
    assert "default-src 'none'" in page  # and the page forbids fetching anything
    # The player has its controls, three.js inlined, and the glb embedded.
    for needle in ('id="play"', 'id="scrub"', "skitterPlayer(", "WebGLRenderer"):
        assert needle in page, needle
    glb = (reported / "animation.glb").read_bytes()
    assert base64.b64encode(glb).decode() in page
    # Each plot is embedded as the file written beside it, and the metrics are tabled.
    for name in ("gait", "forces", "sag", "slip", "speed"):
        png = (reported / f"{name}.png").read_bytes()
        assert f"base64,{base64.b64encode(png).decode()}" in page
    assert "weight_support_ratio" in page and "foot_slip_m.median" in page


def test_report_of_a_folder_without_a_run_is_one_line(tmp_path: Path) -> None:
    proc = skitter("report", str(tmp_path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "metrics.json" in lines[0] and lines[0].startswith("skitter:")
