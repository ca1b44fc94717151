"""Outputs are written into a fresh folder beside the target and moved into place whole.

A run that crashes leaves the earlier results untouched; a run that ends 'fell',
'diverged' or 'penetrated' still publishes what it recorded. A run folder carries a marker
file, and only an empty folder or an earlier run folder (one with the marker) is ever
replaced: anything else a user keeps at `--out` is refused, never overwritten.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from skitter.errors import ConfigError

__all__ = [
    "RUN_MARKER",
    "check_target",
    "json_safe",
    "staged_output",
    "write_metrics",
    "write_trajectory",
]

RUN_MARKER = ".skitter-run"  # present in every folder skitter publishes
# What a run folder held before the marker existed: such a folder is still a run folder.
_UNMARKED_RUN_FILES = frozenset({"metrics.json", "trajectory.npz", "video.mp4"})


def check_target(target: Path) -> None:
    """Raise ConfigError (naming --out) unless `target` may be replaced by a run folder:
    absent, an empty folder, or an earlier skitter run folder."""
    target = Path(target)

    def refuse(reason: str) -> ConfigError:
        return ConfigError("command line", "--out", f"{str(target)!r} {reason}")

    try:
        for parent in reversed(target.absolute().parents):
            if parent.exists() and not parent.is_dir():
                raise refuse(f"cannot be made: {str(parent)!r} is a file, not a folder")
        if target.is_symlink():
            raise refuse("is a symbolic link; give the folder itself")
        if not target.exists():
            return
        if not target.is_dir():
            raise refuse("is a file, not a folder; skitter replaces only run folders")
        if (target / RUN_MARKER).is_file():
            return
        if {p.name for p in target.iterdir()} <= _UNMARKED_RUN_FILES:
            return  # empty, or a run folder written before the marker
    except OSError as exc:
        raise refuse(f"cannot be checked: {exc.strerror or exc}") from None
    raise refuse(
        f"holds files and is not a skitter run folder (no {RUN_MARKER} marker); "
        "choose a new or empty folder"
    )


@contextmanager
def staged_output(target: Path) -> Iterator[Path]:
    """Yield a temporary folder beside `target`; on normal exit it replaces `target` whole.

    `target` is checked first (check_target) and again just before it is replaced."""
    target = Path(target)
    check_target(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(
            tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent)
        )
    except OSError as exc:
        raise ConfigError(
            "command line", "--out", f"cannot write beside {str(target)!r}: {exc.strerror or exc}"
        ) from None
    umask = os.umask(0)
    os.umask(umask)
    stage.chmod(0o777 & ~umask)  # mkdtemp makes it private; the published folder should not be
    (stage / RUN_MARKER).write_text("a skitter run folder: skitter may replace it whole\n")
    try:
        yield stage
        check_target(target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    # No signal may land between the two renames: the old folder would be hidden, not lost,
    # but the target would be missing.
    blocked = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
    try:
        old = None
        if target.exists():
            old = target.with_name(f".{target.name}.old-{stage.name}")
            target.rename(old)
        stage.rename(target)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def json_safe(value: Any, path: str = "", nulls: dict[str, str] | None = None) -> Any:
    """`value` with every non-finite number replaced by None; each replacement's dotted path
    goes into `nulls` with its reason. JSON has no NaN or infinity."""
    if isinstance(value, dict):
        return {k: json_safe(v, f"{path}.{k}" if path else str(k), nulls) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v, f"{path}[{i}]", nulls) for i, v in enumerate(value)]
    if isinstance(value, (float, np.floating)) and not math.isfinite(float(value)):
        if nulls is not None:
            nulls[path] = f"not a finite number ({float(value)}): its inputs broke"
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_metrics(folder: Path, metrics: dict[str, Any]) -> Path:
    """Write metrics.json; non-finite values become null, listed under `null_reasons`."""
    nulls: dict[str, str] = {}
    safe = json_safe(metrics, nulls=nulls)
    if nulls:
        safe["null_reasons"] = {**safe.get("null_reasons", {}), **nulls}
    path = folder / "metrics.json"
    path.write_text(json.dumps(safe, indent=2, sort_keys=False, allow_nan=False) + "\n")
    return path


def write_trajectory(folder: Path, arrays: dict[str, np.ndarray]) -> Path:
    path = folder / "trajectory.npz"
    np.savez_compressed(path, **arrays)
    return path
