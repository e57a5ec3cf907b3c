"""``viseme-solve INPUT --format png -o OUTDIR``: one image per frame of the solved curves.

With ``--mouths DIR`` each frame is the animator's drawing of the shape chosen for it (the same
choice as the moho-dat and rhubarb-json exports, with ``--shapes``' set taken from the folder and
``--hold`` / ``--twos`` applied); without it, the parametric mouth of the frame's pose. Images are
``OUTDIR/mouth_00000.png`` ..., frame k at k / fps, on a transparent background by default.
"""

from __future__ import annotations

import os
from pathlib import Path

from viseme_editor.cli.options import UsageError

DEFAULT_SIZE = (320, 240)


def check_output_folder(output: str) -> None:
    """UsageError when ``output`` is an existing file (the images need a folder)."""
    if os.path.exists(output) and not os.path.isdir(output):
        raise UsageError(f"-o {output}: --format png writes a folder of images, and this is a file")


def write_png_sequence(run, output: str, options: dict, images: dict) -> list[Path]:
    """Write the images of a pipeline run into the folder ``output``; their paths."""
    check_output_folder(output)
    from PySide6.QtGui import QColor

    from viseme_editor.io.export import ExportData
    from viseme_editor.io.export.shapes import frame_shapes
    from viseme_editor.mouth import MouthTrack
    from viseme_editor.mouth.folder import FolderFrames
    from viseme_editor.mouth.png_sequence import export_folder_sequence, export_png_sequence
    from viseme_editor.mouth.render import COLOURS

    background = images["background"].lower()
    colour = None if background == "transparent" else COLOURS["skin"] if background == "skin" else QColor(
        images["background"])
    data = ExportData.from_pipeline(run)
    folder = images["mouths"]
    if folder is not None:
        shapes = frame_shapes(data, folder.shape_set, min_hold=options.get("min_hold", 1),
                              on_twos=options.get("on_twos", False))
        size = images["size"] or folder.natural_size(DEFAULT_SIZE)
        frames = FolderFrames(folder, shapes, data.fps)
        return export_folder_sequence(frames, output, size, background=colour)
    track = MouthTrack.from_result(run.result, phones=[(p.start, p.end, p.text) for p in data.phones])
    size = images["size"] or DEFAULT_SIZE
    if colour is None or background == "skin":
        return export_png_sequence(track, output, fps=data.fps, size=size, transparent=colour is None)
    return _over_colour(export_png_sequence(track, output, fps=data.fps, size=size, transparent=True), colour)


def _over_colour(paths: list[Path], colour) -> list[Path]:
    """Put each transparent image over a solid colour (rewritten in place, atomically)."""
    from PySide6.QtGui import QImage, QPainter

    for path in paths:
        image = QImage(str(path))
        flat = QImage(image.size(), QImage.Format.Format_ARGB32)
        flat.fill(colour)
        painter = QPainter(flat)
        painter.drawImage(0, 0, image)
        painter.end()
        tmp = path.with_name(f".{path.stem}.tmp.png")
        if not flat.save(str(tmp), "PNG"):
            raise OSError(f"{tmp}: the image could not be written")
        os.replace(tmp, path)
    return paths
