"""Import a run's animation.glb and skeleton.bvh into Blender (bpy) and report what it read.

Run by the Blender venv's python (tests/test_blender.py):
    python check_import.py RUN_DIR FPS T1 T2 ...
Prints `RESULT` and one JSON object: the glb's action frame range, `L1_tip`'s world
position at each time (seconds from the clip's start, read at frame t·FPS, in Blender's
z-up world), and the BVH's bone count, frame range, rate and its root's world position at
each BVH frame. Positions are read from the evaluated depsgraph.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import bpy


def _reset(fps: float) -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.frame_start = scene.frame_end = 1  # so the BVH importer's update sets the range
    # The glTF importer keys glTF time t at frame t·fps·fps_base: a whole rate, base 1.
    scene.render.fps = round(fps)
    scene.render.fps_base = 1.0
    return scene


def _at(scene: bpy.types.Scene, frame: float) -> None:
    whole = int(frame // 1)
    scene.frame_set(whole, subframe=frame - whole)


def glb(path: Path, fps: float, times: list[float]) -> dict:
    scene = _reset(fps)
    bpy.ops.import_scene.gltf(filepath=str(path))
    tip = bpy.data.objects.get("L1_tip")
    if tip is None:
        raise SystemExit(f"no L1_tip in {sorted(o.name for o in bpy.data.objects)[:20]}")
    # The importer keys glTF time t at frame t·fps (time 0 at frame 0) and leaves the scene's
    # frame range as it was: the action's range is the imported timeline.
    actions = list(bpy.data.actions)
    first = min(a.frame_range[0] for a in actions)
    last = max(a.frame_range[1] for a in actions)
    positions = []
    for t in times:
        _at(scene, first + t * fps)
        posed = tip.evaluated_get(bpy.context.evaluated_depsgraph_get())
        positions.append(list(posed.matrix_world.translation))
    return {
        "frame_start": scene.frame_start,
        "frame_end": scene.frame_end,
        "action_range": [first, last],
        "actions": len(actions),
        "positions": positions,
    }


def bvh(path: Path, fps: float) -> dict:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.frame_start = bpy.context.scene.frame_end = 1
    # The file is y up, metres: forward -Z, up Y turns it back to Blender's z up (the
    # importer's defaults); global_scale 1 keeps metres; frame_start 1; the file's own
    # Frame Time sets the scene's rate (use_fps_scale off: one BVH frame per scene frame).
    bpy.ops.import_anim.bvh(
        filepath=str(path),
        global_scale=1.0,
        frame_start=1,
        use_fps_scale=False,
        update_scene_fps=True,
        update_scene_duration=True,
        rotate_mode="NATIVE",
        axis_forward="-Z",
        axis_up="Y",
    )
    scene = bpy.context.scene  # the importer's, after it
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    arm = arms[0]
    root = next(b for b in arm.pose.bones if b.parent is None)
    first, last = (round(f) for f in arm.animation_data.action.frame_range)
    path_ = []
    for frame in range(first, last + 1):
        scene.frame_set(frame)
        posed = arm.evaluated_get(bpy.context.evaluated_depsgraph_get())
        bone = posed.pose.bones[root.name]
        path_.append(list((posed.matrix_world @ bone.matrix).translation))
    return {
        "bones": len(arm.data.bones),
        "root": root.name,
        "action_range": [first, last],
        "frame_start": scene.frame_start,
        "frame_end": scene.frame_end,
        "fps": scene.render.fps / scene.render.fps_base,
        "root_path": path_,
    }


def main() -> None:
    run = Path(sys.argv[1])
    fps = float(sys.argv[2])
    times = [float(x) for x in sys.argv[3:]]
    out = {"blender": bpy.app.version_string, "bvh": bvh(run / "skeleton.bvh", fps)}
    out["glb"] = glb(run / "animation.glb", fps, times)
    print("RESULT " + json.dumps(out))


main()
