# Run inside Blender by joints_test.sh: imports a BVH or a glTF binary given after "--" and prints
# "JOINTS <joints checked> <largest distance in metres>" comparing every bone's head at the given frames with the
# expected positions (gltf_expected's JSON: Y-up, frame indices from 0), or "MISSING <names>".
#   blender -b --factory-startup --python check_joints.py -- (bvh|glb) FILE EXPECTED.json
# Both importers turn Y-up into Blender's Z-up: (x, y, z) -> (x, -z, y).
import builtins
import json
import sys

import bpy
from mathutils import Vector

# Blender 3.4's BVH importer (Debian 12) opens the file with mode 'rU', which its Python 3.11 rejects;
# newer Blenders do not, and the patch is then a no-op.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

# Blender 3.4's glTF importer uses numpy's alias np.bool, which Debian 12's numpy 1.24 no longer has
# ("module 'numpy' has no attribute 'bool'"); it was the builtin bool. Newer Blenders do not use it.
import numpy  # noqa: E402

if not hasattr(numpy, "bool") or "bool" in getattr(numpy, "__former_attrs__", {}):
    numpy.bool = bool

kind, path, expected_path = sys.argv[sys.argv.index("--") + 1:][:3]
with open(expected_path) as f:
    expected = json.load(f)
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
rate = round(1.0 / expected["frame_time"])
scene.render.fps = rate
scene.render.fps_base = 1.0
if kind == "bvh":
    # One Blender frame per BVH frame, from frame 1.
    bpy.ops.import_anim.bvh(filepath=path, frame_start=1, use_fps_scale=False, update_scene_fps=False)
    first = 1
else:
    # glTF keys at seconds; the importer places them at seconds * the scene's fps, from frame 0.
    bpy.ops.import_scene.gltf(filepath=path)
    first = 0
armature = next(o for o in scene.objects if o.type == "ARMATURE")
missing = [n for n in expected["joints"] if n not in armature.pose.bones]
if missing:
    print("MISSING " + " ".join(missing), flush=True)
    sys.exit(0)
worst = 0.0
checked = 0
for k, frame in enumerate(expected["frames"]):
    scene.frame_set(first + frame)
    bpy.context.view_layer.update()
    for name, positions in expected["joints"].items():
        x, y, z = positions[k]
        want = Vector((x, -z, y))
        got = armature.matrix_world @ armature.pose.bones[name].head
        worst = max(worst, (got - want).length)
        checked += 1
print(f"JOINTS {checked} {worst * expected.get('metres_per_unit', 1.0):.9g}", flush=True)
