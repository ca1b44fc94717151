"""The resolved files of a run: its scene and creature(s) as loaded, overrides applied and
every default written, so that running them again reproduces the run. Their text is also
what a sweep hashes to know a run it has already done."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from skitter.config.dump import dump_toml
from skitter.config.load import LoadedRun

__all__ = ["resolved_texts", "write_resolved"]


def resolved_texts(run: LoadedRun, seconds: float) -> dict[str, str]:
    """File name -> text of the run's resolved files, its scene's `seconds` the duration run.

    One creature: scene.resolved.toml and creature.resolved.toml. A scene with
    `[[creatures]]`: scene.resolved.toml, whose entries name the resolved creature files
    beside it, and one creature.<name>.resolved.toml per creature file (a second file of the
    same creature name gets -2, ...): run from inside the folder, `skitter run
    scene.resolved.toml` runs it again."""
    if not run.members:
        rerun = "Re-run: skitter run scene.resolved.toml --creature creature.resolved.toml"
        texts = {}
        for kind, config in (
            ("scene", replace(run.scene, seconds=seconds)),
            ("creature", run.creature),
        ):
            header = (
                f"The {kind} of a skitter run as loaded, overrides applied, defaults written.\n"
            )
            texts[f"{kind}.resolved.toml"] = dump_toml(config, header + rerun)
        return texts
    files: dict[str, str] = {}  # creature source -> resolved file name
    texts = {}
    for m in run.members:
        source = m.run.creature_source
        if source in files:
            continue
        name, k = f"creature.{m.run.creature.name}.resolved.toml", 2
        while name in files.values():
            name, k = f"creature.{m.run.creature.name}-{k}.resolved.toml", k + 1
        files[source] = name
        header = "The creature of a skitter run as loaded, overrides applied, defaults written."
        texts[name] = dump_toml(m.run.creature, header)
    entries = tuple(
        replace(entry, creature=files[m.run.creature_source])
        for entry, m in zip(run.scene.creatures or (), run.members, strict=True)
    )
    scene = replace(run.scene, seconds=seconds, creatures=entries)
    header = (
        "The scene of a skitter run as loaded, overrides applied, defaults written.\n"
        "Re-run from this folder: skitter run scene.resolved.toml"
    )
    return {"scene.resolved.toml": dump_toml(scene, header), **texts}


def write_resolved(folder: Path, run: LoadedRun, seconds: float) -> None:
    """Write the run's resolved files into `folder` (a staged run folder)."""
    for name, text in resolved_texts(run, seconds).items():
        (folder / name).write_text(text, encoding="utf-8")
