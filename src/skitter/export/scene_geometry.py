"""The shapes of a recorded run, rebuilt from its resolved scene and creature files."""

from __future__ import annotations

from dataclasses import replace

from skitter.backend import make_backend
from skitter.backend.shapes import SceneShapes
from skitter.config.load import Member, load_run
from skitter.errors import ConfigError, EngineError
from skitter.export.run_folder import RunRecord
from skitter.kinematics import LegChains
from skitter.morphology import resolve

__all__ = ["rebuild_shapes"]


def rebuild_shapes(record: RunRecord) -> SceneShapes:
    """Compose and compile the run's engine model again (no stepping) and describe it."""
    scene = str(record.scene_file)
    if "" in record.creature_files:
        run = load_run(scene, str(record.creature_files[""]))
    else:  # each entry's creature file, beside the scene
        overrides = {
            f"creatures.{i}.creature": str(path) for i, path in record.creature_files.items()
        }
        run = load_run(scene, None, overrides)
    members = run.members or (Member("", run, 0.0, ""),)
    bodies = []
    for member in members:
        morph = resolve(member.run.creature)
        bodies.append((f"{member.name}_", morph, replace(LegChains.of(morph), compiled=False)))
    try:
        if len(bodies) > 1:
            world = make_backend("mujoco", run.scene, crowd=bodies)
        else:
            world = make_backend("mujoco", run.scene, bodies[0][1], bodies[0][2])
    except EngineError as exc:
        raise ConfigError(scene, "", f"the engine refused the model: {exc}") from None
    try:
        return world.shapes()
    finally:
        world.close()
