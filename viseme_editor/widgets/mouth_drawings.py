"""What the mouth preview draws: the parametric mouth, or an animator's folder of drawings named by
shape (viseme_editor.mouth.folder). The choice is a view preference kept in QSettings; the drawing
of each frame is chosen from the solved curves by the exporters' own rules (closures first), so the
preview shows what moho-dat, rhubarb-json and the PNG sequence write.

    drawings = MouthDrawings()
    drawings.choose("resources/mouths/preston_blair")   # ValueError naming the folder if it is not a set
    frames = drawings.frames(document, result)            # FolderFrames, or None for the parametric mouth
"""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import QObject, QSettings, Signal

from viseme_editor.core.bundled import resource_path

FOLDER_KEY = "view/mouth_folder"
BUNDLED_SETS = {"preston_blair": "Preston Blair", "rhubarb": "Rhubarb"}


def bundled_folder(name: str) -> str:
    """The path of a drawn set shipped in resources/mouths/ ("preston_blair", "rhubarb")."""
    return str(resource_path("mouths", name))


class MouthDrawings(QObject):
    """The chosen mouth folder (None: the parametric mouth); `changed` after every choice."""

    changed = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._folder: Any = None

    @property
    def folder(self) -> Any:
        """The chosen viseme_editor.mouth.folder.MouthFolder, or None."""
        return self._folder

    @property
    def path(self) -> str | None:
        return None if self._folder is None else str(self._folder.path)

    def choose(self, path: str | None) -> None:
        """Draw the folder at `path` (None: the parametric mouth). A folder that is not a mouth set
        raises ValueError naming it and what is missing; the previous choice stays then."""
        from viseme_editor.mouth.folder import MouthFolder

        folder = None if path is None else MouthFolder.load(path)
        self._folder = folder
        self.changed.emit()

    def frames(self, document: Any, result: Any) -> Any:
        """The drawing of every frame of `result` (a solve of `document`), or None without a folder."""
        if self._folder is None or result is None:
            return None
        from viseme_editor.io.export import ExportData
        from viseme_editor.io.export.shapes import frame_shapes
        from viseme_editor.mouth.folder import FolderFrames

        data = ExportData.from_document(document, result)
        return FolderFrames(self._folder, frame_shapes(data, self._folder.shape_set), data.fps)

    # ------------------------------------------------------------------ preferences

    def restore(self, settings: QSettings | None = None) -> str | None:
        """Choose the folder saved by `persist`; a message when it no longer loads (parametric then)."""
        path = (settings or QSettings()).value(FOLDER_KEY, "", type=str)
        if not path:
            return None
        try:
            self.choose(path)
        except ValueError as exc:
            return f"Mouth drawings not loaded, showing the parametric mouth: {exc}"
        return None

    def persist(self, settings: QSettings | None = None) -> None:
        (settings or QSettings()).setValue(FOLDER_KEY, self.path or "")
