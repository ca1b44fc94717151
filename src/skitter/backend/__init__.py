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
    "make_backend",
]


def make_backend(engine: str, *args, **kwargs) -> World:
    """Build the named engine's backend; the engine module is imported only here."""
    if engine == "mujoco":
        from skitter.backend.mujoco_backend import MujocoBackend

        return MujocoBackend(*args, **kwargs)
    raise ValueError(f"unknown engine {engine!r}")
