"""The real prompter: message boxes and file dialogs. Tests pass a recording stand-in instead."""

from __future__ import annotations

from PySide6.QtCore import QTimer
from PySide6.QtWidgets import (QAbstractItemView, QComboBox, QDialog, QDialogButtonBox, QFileDialog, QInputDialog,
                               QLabel, QListWidget, QMessageBox, QTreeWidget, QTreeWidgetItem, QVBoxLayout, QWidget)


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

    def choose_recovery(self, title: str, entries: list) -> tuple[int | None, bool]:
        """Which recovery file to recover or discard (see RecoveryDialog); (None, False): later."""
        dialog = RecoveryDialog(title, entries, self.parent)
        dialog.exec()
        return dialog.answer

    def choose_voice(self, title: str, voices: list[str], current: int = 0) -> int | None:
        """Which speaker or voice of a file to open (see VoiceDialog); None: cancelled."""
        dialog = VoiceDialog(title, voices, current, self.parent)
        return dialog.choice if dialog.exec() else None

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


class RecoveryDialog(QDialog):
    """The recovery files left by editors that did not close cleanly: project, time, size, one a
    row. Recover or Discard act on the selected row; Later keeps them all for the next start.
    `answer`: (row, False) recover, (row, True) discard it, (None, False) later."""

    def __init__(self, title: str, entries: list, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle(title)
        self.answer: tuple[int | None, bool] = (None, False)
        text = ("The editor did not close cleanly. Recover the unsaved work of one of these? "
                "Files you keep are offered again at the next start." if len(entries) > 1 else
                "The editor did not close cleanly. Recover this unsaved work? Later keeps it for the next start.")
        label = QLabel(text)
        label.setWordWrap(True)
        self.table = QTreeWidget()
        self.table.setHeaderLabels(["Project", "Saved", "Size"])
        self.table.setRootIsDecorated(False)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        for entry in entries:
            item = QTreeWidgetItem([entry.project, entry.time_text, entry.size_text])
            item.setToolTip(0, entry.path)
            self.table.addTopLevelItem(item)
        for column in range(3):  # every time and size whole; a long project path widens the dialog
            self.table.resizeColumnToContents(column)
        self.table.setCurrentItem(self.table.topLevelItem(0))
        self.table.itemDoubleClicked.connect(lambda *_: self._choose(False))
        buttons = QDialogButtonBox()
        self.recover_button = buttons.addButton("&Recover", QDialogButtonBox.ButtonRole.AcceptRole)
        self.discard_button = buttons.addButton("&Discard", QDialogButtonBox.ButtonRole.DestructiveRole)
        self.later_button = buttons.addButton("&Later", QDialogButtonBox.ButtonRole.RejectRole)
        self.recover_button.setDefault(True)
        self.recover_button.clicked.connect(lambda: self._choose(False))
        self.discard_button.clicked.connect(lambda: self._choose(True))
        self.later_button.clicked.connect(self.reject)
        layout = QVBoxLayout(self)
        for widget in (label, self.table, buttons):
            layout.addWidget(widget)
        width = sum(self.table.columnWidth(c) for c in range(3)) + 60
        self.resize(min(max(640, width), 1100), 120 + 28 * min(len(entries), 8))

    def _choose(self, discard: bool) -> None:
        row = self.table.indexOfTopLevelItem(self.table.currentItem()) if self.table.currentItem() else -1
        if row < 0:
            return
        self.answer = (row, discard)
        self.accept()


class VoiceDialog(QDialog):
    """The speakers (MFA tier pairs) or voices (Papagayo) of a file, one a row; Open (or a double
    click) opens the selected one. `choice`: its row, or None until one is chosen."""

    def __init__(self, title: str, voices: list[str], current: int = 0, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle(title)
        self.choice: int | None = None
        label = QLabel(f"The file holds {len(voices)} speakers or voices. Which one should the track show?")
        label.setWordWrap(True)
        self.list = QListWidget()
        self.list.addItems(voices)
        self.list.setCurrentRow(max(0, min(current, len(voices) - 1)))
        self.list.itemDoubleClicked.connect(lambda *_: self._open())
        buttons = QDialogButtonBox()
        self.open_button = buttons.addButton("&Open", QDialogButtonBox.ButtonRole.AcceptRole)
        self.cancel_button = buttons.addButton(QDialogButtonBox.StandardButton.Cancel)
        self.open_button.setDefault(True)
        self.open_button.clicked.connect(self._open)
        self.cancel_button.clicked.connect(self.reject)
        layout = QVBoxLayout(self)
        for widget in (label, self.list, buttons):
            layout.addWidget(widget)

    def _open(self) -> None:
        if self.list.currentRow() < 0:
            return
        self.choice = self.list.currentRow()
        self.accept()
