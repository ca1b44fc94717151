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
    "write_atomic",
    "write_metrics",
    "write_trajectory",
]

RUN_MARKER = ".skitter-run"  # present in every folder skitter publishes
# What a run folder held before the marker existed: such a folder is still a run folder.
_UNMARKED_RUN_FILES = frozenset({"metrics.json", "trajectory.npz", "video.mp4"})


# Room left in a file name for the staging folder's prefix and suffix (see staged_output).
_STAGE_NAME_CHARS = 32


def _limits(target: Path) -> tuple[int, int]:
    """(longest file name, longest path) in bytes on the file system holding `target`."""
    for folder in (target.absolute(), *target.absolute().parents):
        try:
            if folder.is_dir():
                return os.pathconf(folder, "PC_NAME_MAX"), os.pathconf(folder, "PC_PATH_MAX")
        except (OSError, ValueError):
            continue
    return 255, 4096


def check_target(target: Path) -> None:
    """Raise ConfigError (naming --out) unless `target` may be replaced by a run folder:
    absent, an empty folder, or an earlier skitter run folder; and a folder that can be
    made and renamed into place (a name of its own, not too long, no NUL)."""
    target = Path(target)

    def refuse(reason: str) -> ConfigError:
        shown = str(target) if len(str(target)) <= 120 else str(target)[:120] + "..."
        return ConfigError("command line", "--out", f"{shown!r} {reason}")

    if "\x00" in str(target):
        raise refuse("contains a NUL character, which no file name may hold")
    try:
        encoded = os.fsencode(target.absolute())
    except (UnicodeError, ValueError):
        raise refuse("is not a valid file name on this system") from None
    if target.name in ("", ".", ".."):
        raise refuse(
            "names no folder of its own (the current folder, a parent or the root); "
            "give a new folder, such as out/run"
        )
    name_max, path_max = _limits(target)
    for part in target.absolute().parts:
        if len(os.fsencode(part)) > name_max:
            raise refuse(f"has a name longer than the file system's {name_max} bytes")
    # The staging folder beside it has a longer name than the target's own folder.
    if len(encoded) + _STAGE_NAME_CHARS + 24 >= path_max:
        raise refuse(f"is too long a path (the file system's limit is {path_max} bytes)")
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


def _remove_made(made: list[Path]) -> None:
    """Remove the folders staged_output made for the target's parents, if still empty."""
    for folder in made:  # deepest first
        try:
            folder.rmdir()
        except OSError:
            return


@contextmanager
def staged_output(target: Path) -> Iterator[Path]:
    """Yield a temporary folder beside `target`; on normal exit it replaces `target` whole.

    `target` is checked first (check_target) and again just before it is replaced. Parent
    folders made for it are removed again if the run does not publish."""
    target = Path(target)
    check_target(target)
    made = [p for p in target.absolute().parents if not p.exists()]  # deepest first

    def cannot(action: str, exc: OSError) -> ConfigError:
        return ConfigError(
            "command line", "--out", f"cannot {action} {str(target)!r}: {exc.strerror or exc}"
        )

    stage: Path | None = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(
            tempfile.mkdtemp(
                prefix=f".{target.name[:_STAGE_NAME_CHARS]}.", suffix=".partial", dir=target.parent
            )
        )
        umask = os.umask(0)
        os.umask(umask)
        stage.chmod(0o777 & ~umask)  # mkdtemp makes it private; the published one should not be
        (stage / RUN_MARKER).write_text("a skitter run folder: skitter may replace it whole\n")
    except OSError as exc:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
        _remove_made(made)
        raise cannot("write beside", exc) from None
    try:
        yield stage
        check_target(target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_made(made)
        raise
    # No signal may land between the two renames: the old folder would be hidden, not lost,
    # but the target would be missing.
    blocked = {signal.SIGINT, signal.SIGTERM}
    old = None
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, blocked)
    try:
        if target.exists():
            old = stage.with_name(stage.name.removesuffix(".partial") + ".old")
            target.rename(old)
        stage.rename(target)
    except OSError as exc:
        if old is not None and not target.exists():
            old.rename(target)  # put the earlier run back
            old = None
        shutil.rmtree(stage, ignore_errors=True)
        raise cannot("replace", exc) from None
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
    # numpy's stub reads any keyword as possibly its `allow_pickle` flag; no array is named so.
    named: dict[str, Any] = dict(arrays)
    np.savez_compressed(path, **named)
    return path


def write_atomic(path: Path, data: bytes) -> Path:
    """Write `data` to a temporary file beside `path`, then rename it into place: a reader
    sees the old file or the whole new one, never half of one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:_STAGE_NAME_CHARS]}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
