"""Take a run's motion out: glTF 2.0 binary (`gltf.py`) and BVH (`bvh.py`), read from a
run folder (`run_folder.py`) with its shapes rebuilt from its resolved files
(`scene_geometry.py`)."""

from skitter.export.run import FORMATS, MODELS, export_run

__all__ = ["FORMATS", "MODELS", "export_run"]
