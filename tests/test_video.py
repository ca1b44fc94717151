"""The video: H.264 at the scene's frame rate, following the creature, which is in frame."""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np

from skitter.cli import run_scene
from skitter.config.load import load_run
from skitter.simulation import Simulation


def test_video_is_h264_at_30_fps_and_shows_the_spider(tmp_path) -> None:
    out = tmp_path / "v"
    metrics = run_scene("bridge", seconds=1.0, out=out, video=True)
    assert metrics["status"] == "ok"
    reader = imageio_ffmpeg.read_frames(str(out / "video.mp4"))
    meta = reader.__next__()
    assert meta["codec"].startswith("h264")
    assert abs(meta["fps"] - 30.0) < 0.01
    assert tuple(meta["size"]) == (640, 480)
    frames = [np.frombuffer(f, np.uint8).reshape(480, 640, 3).astype(int) for f in reader]
    assert abs(len(frames) - 30) <= 1

    # Where is the spider in the first frame? Render that state with and without it.
    sim = Simulation(load_run("bridge"))
    cam = sim.camera(sim.controller.posture.position)
    with_spider = sim.backend.render(cam, 640, 480).astype(int)
    without = sim.backend.render(cam, 640, 480, show_creature=False).astype(int)
    mask = np.abs(with_spider - without).sum(axis=-1) > 60
    assert mask.sum() > 2000  # the spider covers a good part of the picture
    ys, xs = np.nonzero(mask)
    assert 160 < xs.mean() < 480 and 120 < ys.mean() < 360  # and the camera centres it
    # The video's first frame shows the spider there: it matches the render with the spider.
    frame = frames[0]
    to_with = np.abs(frame[mask] - with_spider[mask]).mean()
    to_without = np.abs(frame[mask] - without[mask]).mean()
    assert to_with < 0.3 * to_without
    # Frames change as it walks (not a still image).
    assert np.abs(frames[-1] - frames[0]).mean() > 0.5


def test_overlays_draw_over_the_scene() -> None:
    """With anchors and posture on, the frame gains their colours where the spider stands;
    the ghost makes the kinematic model translucent cyan over the dynamic one."""
    from skitter.config.load import load_run
    from skitter.simulation import Simulation

    sim = Simulation(load_run("bridge"), overlays=frozenset({"anchors", "posture", "ghost"}))
    sim.execute(1.0)
    cam = sim.camera(sim.controller.posture.position)
    plain = sim.backend.render(cam, 640, 480).astype(int)
    drawn = sim.backend.render(cam, 640, 480, overlay=sim.overlay()).astype(int)
    r, g, b = drawn[..., 0], drawn[..., 1], drawn[..., 2]
    yellow = (r > 200) & (g > 170) & (b < 90)  # anchor lines and dots
    cyan = (b > 150) & (g > 120) & (r < 140)  # the ghost
    assert yellow.sum() > 30
    assert cyan.sum() > 500
    assert np.abs(drawn - plain).sum(axis=-1).astype(bool).sum() > 2000
