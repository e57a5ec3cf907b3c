"""Which keys of the track are selected: view state shared by the track and the inspector (not undoable).

`changed` announces a new choice (a click, a band, Select All). When an edit moves the selected keys
to other indices (an insert before them, a delete, an undo) the selection follows them without a
signal of its own: the document's `changed` already tells every view, and `indices` is the followed
one whichever view asks first.
"""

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
        self._generation = document.generation  # the document they belong to
        document.changed.connect(self._catch_up)
        document.reset.connect(self._catch_up)

    @property
    def indices(self) -> tuple[int, ...]:
        self._catch_up()
        return self._indices

    def set(self, indices: Iterable[int]) -> None:
        self._catch_up()
        n = len(self._track)
        new = tuple(sorted({i for i in indices if 0 <= i < n}))
        if new != self._indices:
            self._indices = new
            self.changed.emit()

    def toggle(self, index: int) -> None:
        s = set(self.indices)
        s ^= {index}
        self.set(s)

    def clear(self) -> None:
        self.set(())

    def _catch_up(self, *_) -> None:
        """Follow the document to its current track: nothing selected in a newly loaded document."""
        doc = self._doc
        if self._generation != doc.generation:
            self._generation, self._track, self._indices = doc.generation, doc.track, ()
        elif self._track is not doc.track:
            self._indices = _followed(self._indices, self._track, doc.track)
            self._track = doc.track


def _followed(indices: tuple[int, ...], old, new) -> tuple[int, ...]:
    """The selected keys' indices in `new` (indices shift on insert, delete, undo): a key the edit
    left alone is the same object in the new track, so it is found by identity; a key replaced in
    place (moved, relabelled: same length) keeps its index; a deleted key leaves the selection.
    (Indices alone pointed at a neighbour after a delete, and the next Delete removed a key nobody
    picked.)"""
    if not indices:
        return ()
    where = {id(k): i for i, k in enumerate(new)}
    before = {id(k) for k in old}
    kept: set[int] = set()
    for i in indices:
        j = where.get(id(old[i])) if i < len(old) else None
        # replaced in place: same length, and the key now at i is a new one (not a kept key that
        # shifted there: a re-align that drops one key and adds another keeps the length)
        if j is None and len(old) == len(new) and i < len(new) and id(new[i]) not in before:
            j = i
        if j is not None:
            kept.add(j)
    return tuple(sorted(kept))
