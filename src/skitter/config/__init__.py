"""Scene and creature files: typed, validated data."""

from skitter.config.creature import CreatureConfig
from skitter.config.load import LoadedRun, load_creature, load_run, load_scene
from skitter.config.scene import SceneConfig

__all__ = ["CreatureConfig", "LoadedRun", "SceneConfig", "load_creature", "load_run", "load_scene"]
