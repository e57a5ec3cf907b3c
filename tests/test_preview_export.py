"""File > Export Mouth PNG Sequence in the assembled editor (player and preview installed)."""

from __future__ import annotations

from PySide6.QtGui import QImage

from qt_conftest import *  # noqa: F401,F403 - fixtures


def test_editor_exports_the_mouth_as_png_frames(assembled_editor, prompter, tmp_path):
    from viseme_editor.app import export_mouth_sequence

    ed = assembled_editor
    titles = [a.text() for a in ed.window.file_menu.actions()]
    assert "Export Mouth &PNG Sequence..." in titles
    assert titles.index("Export Mouth &PNG Sequence...") < titles.index("&Quit")
    out = tmp_path / "frames"
    out.mkdir()
    prompter.answer("directory", str(out))
    n = export_mouth_sequence(ed)
    files = sorted(out.glob("*.png"))
    assert n == len(files) == ed.solution.result.trajectory.shape[0]
    assert not QImage(str(files[0])).isNull()
    # an unwritable target gives a message naming it, and the document is untouched
    state = ed.document.state
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    assert export_mouth_sequence(ed, str(blocker / "sub")) == 0
    assert prompter.errors and str(blocker / "sub") in prompter.errors[-1][1]
    assert ed.document.state == state
