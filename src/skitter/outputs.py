"""Outputs are written into a fresh folder beside the target and moved into place whole.

A run that crashes leaves the earlier results untouched; a run that ends 'fell' or
'diverged' still publishes what it recorded.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["staged_output", "write_metrics", "write_trajectory"]


@contextmanager
def staged_output(target: Path) -> Iterator[Path]:
    """Yield a temporary folder; on normal exit it replaces `target` in one rename."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    umask = os.umask(0)
    os.umask(umask)
    stage.chmod(0o777 & ~umask)  # mkdtemp makes it private; the published folder should not be
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{stage.name}")
        target.rename(old)
    stage.rename(target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_metrics(folder: Path, metrics: dict[str, Any]) -> Path:
    path = folder / "metrics.json"
    path.write_text(json.dumps(metrics, indent=2, sort_keys=False) + "\n")
    return path


def write_trajectory(folder: Path, arrays: dict[str, np.ndarray]) -> Path:
    path = folder / "trajectory.npz"
    np.savez_compressed(path, **arrays)
    return path
