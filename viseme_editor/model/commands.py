"""Undo commands: each holds the old and the new DocumentState; commands of one gesture merge.

A gesture (a drag, a slider held down) pushes one command per step with the same merge key; the
stack merges them into one undo step whose old state is the gesture's start. Fields of the state are
frozen data, so restoring the old state restores the document exactly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Hashable

from PySide6.QtGui import QUndoCommand

if TYPE_CHECKING:
    from viseme_editor.model.document import Document
    from viseme_editor.core.track import DocumentState

MERGE_ID = 4001


class StateCommand(QUndoCommand):
    def __init__(self, document: "Document", old: "DocumentState", new: "DocumentState", text: str,
                 merge_key: Hashable | None = None) -> None:
        super().__init__(text)
        self.document = document
        self.old = old
        self.new = new
        self.merge_key = merge_key

    def id(self) -> int:  # noqa: A003 - Qt's name
        return MERGE_ID if self.merge_key is not None else -1

    def mergeWith(self, other: QUndoCommand) -> bool:  # noqa: N802 - Qt's name
        if not isinstance(other, StateCommand) or other.merge_key is None or other.merge_key != self.merge_key:
            return False
        self.new = other.new
        if self.new == self.old:
            self.setObsolete(True)
        return True

    def redo(self) -> None:
        self.document._apply(self.new)

    def undo(self) -> None:
        self.document._apply(self.old)
