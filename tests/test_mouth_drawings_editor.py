"""The editor draws an animator's mouth folder: View > Mouth Drawings chooses it (the bundled sets or
a folder), the preview then shows the drawing the exporters choose for the frame under the playhead
(closures as MBP), File > Export Mouth PNG Sequence writes those drawings, and the choice is kept
for the next run. Real widgets, real mouse events (offscreen)."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QImage

from qt_conftest import *  # noqa: F401,F403 - fixtures
from test_animator_workflow import animator, click_menu, wave_pos  # noqa: F401 - fixture


def pixels(image: QImage) -> np.ndarray:
    image = image.convertToFormat(QImage.Format.Format_ARGB32)
    return np.frombuffer(image.constBits(), np.uint8, image.sizeInBytes()).reshape(image.height(), -1).copy()


def closure_time(ed) -> float:
    """The middle of the first /m/ of the demo (the lips are closed there)."""
    key = next(k for k in ed.document.track if k.label == "M")
    return key.time


def test_the_preview_draws_the_bundled_preston_blair_set_closed_on_m(qtbot, animator):
    ed = animator
    vp = ed.window.timeline.view.viewport()
    t = closure_time(ed)
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=wave_pos(ed, t))
    assert ed.preview.drawing_shown is None  # the parametric mouth by default
    parametric = pixels(ed.preview.grab().toImage())
    click_menu(qtbot, ed.window.view_menu, "Mouth Drawings", "Preston Blair (bundled drawings)")
    assert ed.drawings.folder is not None and ed.drawings.folder.shape_set == "preston_blair"
    assert ed.preview.drawing_shown == "MBP"
    drawn = pixels(ed.preview.grab().toImage())
    assert drawn.shape == parametric.shape and not np.array_equal(drawn, parametric)
    assert ed.drawings_actions[ed.drawings.path].isChecked()
    click_menu(qtbot, ed.window.view_menu, "Mouth Drawings", "Parametric Mouth")
    assert ed.preview.drawing_shown is None and ed.drawings.folder is None


def test_a_folder_that_is_not_a_mouth_set_is_refused_by_name_and_nothing_changes(qtbot, animator, tmp_path):
    ed = animator
    click_menu(qtbot, ed.window.view_menu, "Mouth Drawings", "Rhubarb (bundled drawings)")
    before = ed.drawings.path
    bad = tmp_path / "my_mouths"
    bad.mkdir()
    QImage(8, 8, QImage.Format.Format_ARGB32).save(str(bad / "MBP.png"))
    ed.prompter.answer("directory", str(bad))
    click_menu(qtbot, ed.window.view_menu, "Mouth Drawings", "Choose Folder...")
    title, text = ed.prompter.errors[-1]
    assert title == "Mouth drawings" and "my_mouths" in text and "no drawing for" in text
    assert ed.drawings.path == before and ed.drawings_actions[before].isChecked()
    assert ed.preview.drawing_shown is not None  # still the Rhubarb drawings


def test_the_png_export_writes_the_chosen_drawings_closed_at_the_m(qtbot, animator, tmp_path):
    ed = animator
    click_menu(qtbot, ed.window.view_menu, "Mouth Drawings", "Preston Blair (bundled drawings)")
    out = tmp_path / "frames"
    ed.prompter.answer("directory", str(out))
    click_menu(qtbot, ed.window.file_menu, "Export Mouth PNG Sequence...")
    files = sorted(out.glob("mouth_*.png"))
    fps = ed.document.settings.fps
    assert len(files) == ed.solution.result.trajectory.shape[0]
    folder = ed.drawings.folder
    frame = int(round(closure_time(ed) * fps))
    written = QImage(str(files[frame]))
    assert written.hasAlphaChannel()
    expected = folder.frame_image("MBP", written.width(), written.height())
    assert np.array_equal(pixels(written), pixels(expected))
    first = QImage(str(files[0]))  # the clip starts in silence: the rest drawing
    assert np.array_equal(pixels(first), pixels(folder.frame_image("rest", first.width(), first.height())))


def test_the_choice_is_kept_for_the_next_run_and_a_vanished_folder_falls_back(qtbot, isolated_settings, tmp_path):
    import shutil

    from viseme_editor.app import build_editor
    from viseme_editor.widgets.mouth_drawings import bundled_folder
    from qt_conftest import RecordingPrompter

    mine = tmp_path / "mine"
    shutil.copytree(bundled_folder("rhubarb"), mine)
    first = build_editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "a"), show=True)
    qtbot.addWidget(first.window)
    try:
        first.prompter.answer("directory", str(mine))
        click_menu(qtbot, first.window.view_menu, "Mouth Drawings", "Choose Folder...")
        assert first.drawings.path == str(mine)
    finally:
        first.close()
    second = build_editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "b"), show=True)
    qtbot.addWidget(second.window)
    try:
        assert second.drawings.path == str(mine) and second.drawings.folder.shape_set == "rhubarb"
    finally:
        second.close()
    shutil.rmtree(mine)
    third = build_editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "c"), show=True)
    qtbot.addWidget(third.window)
    try:
        assert third.drawings.folder is None
        assert "mine" in third.window.statusBar().currentMessage()
    finally:
        third.close()
