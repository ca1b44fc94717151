"""An interactive MuJoCo window (glfw + MjrContext) for `skitter view`.

A plain glfw window rather than mujoco.viewer: its key callback sees presses and releases
(hold-to-steer) and no built-in shortcuts fight over WASD and the digits, and it can read
its own pixels back. Multisampling is off: with Mesa's llvmpipe it crashed some first frames.
"""

from __future__ import annotations

import warnings

import glfw
import mujoco
import numpy as np

from skitter.backend.interface import Camera
from skitter.backend.mjcf import GROUP_DYNAMIC, GROUP_KINEMATIC, GROUP_SCENERY
from skitter.backend.mujoco_backend import MujocoBackend, aim_camera, draw_overlay
from skitter.overlays import Overlay

__all__ = ["MujocoWindow", "WindowError"]

_KEY_NAMES = {
    glfw.KEY_UP: "up",
    glfw.KEY_DOWN: "down",
    glfw.KEY_LEFT: "left",
    glfw.KEY_RIGHT: "right",
    glfw.KEY_SPACE: "space",
    glfw.KEY_ESCAPE: "escape",
    **{getattr(glfw, f"KEY_{c}"): c.lower() for c in "WASDQER"},
    **{getattr(glfw, f"KEY_{d}"): str(d) for d in range(10)},
}


class WindowError(RuntimeError):
    """No window could be opened (no display, no GL)."""


class MujocoWindow:
    def __init__(self, backend: MujocoBackend, width: int, height: int, title: str) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", glfw.GLFWError)  # reported below, in one line
            ok = glfw.init()
        if not ok:
            raise WindowError("cannot open a window: no display (is DISPLAY set?)")
        glfw.window_hint(glfw.SAMPLES, 0)
        self._window = glfw.create_window(width, height, title, None, None)
        if not self._window:
            glfw.terminate()
            raise WindowError("cannot open a window: glfw could not create one")
        self._closed = False
        glfw.make_context_current(self._window)
        glfw.swap_interval(0)
        self.events: list[tuple[str, bool]] = []
        glfw.set_key_callback(self._window, self._on_key)
        self.rebind(backend)
        self._context = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_150)
        self._option = mujoco.MjvOption()
        self._option.sitegroup[:] = 0
        self._option.geomgroup[GROUP_SCENERY] = 1
        self._perturb = mujoco.MjvPerturb()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE

    def rebind(self, backend: MujocoBackend) -> None:
        """Show another backend's state; its model must be built from the same scene."""
        self.model, self.data = backend.model, backend.data
        self._scene = mujoco.MjvScene(self.model, maxgeom=10000)

    def _on_key(self, window: object, key: int, scancode: int, action: int, mods: int) -> None:
        name = _KEY_NAMES.get(key)
        if name is not None and action in (glfw.PRESS, glfw.RELEASE):
            self.events.append((name, action == glfw.PRESS))

    def poll(self) -> list[tuple[str, bool]]:
        """Key events since the last poll: (name, pressed)."""
        glfw.poll_events()
        events, self.events = self.events, []
        return events

    @property
    def should_close(self) -> bool:
        return bool(glfw.window_should_close(self._window))

    def draw(self, camera: Camera, overlay: Overlay | None, left: str, right: str) -> None:
        """Render the scene with `overlay` and a heads-up text, and show it."""
        ghost = overlay is not None and overlay.ghost
        self._option.geomgroup[GROUP_KINEMATIC] = 1
        self._option.geomgroup[GROUP_DYNAMIC] = int(ghost)
        aim_camera(self._camera, camera)
        mujoco.mj_kinematics(self.model, self.data)  # mocap poses reach the body frames
        mujoco.mjv_updateScene(
            self.model,
            self.data,
            self._option,
            self._perturb,
            self._camera,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )
        if overlay is not None:
            draw_overlay(self._scene, self.model, overlay)
        width, height = glfw.get_framebuffer_size(self._window)
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_render(self._viewport, self._scene, self._context)
        mujoco.mjr_overlay(
            mujoco.mjtFont.mjFONT_NORMAL,
            mujoco.mjtGridPos.mjGRID_TOPLEFT,
            self._viewport,
            left,
            right,
            self._context,
        )
        self._last = np.empty((height, width, 3), np.uint8)
        mujoco.mjr_readPixels(self._last, None, self._viewport, self._context)
        glfw.swap_buffers(self._window)

    def pixels(self) -> np.ndarray:
        """The last frame drawn, (H, W, 3), top row first."""
        return np.flipud(self._last).copy()

    def close(self) -> None:
        if not self._closed:
            self._context.free()
            glfw.destroy_window(self._window)
            glfw.terminate()
            self._closed = True
