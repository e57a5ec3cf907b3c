"""The real prompter's dialogs, driven by real key events (the editor tests use a recording stand-in)."""

from __future__ import annotations

import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QApplication, QComboBox

from qt_conftest import *  # noqa: F401,F403 - fixtures


def _type_into_dialog(qtbot, keys, result):
    def go():
        dialog = QApplication.activeModalWidget()
        if dialog is None:  # not shown yet
            QTimer.singleShot(20, go)
            return
        qtbot.wait(30)  # the dialog's own first event-loop pass (where the cursor is placed)
        target = dialog.focusWidget() or dialog
        if isinstance(target, QComboBox):
            target = target.lineEdit()
        qtbot.keyClicks(target, keys)
        result.append(target.text() if hasattr(target, "text") else None)
        qtbot.keyClick(target, Qt.Key.Key_Return)
        # should Return not accept (a completer popup took it), fail instead of hanging
        QTimer.singleShot(1000, lambda: dialog.reject() if dialog.isVisible() else None)
    QTimer.singleShot(20, go)


def test_typing_after_a_preset_letter_continues_the_label(qtbot):
    """S typed on the track opens the dialog with "S"; typing H there must give SH, not replace S
    (a selected preset made it "H", completed to "HH")."""
    from viseme_editor.widgets.dialogs import QtPrompter

    seen = []
    _type_into_dialog(qtbot, "H", seen)
    answer = QtPrompter().item("Relabel", "Label:", ["AA", "HH", "S", "SH", "T"], current="S")
    assert seen == ["SH"]
    assert answer == "SH"


def test_a_preset_label_can_be_accepted_as_it_is(qtbot):
    from viseme_editor.widgets.dialogs import QtPrompter

    _type_into_dialog(qtbot, "", [])
    assert QtPrompter().item("Relabel", "Label:", ["AA", "M"], current="M") == "M"


def _recovery_entries(tmp_path, names):
    """Real recovery files (one per project name) read as the session reads them."""
    from viseme_editor.core.track import DocumentState
    from viseme_editor.io import project as project_io
    from viseme_editor.services.session import RecoveryEntry

    entries = []
    for i, name in enumerate(names):
        path = str(tmp_path / f"session-1-{i}.recovery.vproj")
        project_io.save_recovery(path, DocumentState(), None, str(tmp_path / name))
        entries.append(RecoveryEntry.read(path))
    return entries


def _click_in_recovery_dialog(qtbot, act):
    from viseme_editor.widgets.dialogs import RecoveryDialog

    def go():
        dialog = QApplication.activeModalWidget()
        if not isinstance(dialog, RecoveryDialog):
            QTimer.singleShot(20, go)
            return
        act(dialog)
        QTimer.singleShot(1000, lambda: dialog.reject() if dialog.isVisible() else None)  # never hang
    QTimer.singleShot(20, go)


def _click_row(qtbot, dialog, row: int, double: bool = False) -> None:
    table = dialog.table
    centre = table.visualItemRect(table.topLevelItem(row)).center()
    qtbot.mouseClick(table.viewport(), Qt.MouseButton.LeftButton, pos=centre)
    if double:  # a double click is a click and then the double-click event, as a mouse sends them
        qtbot.mouseDClick(table.viewport(), Qt.MouseButton.LeftButton, pos=centre)


@pytest.mark.parametrize("clicks, answer", [
    (lambda qtbot, d: (_click_row(qtbot, d, 1), qtbot.mouseClick(d.discard_button, Qt.MouseButton.LeftButton)), (1, True)),
    (lambda qtbot, d: (_click_row(qtbot, d, 1), qtbot.mouseClick(d.recover_button, Qt.MouseButton.LeftButton)), (1, False)),
    (lambda qtbot, d: _click_row(qtbot, d, 1, double=True), (1, False)),
    (lambda qtbot, d: qtbot.mouseClick(d.recover_button, Qt.MouseButton.LeftButton), (0, False)),  # the newest is preset
    (lambda qtbot, d: qtbot.mouseClick(d.later_button, Qt.MouseButton.LeftButton), (None, False)),
    (lambda qtbot, d: qtbot.keyClick(d, Qt.Key.Key_Escape), (None, False)),
])
def test_the_recovery_dialog_lists_every_file_and_answers_per_file(qtbot, tmp_path, clicks, answer):
    from viseme_editor.widgets.dialogs import QtPrompter

    entries = _recovery_entries(tmp_path, ["a.vproj", "b.vproj"])
    shown = []

    def act(dialog):
        table = dialog.table
        shown.append([[table.topLevelItem(r).text(c) for c in range(3)] for r in range(table.topLevelItemCount())])
        clicks(qtbot, dialog)
    _click_in_recovery_dialog(qtbot, act)
    assert QtPrompter().choose_recovery("Recover unsaved work", entries) == answer
    (rows,) = shown
    assert [r[0] for r in rows] == [str(tmp_path / "a.vproj"), str(tmp_path / "b.vproj")]
    assert all(r[1] == e.time_text and r[2] == e.size_text and "bytes" in r[2] for r, e in zip(rows, entries))
