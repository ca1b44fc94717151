"""`skitter export`: a run folder's animation.glb and skeleton.bvh, each written whole."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from skitter.errors import ConfigError
from skitter.export.bvh import build_bvh
from skitter.export.gltf import build_gltf
from skitter.export.run_folder import read_run
from skitter.export.scene_geometry import rebuild_shapes
from skitter.outputs import write_atomic

__all__ = ["FORMATS", "MODELS", "export_run"]

FORMATS = ("gltf", "bvh", "all")
MODELS = ("kinematic", "dynamic")
MAX_FPS = 1000.0


def _bvh_paths(folder: Path, out: Path | None, fmt: str, names: list[str]) -> list[Path]:
    """skeleton.bvh (one creature), skeleton.<name>.bvh (several); beside `out` when it
    names the glb (`all`), else `out` itself for one creature."""
    if out is not None and fmt == "bvh" and len(names) == 1:
        return [out]
    base = (out.with_suffix("") if out is not None else folder / "skeleton").as_posix()
    if len(names) == 1:
        return [Path(base + ".bvh")]
    return [Path(f"{base}.{n}.bvh") for n in names]


def export_run(
    folder: Path,
    fmt: str = "gltf",
    model: str = "kinematic",
    fps: float = 30.0,
    out: Path | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[Path]:
    """Export `folder`; returns the files written. Raises ConfigError on bad input."""
    if fmt not in FORMATS:
        raise ConfigError("command line", "--format", f"one of {', '.join(FORMATS)}, got {fmt!r}")
    if model not in MODELS:
        raise ConfigError("command line", "--model", f"one of {', '.join(MODELS)}, got {model!r}")
    if not 0 < fps <= MAX_FPS:
        raise ConfigError("command line", "--fps", f"must be in (0, {MAX_FPS:g}], got {fps:g}")
    if out is not None and not Path(out).parent.is_dir():
        raise ConfigError("command line", "--out", f"{str(out)!r}: its folder does not exist")
    record = read_run(Path(folder), model)
    shapes = rebuild_shapes(record)
    written = []
    share = 0.8 if fmt == "all" else 1.0

    def part(start: float, span: float) -> Callable[[float], None]:
        return lambda f: progress(start + span * f) if progress is not None else None

    if fmt in ("gltf", "all"):
        data = build_gltf(record, shapes, model == "kinematic", fps, part(0.0, share))
        target = Path(out) if out is not None else record.folder / "animation.glb"
        written.append(write_atomic(target, data))
    if fmt in ("bvh", "all"):
        names = [c.name or "creature" for c in record.creatures]
        paths = _bvh_paths(record.folder, None if out is None else Path(out), fmt, names)
        for k, (c, path) in enumerate(zip(record.creatures, paths, strict=True)):
            text = build_bvh(c, shapes, record.t, fps)
            written.append(write_atomic(path, text.encode("ascii")))
            part(1.0 - share if fmt == "all" else 0.0, share if fmt != "all" else 1 - share)(
                (k + 1) / len(paths)
            )
    if progress is not None:
        progress(1.0)
    return written
