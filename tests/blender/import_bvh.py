# Run by bvh_import_test.sh inside Blender: imports the BVH given after "--" and prints
# "IMPORTED <bones> <frames of the action>".
import builtins
import sys

import bpy

# Blender 3.4's importer (Debian 12) opens the file with mode 'rU', which its Python 3.11 rejects;
# newer Blenders do not, and the patch is then a no-op.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path)
armature = next(o for o in bpy.data.objects if o.type == "ARMATURE")
action = armature.animation_data.action
first, last = action.frame_range
print(f"IMPORTED {len(armature.data.bones)} {int(round(last - first)) + 1}", flush=True)
