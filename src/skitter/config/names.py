"""Which field of which file owns an engine element's name, and a clash check before building.

Users name terrain, rods, the cloth, trunk parts and legs; skitter derives element names
from them (`L1_seg0`, `kin_abdomen`, `branch3_ref`) and has its own (`ground`, `creature`,
`board0`). Two elements of one kind with one name would stop the engine compiling the
model, so clashes are found here and reported against the user's field.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import Counter
from typing import TYPE_CHECKING

from skitter.errors import ConfigError

if TYPE_CHECKING:
    from skitter.config.load import LoadedRun

__all__ = ["check_model_names", "field_of"]

# MJCF tags by the namespace their names share in the compiled model.
_KIND = {
    "body": "body",
    "joint": "joint",
    "freejoint": "joint",
    "geom": "geom",
    "site": "site",
    "connect": "equality",
    "weld": "equality",
    "general": "actuator",
    "motor": "actuator",
    "position": "actuator",
    "flexcomp": "flex",
    "light": "light",
    "camera": "camera",
}
_DERIVED_PREFIXES = ("kin_", "attach_", "")


# Elements skitter names itself, by prefix, and the scene section they are built from.
_SCENE_PARTS = (
    ("board", "bridge"),
    ("bridge_", "bridge"),
    ("landing_", "bridge"),
    ("post_", "bridge"),
    ("blade", "grass"),
)


def _owners(run: LoadedRun) -> list[tuple[str, str, str]]:
    """(name, source, entry) for every name the user chose; the entry is the list entry or
    section holding it (`terrain[2]`, `cloth`, `legs[0]`)."""
    s, c = run.scene, run.creature
    owned = [(t.name, run.scene_source, f"terrain[{i}]") for i, t in enumerate(s.terrain)]
    owned += [(r.name, run.scene_source, f"rods[{i}]") for i, r in enumerate(s.rods)]
    if s.cloth is not None:
        owned.append((s.cloth.name, run.scene_source, "cloth"))
    if len(run.members) > 1:  # several creatures: every element of each begins with its name
        return owned + [(f"{m.name}_", run.scene_source, m.entry) for m in run.members]
    owned += [(p.name, run.creature_source, f"body[{i}]") for i, p in enumerate(c.body)]
    for i, leg in enumerate(c.legs):
        owned += [(f"{side}{leg.name}", run.creature_source, f"legs[{i}]") for side in "LR"]
    return owned


def _user_owner(run: LoadedRun, element: str) -> tuple[str, str] | None:
    best: tuple[int, str, str] | None = None
    for name, source, entry in _owners(run):
        for prefix in _DERIVED_PREFIXES:
            stem = element.removeprefix(prefix) if prefix else element
            if prefix and stem == element:
                continue
            if stem.startswith(name) and (best is None or len(name) > best[0]):
                best = (len(name), source, entry)
    return None if best is None else (best[1], best[2])


def field_of(run: LoadedRun, element: str) -> tuple[str, str] | None:
    """(source, entry) of the user's list entry or scene section that engine element
    `element` was built from, if any (`legs[0]` for `L1_seg2`, `bridge` for `board3`).
    Scene names come first: a terrain called like a part of the creature is the one to
    rename."""
    owner = _user_owner(run, element)
    if owner is not None:
        return owner
    for prefix, section in _SCENE_PARTS:
        if element.startswith(prefix):
            return run.scene_source, section
    return None


def check_model_names(run: LoadedRun) -> None:
    """Raise ConfigError naming the user's field if two engine elements would share a name."""
    from skitter.backend.mjcf import compose
    from skitter.kinematics import LegChains
    from skitter.morphology import resolve

    if len(run.members) > 1:
        crowd = []
        for m in run.members:
            morph = resolve(m.run.creature)
            crowd.append((f"{m.name}_", morph, LegChains.of(morph)))
        xml, _ = compose(run.scene, None, None, crowd)
    else:
        creature = resolve(run.creature)
        xml, _ = compose(run.scene, creature, LegChains.of(creature))
    seen: Counter[tuple[str, str]] = Counter()
    for element in ET.fromstring(xml).iter():
        kind = _KIND.get(element.tag)
        name = element.get("name")
        if kind is None or not name:
            continue
        seen[(kind, name)] += 1
        if seen[(kind, name)] == 2:
            owner = _user_owner(run, name)
            source, field = (owner[0], f"{owner[1]}.name") if owner else (run.scene_source, "")
            raise ConfigError(
                source,
                field,
                f"two engine elements would both be the {kind} {name!r}: the name clashes "
                "with another of the scene or creature, or with one skitter uses itself "
                "(ground, creature, board<i>, post_*, landing_*; a creature's name and '_' begin "
                "each of its elements where a scene has several); choose another",
            )
