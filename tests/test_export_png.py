"""``--format png``: one image per frame, the animator's mouth drawings or the parametric mouth."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtGui import QImage

from viseme_editor import pipeline
from viseme_editor.core.bundled import resource_path
from viseme_editor.io.export import ExportData, nearest_shapes
from viseme_editor.io.export.shapes import speech_frames
from viseme_editor.mouth.folder import FolderFrames, MouthFolder
from viseme_editor.mouth.shapes import AJAR, CLOSED_APERTURE

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "tests" / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"
PRESTON_BLAIR = resource_path("mouths", "preston_blair")


def solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", *args], capture_output=True, text=True, cwd=ROOT)


def same_pixels(a: QImage, b: QImage) -> bool:
    a = a.convertToFormat(QImage.Format.Format_ARGB32)
    b = b.convertToFormat(QImage.Format.Format_ARGB32)
    return a.size() == b.size() and bytes(a.constBits()) == bytes(b.constBits())


@pytest.fixture(scope="module")
def data():
    return ExportData.from_pipeline(pipeline.run(SRC))


def test_bundled_sets_are_complete():
    assert MouthFolder.load(PRESTON_BLAIR).shape_set == "preston_blair"
    assert MouthFolder.load(resource_path("mouths", "rhubarb")).shape_set == "rhubarb"


def test_closure_frames_are_exactly_the_mbp_drawing(tmp_path, data):
    out = tmp_path / "frames"
    r = solve(str(SRC), "--format", "png", "--mouths", str(PRESTON_BLAIR), "--size", "400x300", "-o", str(out))
    assert r.returncode == 0, r.stderr
    files = sorted(out.glob("mouth_*.png"))
    assert len(files) == data.n_frames and not list(out.glob(".*"))
    folder = MouthFolder.load(PRESTON_BLAIR)
    mbp, fv = folder.frame_image("MBP", 400, 300), folder.frame_image("FV", 400, 300)
    aperture = data.curve("lip_aperture")
    speech = speech_frames(data.phones, data.n_frames, data.fps, data.viseme_set)
    closures = [k for k in range(data.n_frames) if aperture[k] <= CLOSED_APERTURE and speech[k]]
    assert len(closures) >= 3  # the M of "my", "name", the B of "baldy"
    for k in range(data.n_frames):
        image = QImage(str(files[k]))
        assert image.hasAlphaChannel() and image.pixelColor(0, 0).alpha() == 0  # transparent around
        if same_pixels(image, mbp):
            assert aperture[k] <= AJAR, k  # the closed drawing never shows open lips
    for k in closures:
        assert same_pixels(QImage(str(files[k])), mbp), k
    tucked = [k for k in range(data.n_frames) if data.curve("lower_lip_tuck")[k] >= 0.5
              and aperture[k] > CLOSED_APERTURE]
    assert all(same_pixels(QImage(str(files[k])), fv) for k in tucked)
    # the images are the export's own choice, frame by frame
    shapes = [c.shape for c in nearest_shapes(data, "preston_blair") for _ in range(c.frames)]
    frames = FolderFrames(folder, shapes, data.fps)
    assert all(same_pixels(QImage(str(files[k])), frames.image_at(k / data.fps, 400, 300)) for k in (0, 20, 40))


def test_parametric_mouth_at_1920x1080_with_an_alpha_channel(tmp_path, data):
    out = tmp_path / "hd"
    r = solve(str(SRC), "--format", "png", "--size", "1920x1080", "-o", str(out))
    assert r.returncode == 0, r.stderr
    files = sorted(out.glob("mouth_*.png"))
    assert len(files) == data.n_frames
    aperture = data.curve("lip_aperture")
    k = int(np.argmax(aperture))
    image = QImage(str(files[k]))
    assert (image.width(), image.height()) == (1920, 1080) and image.hasAlphaChannel()
    assert image.pixelColor(0, 0).alpha() == 0 and image.pixelColor(1919, 1079).alpha() == 0
    centre = image.pixelColor(960, 540 - 140)  # inside the open mouth: opaque
    assert centre.alpha() == 255
    alpha = np.array([image.pixelColor(x, 540).alpha() for x in range(0, 1920, 20)])
    assert (alpha == 0).sum() > 40 and (alpha == 255).sum() > 20  # the mouth alone, nothing around it
    r = solve(str(SRC), "--format", "png", "--size", "64x48", "--background", "skin", "-o", str(tmp_path / "skin"))
    assert r.returncode == 0, r.stderr
    assert QImage(str(tmp_path / "skin" / files[0].name)).pixelColor(0, 0).alpha() == 255


def test_an_svg_folder_with_only_rhubarbs_basic_shapes(tmp_path, data):
    folder = tmp_path / "svg"
    folder.mkdir()
    colours = dict(zip("ABCDEF", ("#000000", "#ff0000", "#00ff00", "#0000ff", "#ffff00", "#00ffff")))
    for name, colour in colours.items():
        (folder / f"{name.lower()}.svg").write_text(
            f'<svg xmlns="http://www.w3.org/2000/svg" width="40" height="30"><rect width="40" height="30" '
            f'fill="{colour}"/></svg>')
    mouths = MouthFolder.load(folder)
    assert mouths.shape_set == "rhubarb" and mouths.files["X"] == mouths.files["A"]  # X falls back to A
    image = mouths.frame_image("X", 80, 60)
    assert image.pixelColor(40, 30).name() == "#000000" and image.pixelColor(40, 30).alpha() == 255
    out = tmp_path / "frames"
    r = solve(str(SRC), "--format", "png", "--mouths", str(folder), "-o", str(out))
    assert r.returncode == 0, r.stderr
    first = QImage(str(sorted(out.glob("*.png"))[0]))
    assert (first.width(), first.height()) == (40, 30)  # the drawings' own size by default


@pytest.mark.parametrize("args, needle", [
    (["--mouths", "nowhere"], "--mouths"),
    (["--size", "10by10"], "--size"),
    (["--size", "0x10"], "--size"),
    (["--background", "nonsense"], "--background"),
])
def test_bad_image_options_are_usage_errors(tmp_path, args, needle):
    r = solve(str(SRC), "--format", "png", *args, "-o", str(tmp_path / "x"))
    assert r.returncode == 2 and needle in r.stderr, r.stderr
    assert not (tmp_path / "x").exists() or not list((tmp_path / "x").iterdir())


def test_png_needs_an_output_folder_and_a_folder_missing_a_drawing_is_named(tmp_path):
    r = solve(str(SRC), "--format", "png")
    assert r.returncode == 2 and "-o" in r.stderr
    partial = tmp_path / "partial"
    partial.mkdir()
    for name in ("AI", "E", "O", "U", "etc", "L", "WQ", "FV", "rest"):  # no MBP
        (partial / f"{name}.png").write_bytes((PRESTON_BLAIR / f"{name}.png").read_bytes())
    r = solve(str(SRC), "--format", "png", "--mouths", str(partial), "-o", str(tmp_path / "out"))
    assert r.returncode == 2 and "MBP" in r.stderr, r.stderr
