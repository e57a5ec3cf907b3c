"""Viseme Editor keyframe importer for Blender: keys-json (``viseme-solve --format keys-json``) onto shape keys.

As an add-on: Edit > Preferences > Add-ons > Install... this file, enable "Import: Viseme Editor keys";
then File > Import > Viseme Editor keys (.json) keys the active object.

Headless (no UI)::

    blender -b FILE.blend --python resources/blender/viseme_editor_import.py -- KEYS.json [--object NAME] [--save]

keys the shape keys of the object NAME (default: the active object; else the only mesh of the scene)
named after the parameters (``jaw_open``, ``lip_aperture`` ...), creating the missing ones (and the
Basis), with one keyframe per key of the file: value, and Bezier handles (FREE) from the file's
tangents, at frame ``scene.frame_start + frame``. The scene's frame rate is set to the file's when it
is a whole number. ``--save`` saves the .blend afterwards. Errors end with exit status 1 and one line
on stderr naming the file.
"""

bl_info = {
    "name": "Viseme Editor keys",
    "author": "viseme-editor contributors",
    "version": (1, 0, 0),
    "blender": (2, 93, 0),
    "location": "File > Import > Viseme Editor keys (.json)",
    "description": "Key shape keys from viseme-solve --format keys-json",
    "category": "Import-Export",
}

import json
import math
import sys

FORMAT_ID = "viseme-editor-keys"


class KeysError(Exception):
    pass


def read_keys(path):
    """The keys document of ``path``, checked; KeysError naming the file otherwise."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except OSError as e:
        raise KeysError(f"{path}: cannot read ({e.strerror or e})")
    except ValueError as e:
        raise KeysError(f"{path}: not valid JSON ({e})")
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_ID:
        raise KeysError(f"{path}: not a viseme editor keys file (expected \"format\": \"{FORMAT_ID}\")")
    params = doc.get("parameters")
    if not isinstance(params, dict) or not params:
        raise KeysError(f"{path}: no \"parameters\" with keys")
    for name, keys in params.items():
        if not isinstance(keys, list):
            raise KeysError(f"{path}: parameters.{name}: expected a list of keys")
        for i, k in enumerate(keys):
            try:
                ok = all(math.isfinite(float(k[f])) for f in ("frame", "value"))
            except (KeyError, TypeError, ValueError):
                ok = False
            if not ok:
                raise KeysError(f"{path}: parameters.{name}[{i}]: a key needs a numeric frame and value")
    return doc


def pick_object(context, name=None):
    import bpy

    if name:
        obj = bpy.data.objects.get(name)
        if obj is None:
            raise KeysError(f"no object named {name!r} (objects: {', '.join(o.name for o in bpy.data.objects)})")
    else:
        obj = context.view_layer.objects.active
        if obj is None:
            meshes = [o for o in context.scene.objects if o.type == "MESH"]
            if len(meshes) != 1:
                raise KeysError("no active object: name one with --object NAME")
            obj = meshes[0]
    if obj.type != "MESH":
        raise KeysError(f"object {obj.name!r} is a {obj.type}, not a mesh: it has no shape keys")
    return obj


def apply_keys(obj, doc, scene=None):
    """Key ``obj``'s shape keys from ``doc``; returns {parameter: number of keys}."""
    import bpy

    scene = scene or bpy.context.scene
    fps = float(doc.get("fps") or 0)
    if fps > 0 and abs(fps - round(fps)) < 1e-9:
        scene.render.fps = int(round(fps))
        scene.render.fps_base = 1.0
    start = scene.frame_start
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    blocks = obj.data.shape_keys.key_blocks
    counts = {}
    last = start
    for name, keys in doc["parameters"].items():
        block = blocks.get(name)
        if block is None:
            block = obj.shape_key_add(name=name, from_mix=False)
        block.slider_min = min(block.slider_min, -1.0)
        block.slider_max = max(block.slider_max, 2.0)
        path = f'key_blocks["{name}"].value'
        for k in keys:
            block.value = float(k["value"])
            block.keyframe_insert("value", frame=start + float(k["frame"]))
        key_data = obj.data.shape_keys
        fcurve = key_data.animation_data.action.fcurves.find(path)
        if fcurve is not None:
            by_frame = {round(p.co[0], 6): p for p in fcurve.keyframe_points}
            for k in keys:
                p = by_frame.get(round(start + float(k["frame"]), 6))
                if p is None:
                    continue
                p.interpolation = "BEZIER"
                p.handle_left_type = "FREE"
                p.handle_right_type = "FREE"
                if "handle_left" in k and "handle_right" in k:
                    p.handle_left = (start + float(k["handle_left"][0]), float(k["handle_left"][1]))
                    p.handle_right = (start + float(k["handle_right"][0]), float(k["handle_right"][1]))
            fcurve.update()
        counts[name] = len(keys)
        if keys:
            last = max(last, start + int(math.ceil(max(float(k["frame"]) for k in keys))))
    scene.frame_end = max(scene.frame_end, last)
    return counts


try:
    import bpy
    from bpy.props import StringProperty
    from bpy_extras.io_utils import ImportHelper
except ImportError:  # imported outside Blender (tests read bl_info and read_keys)
    bpy = None


if bpy is not None:
    class IMPORT_OT_viseme_editor_keys(bpy.types.Operator, ImportHelper):
        """Key the active object's shape keys from a viseme editor keys file"""

        bl_idname = "import_anim.viseme_editor_keys"
        bl_label = "Import Viseme Editor keys"
        bl_options = {"REGISTER", "UNDO"}
        filename_ext = ".json"
        filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
        object_name: StringProperty(name="Object", description="Object to key (empty: the active object)",
                                    default="")

        def execute(self, context):
            try:
                doc = read_keys(self.filepath)
                obj = pick_object(context, self.object_name or None)
                counts = apply_keys(obj, doc, context.scene)
            except KeysError as e:
                self.report({"ERROR"}, str(e))
                return {"CANCELLED"}
            self.report({"INFO"}, f"Keyed {len(counts)} shape keys of {obj.name}")
            return {"FINISHED"}

    def _menu(self, context):
        self.layout.operator(IMPORT_OT_viseme_editor_keys.bl_idname, text="Viseme Editor keys (.json)")


def register():
    bpy.utils.register_class(IMPORT_OT_viseme_editor_keys)
    bpy.types.TOPBAR_MT_file_import.append(_menu)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu)
    bpy.utils.unregister_class(IMPORT_OT_viseme_editor_keys)


def _headless(argv):
    import argparse

    args = argv[argv.index("--") + 1:] if "--" in argv else []
    p = argparse.ArgumentParser(prog="viseme_editor_import.py", description="Key shape keys from a keys-json file")
    p.add_argument("keys", metavar="KEYS.json")
    p.add_argument("--object", metavar="NAME")
    p.add_argument("--save", action="store_true", help="save the .blend file afterwards")
    opts = p.parse_args(args)
    try:
        doc = read_keys(opts.keys)
        obj = pick_object(bpy.context, opts.object)
        counts = apply_keys(obj, doc)
    except KeysError as e:
        sys.stderr.write(f"viseme_editor_import: error: {e}\n")
        sys.stderr.flush()
        sys.exit(1)
    print(f"viseme_editor_import: keyed {sum(counts.values())} keys on {len(counts)} shape keys of {obj.name}")
    if opts.save:
        bpy.ops.wm.save_mainfile()


if __name__ == "__main__" and bpy is not None:
    if bpy.app.background and "--" in sys.argv:
        _headless(sys.argv)
    else:
        register()
