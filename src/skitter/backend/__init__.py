"""Physics backends behind one interface; only the engine module imports the engine."""

from skitter.backend.interface import (
    Backend,
    Camera,
    DynamicState,
    EngineInputs,
    RayHits,
    SupportState,
    World,
)

__all__ = [
    "Backend",
    "Camera",
    "DynamicState",
    "EngineInputs",
    "RayHits",
    "SupportState",
    "World",
    "engine_class",
    "make_backend",
]


def engine_class(engine: str) -> type[World]:
    """The named engine's backend class; the engine module is imported only here. Called
    early by a sweep's fork server, so that its workers' first runs do not pay the import."""
    if engine == "mujoco":
        from skitter.backend.mujoco_backend import MujocoBackend

        return MujocoBackend
    raise ValueError(f"unknown engine {engine!r}")


def make_backend(engine: str, *args, **kwargs) -> World:
    """Build the named engine's backend."""
    return engine_class(engine)(*args, **kwargs)
