"""Import a GLB with Blender's glTF importer (headless) and print every bone's world position
at one animation frame, in glTF's Y-up axes, as one JSON line.

usage: blender -b --factory-startup --python blender_glb.py -- FILE.glb FRAME FPS
Debian's Blender 3.4 runs on the system Python and numpy (python3-numpy), which no longer has
`numpy.bool`, an alias its glTF importer uses: it is set back first. The importer turns glTF's Y-up into
Blender's Z-up, (x, y, z) -> (x, -z, y), which is undone here. It keys frame k of the file
(t = k / fps) on scene frame k + 1 (Blender's timeline starts at 1) when the scene runs at fps.
"""

import json
import sys
import warnings

import numpy

with warnings.catch_warnings():  # (numpy warns on the look-up of the removed alias)
    warnings.simplefilter("ignore")
    if not hasattr(numpy, "bool"):
        numpy.bool = bool

import bpy

path, frame, fps = sys.argv[sys.argv.index("--") + 1:][:3]
frame, fps = int(frame), float(fps)
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps, scene.render.fps_base = round(fps), 1.0
bpy.ops.import_scene.gltf(filepath=path)
armature = next(o for o in scene.objects if o.type == "ARMATURE")
meshes = [o for o in scene.objects if o.type == "MESH"]
action = armature.animation_data.action if armature.animation_data else None
first = int(action.frame_range[0]) if action else 1
scene.frame_set(first + frame)
bpy.context.view_layer.update()
positions = {}
for bone in armature.pose.bones:
    x, y, z = armature.matrix_world @ bone.head
    positions[bone.name] = [x, z, -y]
print("STORYMOTION " + json.dumps({
    "bones": [b.name for b in armature.data.bones],
    "meshes": len(meshes),
    "skinned": sum(1 for m in meshes if any(mod.type == "ARMATURE" for mod in m.modifiers)),
    "action_range": list(action.frame_range) if action else None,
    "positions": positions,
}))
