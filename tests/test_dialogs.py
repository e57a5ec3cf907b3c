"""The real prompter's dialogs, driven by real key events (the editor tests use a recording stand-in)."""

from __future__ import annotations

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
