"""`skitter view`: walk a creature live in a window, steered with the keyboard.

Keys (hold to move): Up/W forward, Down/S back, Left/A and Right/D turn, Q/E strafe left
and right; Space pauses; R resets; Esc quits. Digits toggle overlays: 1 ghost, 2 anchors,
3 paths, 4 posture, 5 goal. The camera follows the creature; the top-left text shows speed,
commanded speed, status and the real-time factor, and says so when the machine cannot keep
up with real time.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from skitter.backend import Backend
from skitter.config.load import LoadedRun
from skitter.metrics import body_yaw
from skitter.overlays import OVERLAYS
from skitter.simulation import Simulation

if TYPE_CHECKING:
    from skitter.backend.mujoco_backend import MujocoBackend

__all__ = ["Viewer", "steering_from_keys"]

# Fractions of the creature's top speed (forward, lateral) and turn rate per held key.
_KEYS = {
    "up": (0.8, 0.0, 0.0),
    "w": (0.8, 0.0, 0.0),
    "down": (-0.5, 0.0, 0.0),
    "s": (-0.5, 0.0, 0.0),
    "left": (0.0, 0.0, 0.6),
    "a": (0.0, 0.0, 0.6),
    "right": (0.0, 0.0, -0.6),
    "d": (0.0, 0.0, -0.6),
    "q": (0.0, 0.6, 0.0),
    "e": (0.0, -0.6, 0.0),
}
_FRAME_BUDGET = 0.05  # seconds of stepping per drawn frame, at most


def steering_from_keys(held: set[str], top_speed: float, top_yaw_rate: float) -> np.ndarray:
    """The command (forward, lateral, yaw rate) that the held keys ask for."""
    total = np.zeros(3)
    for key in held:
        total += _KEYS.get(key, (0.0, 0.0, 0.0))
    return total * np.array([top_speed, top_speed, top_yaw_rate])


def _mujoco(backend: Backend) -> MujocoBackend:
    """The window draws MuJoCo's own scene: the viewer needs the MuJoCo backend."""
    from skitter.backend.mujoco_backend import MujocoBackend

    if not isinstance(backend, MujocoBackend):
        raise TypeError(f"skitter view needs the MuJoCo engine, not {backend.engine}")
    return backend


class Viewer:
    def __init__(self, run: LoadedRun, width: int, height: int) -> None:
        from skitter.backend.mujoco_window import MujocoWindow

        self.run = run
        self.sim = Simulation(run)
        self.window = MujocoWindow(
            _mujoco(self.sim.backend), width, height, f"skitter: {run.scene.name}"
        )
        self.held: set[str] = set()
        self.overlays: set[str] = set()
        self.paused = False
        self.status, self.reason = "ok", ""
        self.samples: list[list[float]] = []
        self.resets = 0
        self._reset_clock()

    def _reset_clock(self) -> None:
        self.cam_target: np.ndarray | None = None
        self.wall_origin = time.perf_counter()
        self.sim_origin = self.sim.backend.read_state().time
        self.rate_window: list[tuple[float, float]] = []

    def reset(self) -> None:
        """Start the scene over: a fresh simulation, shown in the same window."""
        self.sim.backend.close()
        self.sim = Simulation(self.run)
        self.window.rebind(_mujoco(self.sim.backend))
        self.status, self.reason, self.paused = "ok", "", False
        self.resets += 1
        self._reset_clock()

    def _handle(self, events: list[tuple[str, bool]]) -> bool:
        """Apply key events; False when the viewer should quit."""
        for name, pressed in events:
            if name in _KEYS:
                if pressed:
                    self.held.add(name)
                else:
                    self.held.discard(name)
            elif not pressed:
                continue
            elif name == "escape":
                return False
            elif name == "space":
                self.paused = not self.paused
                self._reset_clock()
            elif name == "r":
                self.reset()
                return True
            elif name.isdigit() and 1 <= int(name) <= len(OVERLAYS):
                self.overlays ^= {OVERLAYS[int(name) - 1]}
        return True

    def _step(self) -> None:
        """Step ticks until the simulation catches up with the wall clock, or the budget."""
        c = self.sim.controller
        self.sim.manual_command = steering_from_keys(self.held, c.max_speed, c.max_yaw_rate)
        start = time.perf_counter()
        target = self.sim_origin + (start - self.wall_origin)
        while self.sim.backend.read_state().time < target:
            _, tick, _ = self.sim.control_tick()
            self.status, self.reason = self.sim.physics_steps(tick)
            if self.status not in ("ok", "arrived") or time.perf_counter() - start > _FRAME_BUDGET:
                break
        now = time.perf_counter()
        t = self.sim.backend.read_state().time
        self.rate_window = [*self.rate_window[-30:], (now, t)]
        if self.status not in ("ok", "arrived"):
            self.paused = True

    def _record(self) -> None:
        st = self.sim.backend.read_state()
        yaw = float(body_yaw({"body_quat": st.root_quat[None]})[0])
        self.samples.append([st.time, yaw, *st.root_pos.tolist()])

    def _texts(self) -> tuple[str, str]:
        st = self.sim.backend.read_state()
        speed = float(np.linalg.norm(st.root_vel[:2]))
        cmd = self.sim.controller.command
        rate = 1.0
        if len(self.rate_window) > 1:
            (w0, s0), (w1, s1) = self.rate_window[0], self.rate_window[-1]
            rate = (s1 - s0) / (w1 - w0) if w1 > w0 else 1.0
        realtime = "real time" if rate > 0.95 or self.paused else f"CANNOT KEEP UP: x{rate:.2f}"
        state = "paused" if self.paused and self.status in ("ok", "arrived") else self.status
        left = "speed\ncommand\nyaw rate cmd\nstatus\nspeed\noverlays"
        right = (
            f"{speed:.3f} m/s\n{np.hypot(cmd[0], cmd[1]):.3f} m/s\n{cmd[2]:+.2f} rad/s\n"
            f"{state}\n{realtime}\n{','.join(sorted(self.overlays)) or '-'}"
        )
        return left, right

    def run_loop(
        self, seconds: float | None = None, screenshot: Path | None = None
    ) -> dict[str, Any]:
        """Run until Esc, the window closing, or `seconds` of wall time."""
        begin = time.perf_counter()
        running = True
        while running and not self.window.should_close:
            running = self._handle(self.window.poll())
            if not self.paused:
                self._step()
            self._record()
            c = self.sim.controller
            assert c.posture is not None
            look = c.posture.position
            self.cam_target = (
                look.copy()
                if self.cam_target is None
                else (self.cam_target + 0.2 * (look - self.cam_target))
            )
            self.sim.pose_display()
            overlay = self.sim.overlay(frozenset(self.overlays))
            self.window.draw(self.sim.camera(self.cam_target), overlay, *self._texts())
            if seconds is not None and time.perf_counter() - begin > seconds:
                break
        if screenshot is not None:
            from skitter.pngfile import write_png

            write_png(screenshot, self.window.pixels())
        self.window.close()
        return {
            "status": self.status,
            "reason": self.reason,
            "resets": self.resets,
            "samples": self.samples,  # [time, yaw, x, y, z] per drawn frame
        }


def view(
    run: LoadedRun,
    width: int,
    height: int,
    seconds: float | None = None,
    log: Path | None = None,
    screenshot: Path | None = None,
) -> dict[str, Any]:
    """Open the viewer and run it; optionally write its log (JSON) and last frame (PNG)."""
    result = Viewer(run, width, height).run_loop(seconds, screenshot)
    if log is not None:
        log.write_text(json.dumps(result))
    return result
