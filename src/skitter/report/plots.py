"""The run's plots, from trajectory.npz and metrics.json alone (matplotlib, no display).

gait.png: a stance bar per leg over time, legs front to back on each side; forces.png:
the supports' force along up over m·g, and the body-following force; sag.png: the
supports' sag over time; slip.png: a histogram of each leg's slip; speed.png: commanded
against achieved speed."""

from __future__ import annotations

import io
from typing import Any

import matplotlib

matplotlib.use("Agg")  # before pyplot: files only, never a window

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = ["PLOTS", "render_plots"]

PLOTS = ("gait", "forces", "sag", "slip", "speed")
_DPI = 110


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    plt.close(fig)
    return buf.getvalue()


def _leg_order(a: dict[str, np.ndarray]) -> list[int]:
    """Left legs then right legs, each side front to back (by where the feet stood at the
    start along the body's forward)."""
    names = [str(n) for n in a["leg_names"]]
    forward = a["kin_forward"][0]
    ahead = (a["kin_foot_pos"][0] - a["kin_body_pos"][0]) @ forward
    left = [i for i, n in enumerate(names) if n.startswith("L")]
    right = [i for i in range(len(names)) if i not in left]
    return [i for side in (left, right) for i in sorted(side, key=lambda i: -ahead[i])]


def _gait(a: dict[str, np.ndarray], title: str) -> bytes:
    t, attached = a["t"], a["foot_attached"]
    names = [str(n) for n in a["leg_names"]]
    order = _leg_order(a)
    fig, ax = plt.subplots(figsize=(8, 0.9 + 0.28 * len(order)))
    dt = float(a["control_dt"])
    for row, leg in enumerate(order):
        down = attached[:, leg].astype(int)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], down, [0]])))
        spans = [(t[s], (e - s) * dt) for s, e in zip(edges[::2], edges[1::2], strict=True)]
        ax.broken_barh(spans, (row - 0.4, 0.8), color="0.15")
    walking = np.flatnonzero(a["walking"])
    if len(walking):
        ax.axvline(t[walking[0]], color="tab:red", lw=1, label="walking starts")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_yticks(range(len(order)), [names[i] for i in order])
    ax.invert_yaxis()
    ax.set_xlim(t[0], t[-1] + dt)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("leg (each side front to back)")
    ax.set_title(f"{title}: stance (foot planted) per leg")
    fig.tight_layout()
    return _png(fig)


def _forces(a: dict[str, np.ndarray], weight: float, title: str) -> bytes:
    t, up = a["t"], a["world_up"]
    support = a["support_force"] @ up / weight
    body = a["root_force"]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    top.plot(t, support, lw=0.6, color="tab:blue", alpha=0.5, label="each control period")
    width = max(1, round(float(a["gait_period"]) / float(a["control_dt"])))
    if len(t) > width:
        mean = np.convolve(support, np.ones(width) / width, mode="valid")
        top.plot(t[width // 2 : width // 2 + len(mean)], mean, lw=1.5, color="navy",
                 label="mean over a gait period")  # fmt: skip
    top.axhline(1.0, color="0.4", ls="--", lw=1, label="m·g")
    top.set_ylabel("support force along up / m·g")
    top.set_title(f"{title}: force the supports exert on the creature")
    top.legend(loc="upper right", fontsize=8)
    horizontal = body - np.outer(body @ up, up)
    bottom.plot(t, np.linalg.norm(horizontal, axis=1), lw=0.8, color="tab:orange")
    bottom.set_ylabel("body force, horizontal (N)")
    bottom.set_xlabel("time (s)")
    bottom.set_title("the body-following force on the dynamic root")
    fig.tight_layout()
    return _png(fig)


def _sag(a: dict[str, np.ndarray], title: str) -> bytes:
    t, up = a["t"], a["world_up"]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    points = a["support_pos"]
    if points.shape[1]:
        anchor = float(a["support_anchor_height"])
        sag = anchor - (points @ up).min(axis=1)
        rest = anchor - float((a["support_rest_pos"] @ up).min())
        ax.plot(t, 1000 * sag, lw=0.9, color="tab:green", label="loaded")
        ax.axhline(1000 * rest, color="0.4", ls="--", lw=1, label="settled, empty")
        ax.legend(loc="upper right", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no moving supports in this scene", ha="center", transform=ax.transAxes)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("sag below the pinned ends (mm)")
    ax.set_title(f"{title}: the supports' deepest point")
    fig.tight_layout()
    return _png(fig)


def _slip(a: dict[str, np.ndarray], title: str) -> bytes:
    names = [str(n) for n in a["leg_names"]]
    order = _leg_order(a)
    slip = np.linalg.norm(a["foot_pos"] - a["anchor_pos"], axis=2) * 1000
    planted = a["foot_attached"] & np.isfinite(slip)
    cols = min(4, len(order))
    rows = -(-len(order) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 1.8 * rows + 0.8), squeeze=False)
    top = np.nanpercentile(slip[planted], 99) if planted.any() else 1.0
    bins = np.linspace(0.0, max(float(top), 1e-3), 30)
    for k, ax in enumerate(axes.ravel()):
        if k >= len(order):
            ax.axis("off")
            continue
        leg = order[k]
        ax.hist(np.clip(slip[planted[:, leg], leg], 0, bins[-1]), bins=bins, color="tab:purple")
        ax.set_title(names[leg], fontsize=9)
        ax.tick_params(labelsize=7)
        if k % cols == 0:
            ax.set_ylabel("samples", fontsize=8)
        if k >= len(order) - cols:
            ax.set_xlabel("slip (mm)", fontsize=8)
    fig.suptitle(f"{title}: planted foot to its anchor, per leg")
    fig.tight_layout()
    return _png(fig)


def _speed(a: dict[str, np.ndarray], title: str) -> bytes:
    t = a["t"]
    dt = float(a["control_dt"])
    half = max(1, round(float(a["gait_period"]) / dt / 2))  # differenced over one period
    pos = a["body_pos"]
    n = len(t)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, a["command"][:, 0], color="0.3", lw=1.2, label="commanded forward")
    ax.plot(t, a["command"][:, 1], color="0.6", lw=1.0, ls=":", label="commanded lateral")
    if n > 2 * half:
        mid = np.arange(half, n - half)
        v = (pos[mid + half] - pos[mid - half]) / (2 * half * dt)
        forward = a["kin_forward"][mid]
        lateral = np.cross(a["world_up"], forward)
        ax.plot(t[mid], np.sum(v * forward, axis=1), color="tab:blue", label="achieved forward")
        ax.plot(
            t[mid], np.sum(v * lateral, axis=1), color="tab:cyan", ls="--", label="achieved lateral"
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed in the body frame (m/s)")
    ax.set_title(f"{title}: commanded against achieved (root, over one gait period)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return _png(fig)


def render_plots(
    arrays: dict[str, np.ndarray], metrics: dict[str, Any], gravity: float, title: str
) -> dict[str, bytes]:
    """Each plot's PNG bytes by name (`PLOTS`), of one creature's arrays (keyed as a scene
    with it alone records them) and its metrics; the forces over its own weight."""
    weight = float(metrics["creature_mass_kg"]) * gravity
    return {
        "gait": _gait(arrays, title),
        "forces": _forces(arrays, weight, title),
        "sag": _sag(arrays, title),
        "slip": _slip(arrays, title),
        "speed": _speed(arrays, title),
    }
