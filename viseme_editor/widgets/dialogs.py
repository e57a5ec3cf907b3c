"""The real prompter: message boxes and file dialogs. Tests pass a recording stand-in instead."""

from __future__ import annotations

from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QComboBox, QFileDialog, QInputDialog, QMessageBox, QWidget


class QtPrompter:
    def __init__(self, parent: QWidget | None = None) -> None:
        self.parent = parent

    def error(self, title: str, text: str) -> None:
        QMessageBox.warning(self.parent, title, text)

    def info(self, title: str, text: str) -> None:
        QMessageBox.information(self.parent, title, text)

    def ask_yes_no(self, title: str, text: str) -> bool:
        return QMessageBox.question(self.parent, title, text) == QMessageBox.StandardButton.Yes

    def ask_save_discard_cancel(self, title: str, text: str) -> str:
        b = QMessageBox.StandardButton
        answer = QMessageBox.question(self.parent, title, text, b.Save | b.Discard | b.Cancel, b.Save)
        return {b.Save: "save", b.Discard: "discard"}.get(answer, "cancel")

    def open_path(self, title: str, filters: str, *, start_dir: str = "") -> str | None:
        """start_dir: the folder the dialog opens in ("": Qt's default, the working directory)."""
        path, _ = QFileDialog.getOpenFileName(self.parent, title, start_dir, filters)
        return path or None

    def save_path(self, title: str, filters: str, suggested: str = "") -> str | None:
        """suggested: a file name, or a full path (the dialog then opens in its folder)."""
        path, _ = QFileDialog.getSaveFileName(self.parent, title, suggested, filters)
        return path or None

    def directory(self, title: str, *, start_dir: str = "") -> str | None:
        return QFileDialog.getExistingDirectory(self.parent, title, start_dir) or None

    def text(self, title: str, label: str, default: str = "") -> str | None:
        text, ok = QInputDialog.getText(self.parent, title, label, text=default)
        return text if ok else None

    def item(self, title: str, label: str, items: list[str], current: str = "") -> str | None:
        """Pick from `items` or type; `current` is preset even when it is not one of them (typing on
        the track starts the text with the typed letter)."""
        dialog = QInputDialog(self.parent)
        dialog.setWindowTitle(title)
        dialog.setLabelText(label)
        dialog.setComboBoxItems(items)
        dialog.setComboBoxEditable(True)
        dialog.setTextValue(current)
        combo = dialog.findChild(QComboBox)
        if combo is not None and combo.lineEdit() is not None:
            # the preset text is the start of what is being typed (SH: S on the track, then H here),
            # so the cursor goes after it: selected, the next key would replace it
            edit = combo.lineEdit()
            QTimer.singleShot(0, lambda: (edit.deselect(), edit.setCursorPosition(len(edit.text()))))
        return dialog.textValue() if dialog.exec() else None
