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
        self._track = document.track  # the track the indices point into
        document.track_changed.connect(self._follow)
        document.reset.connect(self.clear)

    @property
    def indices(self) -> tuple[int, ...]:
        return self._indices

    def set(self, indices: Iterable[int]) -> None:
        self._track = self._doc.track
        n = len(self._track)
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

    def _follow(self) -> None:
        """Keep the selected keys selected when the track changes (indices shift on insert, delete,
        undo): a key the edit left alone is the same object in the new track, so it is found by
        identity; a key replaced in place (moved, relabelled: same length) keeps its index; a
        deleted key leaves the selection. (Indices alone pointed at a neighbour after a delete,
        and the next Delete removed a key nobody picked.)"""
        old, new = self._track, self._doc.track
        if old is new or not self._indices:
            self.set(self._indices)
            return
        where = {id(k): i for i, k in enumerate(new)}
        before = {id(k) for k in old}
        kept: set[int] = set()
        for i in self._indices:
            j = where.get(id(old[i])) if i < len(old) else None
            # replaced in place: same length, and the key now at i is a new one (not a kept key that
            # shifted there: a re-align that drops one key and adds another keeps the length)
            if j is None and len(old) == len(new) and id(new[i]) not in before:
                j = i
            if j is not None:
                kept.add(j)
        self.set(kept)
