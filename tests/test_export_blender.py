"""resources/blender/viseme_editor_import.py in real Blender (Debian's `blender` package), headless.

Skipped, saying so, only where no `blender` executable is on PATH. The check reads the keyed F-curves
back in a second Blender run and evaluates them at every frame against the solved curves."""

from __future__ import annotations

import ast
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ADDON = ROOT / "resources" / "blender" / "viseme_editor_import.py"
SRC = ROOT / "tests" / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"
BLENDER = shutil.which("blender")
needs_blender = pytest.mark.skipif(BLENDER is None, reason="Blender is not installed (apt-get install blender)")

MAKE_SCENE = """
import bpy
bpy.ops.mesh.primitive_uv_sphere_add()
bpy.context.active_object.name = "Head"
cube = bpy.data.objects["Cube"]
cube.shape_key_add(name="Basis")
cube.shape_key_add(name="jaw_open")          # one existing shape key: reused, not duplicated
bpy.context.view_layer.objects.active = cube  # the active object
bpy.ops.wm.save_as_mainfile(filepath={path!r})
"""

READ_BACK = """
import bpy, json
out = {{}}
scene = bpy.context.scene
for obj in bpy.data.objects:
    keys = obj.data.shape_keys if obj.type == "MESH" else None
    if keys is None:
        continue
    names = [b.name for b in keys.key_blocks]
    curves = {{}}
    if keys.animation_data and keys.animation_data.action:
        for fc in keys.animation_data.action.fcurves:
            name = fc.data_path.split('"')[1]
            curves[name] = {{"n_keys": len(fc.keyframe_points),
                            "values": [fc.evaluate(scene.frame_start + k) for k in range({n})]}}
    out[obj.name] = {{"shape_keys": names, "curves": curves}}
out["fps"] = scene.render.fps
with open({path!r}, "w") as fh:
    json.dump(out, fh)
"""


def blender(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([BLENDER, "-b", *args], capture_output=True, text=True, timeout=120)


def test_addon_has_bl_info_register_and_an_import_operator():
    tree = ast.parse(ADDON.read_text())
    names = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    assert {"register", "unregister", "read_keys", "apply_keys"} <= names
    src = ADDON.read_text()
    assert "bl_info" in src and "bpy.types.Operator" in src and "TOPBAR_MT_file_import" in src


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    d = tmp_path_factory.mktemp("bl")
    for fmt, name in (("keys-json", "keys.json"), ("json", "curves.json")):
        r = subprocess.run([sys.executable, "-m", "viseme_editor.cli", str(SRC), "--format", fmt, "--tolerance",
                            "0.005", "-o", str(d / name)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    return d, json.loads((d / "keys.json").read_text()), json.loads((d / "curves.json").read_text())


def make_scene(d: Path) -> Path:
    blend = d / "scene.blend"
    r = blender("--factory-startup", "--python-expr", MAKE_SCENE.format(path=str(blend)))
    assert r.returncode == 0 and blend.exists(), r.stderr[-2000:]
    return blend


def read_back(blend: Path, n: int, d: Path) -> dict:
    out = d / "back.json"
    r = blender(str(blend), "--python-expr", READ_BACK.format(path=str(out), n=n))
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(out.read_text())


@needs_blender
@pytest.mark.parametrize("target", [None, "Head"])
def test_headless_import_keys_the_shape_keys_and_reproduces_the_curves(solved, target, tmp_path):
    d, keys, curves = solved
    blend = make_scene(tmp_path)
    extra = ["--object", target] if target else []
    r = blender(str(blend), "--python", str(ADDON), "--", str(d / "keys.json"), *extra, "--save")
    assert r.returncode == 0, r.stderr[-2000:]
    name = target or "Cube"
    assert f"of {name}" in r.stdout
    back = read_back(blend, curves["n_frames"], tmp_path)
    assert back["fps"] == 30
    obj = back[name]
    params = curves["parameters"]
    assert set(params) <= set(obj["shape_keys"])
    assert obj["shape_keys"].count("jaw_open") == 1 and obj["shape_keys"][0] == "Basis"
    for p in params:
        assert obj["curves"][p]["n_keys"] == len(keys["parameters"][p])
        err = max(abs(a - b) for a, b in zip(obj["curves"][p]["values"], curves["curves"][p]))
        assert err <= 0.005 + 1e-4, (p, err)  # Blender's Bezier is the Hermite fit the export checked
    other = "Cube" if target else "Head"
    assert not back.get(other, {}).get("curves")  # only the chosen object is keyed


@needs_blender
def test_headless_errors_are_one_line_naming_the_problem(solved, tmp_path):
    d, _, _ = solved
    blend = make_scene(tmp_path)
    r = blender(str(blend), "--python", str(ADDON), "--", str(d / "keys.json"), "--object", "Nobody")
    assert r.returncode == 1
    assert "viseme_editor_import: error: no object named 'Nobody'" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    r = blender(str(blend), "--python", str(ADDON), "--", str(bad))
    assert r.returncode == 1 and f"{bad}: not a viseme editor keys file" in r.stderr
