"""The preview draws a mouth folder: at a closure the widget shows exactly the folder's MBP drawing,
and it follows the playhead from drawing to drawing."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QRectF
from PySide6.QtGui import QImage, QPainter

from viseme_editor import pipeline
from viseme_editor.core.bundled import resource_path
from viseme_editor.io.export import ExportData
from viseme_editor.io.export.shapes import frame_shapes
from viseme_editor.mouth import MouthTrack
from viseme_editor.mouth.folder import FolderFrames, MouthFolder
from viseme_editor.mouth.render import COLOURS
from viseme_editor.widgets.mouth_preview import MouthPreview

SRC = Path(__file__).parent / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"


def expected(folder: MouthFolder, shape: str, width: int, height: int) -> QImage:
    image = QImage(width, height, QImage.Format.Format_ARGB32_Premultiplied)
    painter = QPainter(image)
    painter.fillRect(image.rect(), COLOURS["skin"])
    folder.paint(painter, QRectF(0, 0, width, height), shape)
    painter.end()
    return image


def shown(widget: MouthPreview) -> QImage:
    return widget.grab().toImage().convertToFormat(QImage.Format.Format_ARGB32_Premultiplied)


def test_the_preview_shows_the_folders_drawing_of_the_frame(qtbot):
    run = pipeline.run(SRC)
    data = ExportData.from_pipeline(run)
    folder = MouthFolder.load(resource_path("mouths", "preston_blair"))
    frames = FolderFrames(folder, frame_shapes(data, folder.shape_set), data.fps)
    preview = MouthPreview(show_label=False)
    qtbot.addWidget(preview)
    preview.resize(400, 300)
    preview.show()
    preview.set_track(MouthTrack.from_result(run.result, phones=[(p.start, p.end, p.text) for p in data.phones]))
    preview.set_drawings(frames)
    closure = frames.shapes.index("MBP")
    opened = next(k for k in range(closure, len(frames.shapes)) if frames.shapes[k] == "AI")
    for k, shape in ((closure, "MBP"), (opened, "AI")):
        before = preview.update_requests
        preview.set_time(k / data.fps)
        assert preview.update_requests > before
        qtbot.waitUntil(lambda: shown(preview) == expected(folder, shape, 400, 300), timeout=2000)
    preview.set_drawings(None)  # back to the parametric mouth
    assert shown(preview) != expected(folder, "AI", 400, 300)
