"""Which keys of the track are selected: view state shared by the track and the inspector (not undoable)."""

from __future__ import annotations

from typing import Iterable

from PySide6.QtCore import QObject, Signal


class Selection(QObject):
    changed = Signal()

    def __init__(self, document, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._doc = document
        self._indices: tuple[int, ...] = ()
        document.track_changed.connect(self._clip)
        document.reset.connect(self.clear)

    @property
    def indices(self) -> tuple[int, ...]:
        return self._indices

    def set(self, indices: Iterable[int]) -> None:
        n = len(self._doc.track)
        new = tuple(sorted({i for i in indices if 0 <= i < n}))
        if new != self._indices:
            self._indices = new
            self.changed.emit()

    def toggle(self, index: int) -> None:
        s = set(self._indices)
        s ^= {index}
        self.set(s)

    def clear(self) -> None:
        self.set(())

    def _clip(self) -> None:
        self.set(self._indices)
