"""Import a BVH in Blender (headless) and print what it saw as one JSON line.

usage: blender -b --factory-startup --python blender_bvh.py -- FILE.bvh
Blender 3.4's importer opens files with mode 'rU', which Python 3.11 no longer accepts
(Debian's blender runs on the system Python), so 'U' is dropped from open() modes first.
"""

import builtins
import json
import sys

_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", "") if isinstance(mode, str) else mode, *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.import_anim.bvh(
    filepath=path,
    global_scale=1.0,
    frame_start=1,
    use_fps_scale=False,
    update_scene_fps=True,
    update_scene_duration=True,
    rotate_mode="NATIVE",
)
obj = bpy.context.object
action = obj.animation_data.action
root = obj.data.bones[0].name
location = [c for c in action.fcurves if c.data_path == f'pose.bones["{root}"].location']
keys = min(len(c.keyframe_points) for c in location)
bpy.context.scene.frame_set(1)
print(
    "STORYMOTION "
    + json.dumps(
        {
            "bones": [b.name for b in obj.data.bones],
            "frames": keys,
            "frame_end": bpy.context.scene.frame_end,
            "fps": bpy.context.scene.render.fps / bpy.context.scene.render.fps_base,
            "root": root,
            "root_head_first": list(obj.pose.bones[root].head),
        }
    )
)
