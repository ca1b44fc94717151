"""`skitter view` in a real window on a virtual X screen, steered with real key presses."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from xserver import grab, missing_tools, virtual_display, wait_for_window, xdotool

pytestmark = pytest.mark.skipif(
    bool(missing_tools()), reason=f"needs {', '.join(missing_tools())} (scripts/system-deps.sh)"
)


def _brown(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r < 130) & (r > g + 15) & (g > b) & (r - b > 30)


def _cyan(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (b > 130) & (g > 110) & (b > r + 40)


def _first_frame_with_spider(display: str, window: str, seconds: float = 30.0) -> np.ndarray:
    """The window's image, once something brown is drawn in its middle (or after
    `seconds`): on a loaded host the first frames can take seconds to come."""
    deadline = time.monotonic() + seconds
    while True:
        img = grab(display, window)
        h, w, _ = img.shape
        if _brown(img)[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4].any():
            return img
        if time.monotonic() > deadline:
            return img
        time.sleep(0.5)


def test_keys_turn_the_creature_and_the_window_shows_it(tmp_path) -> None:
    log = tmp_path / "viewer.json"
    with virtual_display() as display:
        env = {**os.environ, "DISPLAY": display}
        env.pop("MUJOCO_GL", None)  # the viewer draws with its window's own GL context
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "skitter",
                "view",
                "flat",
                "--size",
                "640x480",
                "--seconds",
                "60",
                "--log",
                str(log),
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            window = wait_for_window(display, "skitter: flat")
            time.sleep(2.0)  # stands up
            before = _first_frame_with_spider(display, window)
            xdotool(display, "keydown", "--window", window, "Left")
            time.sleep(4.0)
            xdotool(display, "keyup", "--window", window, "Left")
            time.sleep(0.5)
            xdotool(display, "key", "--window", window, "1")  # ghost overlay on
            time.sleep(1.5)
            ghost = grab(display, window)
            xdotool(display, "key", "--window", window, "space")  # pause
            time.sleep(1.5)
            xdotool(display, "key", "--window", window, "space")  # resume
            xdotool(display, "key", "--window", window, "r")  # reset
            time.sleep(1.5)
            xdotool(display, "key", "--window", window, "Escape")
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    record = json.loads(log.read_text())
    samples = np.array(record["samples"])
    # R started the scene over: simulated time fell back to near zero, once.
    assert record["resets"] == 1
    restart = int(np.argmax(np.diff(samples[:, 0]) < -1.0)) + 1
    assert restart > 1 and samples[restart, 0] < 0.5
    # Space paused it: simulated time stood still over several frames.
    still = np.diff(samples[:restart, 0]) == 0
    assert still.sum() >= 3
    samples = samples[:restart]
    t, yaw = samples[:, 0], samples[:, 1]
    # Holding Left for 4 s turned it by well over a quarter turn, counter-clockwise, in place.
    assert yaw[-1] - yaw[0] > 1.0
    assert np.linalg.norm(samples[-1, 2:4] - samples[0, 2:4]) < 0.08
    # The simulation ran the whole while (not frozen): paced to real time over about 7 s
    # unpaused, it reaches over 5 s on a quiet machine; a loaded one (this 2-core machine
    # with a suite beside it) keeps 4 s of it. A pace is the bench's to judge, not a test's.
    assert t[-1] > 2.5
    # The screenshots show the spider: brown legs and body in the middle of the window...
    h, w, _ = before.shape
    middle = (slice(h // 4, 3 * h // 4), slice(w // 4, 3 * w // 4))
    assert _brown(before)[middle].sum() > 1500
    assert _brown(before).sum() < 4 * _brown(before)[middle].sum()  # mostly in the middle
    # ...and with the ghost on, a cyan copy appears exactly where the spider is.
    assert _cyan(before).sum() < 50
    cyan = _cyan(ghost)
    assert cyan[middle].sum() > 500
