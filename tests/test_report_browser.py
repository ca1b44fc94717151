"""The report page in a browser: headless chromium (the system's, driven by playwright-core
from tests/js/check_page.mjs) opens report.html from disk and the page works offline."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
JS = ROOT / "tests" / "js"
ENV = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
PLOTS = ("gait", "forces", "sag", "slip", "speed")


def chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    assert found, "no chromium: scripts/system-deps.sh installs it (apt-get install chromium)"
    return found


@pytest.fixture(scope="module")
def seen(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    folder = tmp_path_factory.mktemp("browser") / "bridge"
    for args in (("run", "bridge", "--seconds", "2", "--no-video", "--out", str(folder)),
                 ("report", str(folder))):  # fmt: skip
        proc = subprocess.run([sys.executable, "-m", "skitter", *args], capture_output=True,
                              text=True, env=ENV, timeout=600)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    page = folder / "report.html"
    proc = subprocess.run(["node", str(JS / "check_page.mjs"), chromium(), str(page)],
                          capture_output=True, text=True, timeout=180)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return page, json.loads(proc.stdout)


def test_the_page_loads_without_errors_or_requests(seen: tuple[Path, dict]) -> None:
    page, got = seen
    assert got["errors"] == []
    # The one request is the page itself; data: URLs (the plots, the glb) are not fetched.
    assert [u for u in got["requests"] if not u.startswith("data:")] == [page.as_uri()]
    assert got["webgl"]


def test_the_player_draws_and_the_scrubber_moves_it(seen: tuple[Path, dict]) -> None:
    _, got = seen
    assert got["duration"] > 1.5  # the clip of the 2 s run is loaded
    canvas = got["canvas"]
    assert canvas["width"] > 300 and canvas["height"] > 200
    # Drawn: a rendered scene has many colours, a blank canvas one.
    assert min(canvas["colours"]) > 50, canvas
    # The scrubber at 0 and at 0.6 of the clip: the time shown and the picture change.
    assert got["times"][0] == "0.00 s" and got["times"][1] != got["times"][0]
    assert canvas["changed_fraction"] > 0.01, canvas


def test_every_plot_image_loads(seen: tuple[Path, dict]) -> None:
    _, got = seen
    images = {i["id"]: i for i in got["images"]}
    assert sorted(images) == sorted(f"plot-{name}" for name in PLOTS)
    for image in images.values():
        assert image["complete"] and image["naturalWidth"] > 0 and image["naturalHeight"] > 0
