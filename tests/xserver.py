"""A virtual X screen for window tests: Xvfb, key presses with xdotool, grabs with xwd."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

TOOLS = ("Xvfb", "xdotool", "xwd")


def missing_tools() -> list[str]:
    return [t for t in TOOLS if shutil.which(t) is None]


@contextmanager
def virtual_display(width: int = 1280, height: int = 720) -> Iterator[str]:
    """Start Xvfb on a free display number; yield its DISPLAY string."""
    read, write = os.pipe()
    proc = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", f"{width}x{height}x24", "-noreset"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    try:
        number = b""
        while not number.endswith(b"\n"):
            chunk = os.read(read, 16)
            if not chunk:
                raise RuntimeError("Xvfb exited before reporting its display")
            number += chunk
        yield f":{int(number)}"
    finally:
        os.close(read)
        proc.terminate()
        proc.wait(timeout=10)


def xdotool(display: str, *args: str) -> str:
    out = subprocess.run(
        ["xdotool", *args],
        env={**os.environ, "DISPLAY": display},
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return out.stdout.strip()


def wait_for_window(display: str, name: str, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            found = xdotool(display, "search", "--name", name)
        except subprocess.CalledProcessError:
            found = ""
        if found:
            return found.split()[0]
        time.sleep(0.2)
    raise TimeoutError(f"no window named {name!r} appeared")


def grab(display: str, window: str) -> np.ndarray:
    """The window's pixels (H, W, 3) via xwd."""
    raw = subprocess.run(
        ["xwd", "-silent", "-id", window],
        env={**os.environ, "DISPLAY": display},
        capture_output=True,
        timeout=60,
        check=True,
    ).stdout
    head = np.frombuffer(raw[:100], ">u4")
    header_size, width, height = int(head[0]), int(head[4]), int(head[5])
    byte_order, bits, line = int(head[7]), int(head[11]), int(head[12])
    masks = [int(m) for m in head[13 + 1 : 13 + 4]]  # red, green, blue
    ncolors = int(head[19])
    start = header_size + 12 * ncolors
    rows = np.frombuffer(raw[start : start + line * height], np.uint8).reshape(height, line)
    step = bits // 8
    px = rows[:, : width * step].reshape(height, width, step).astype(np.uint32)
    order = range(step) if byte_order == 0 else range(step - 1, -1, -1)
    value = sum(px[..., i] << (8 * k) for k, i in enumerate(order))
    rgb = [(value & m) >> (int(m & -m).bit_length() - 1) for m in masks]
    return np.stack(rgb, axis=-1).astype(np.uint8)
