"""The one place that turns what the user does to the viseme track into document edits and
selection changes. The track item only says what happened (clicked key i, dragged by dt, insert at
t, band over a range: its signals, after pyqtgraph's InfiniteLine); the menu's nudge and insert come
here too, so snap to frames (the view state's) is applied in one place.

A drag is one gesture of the document (one undo step, window solves while it moves, a full solve at
its end): the document keeps the gesture's merge key, the controller what the drag moves (the
selected keys and the track as it was at the press).
"""

from __future__ import annotations

from PySide6.QtCore import QObject, Qt

from viseme_editor.core import track as tr
from viseme_editor.model import word_edits

_TOGGLE = Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier


class TrackController(QObject):
    def __init__(self, document, selection, playhead, view_state, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._doc, self._sel, self._playhead, self._view = document, selection, playhead, view_state
        self._drag: tuple[tuple[int, ...], tr.Track] | None = None  # (keys moved, track at the press)
        self._anchor: int | None = None  # the key a Shift+click extends the range from
        self.ask_label = None  # () -> label or None: what an insert from the track asks (the window's)
        document.reset.connect(self._drop_drag)

    def attach(self, item) -> None:
        """Follow the intent signals of a VisemeTrackItem."""
        item.key_clicked.connect(self.click_key)
        item.empty_clicked.connect(self.click_empty)
        item.insert_requested.connect(self.insert_and_select)
        item.drag_started.connect(self.start_drag)
        item.dragged.connect(self.drag_by)
        item.drag_finished.connect(self.finish_drag)
        item.band_selected.connect(self.select_range)

    @property
    def dragging(self) -> bool:
        return self._drag is not None

    # ------------------------------------------------------------------ clicks
    def click_key(self, index: int, modifiers) -> None:
        """Ctrl toggles the key; Shift selects the range from the last clicked key to it; a plain
        click selects it alone."""
        anchor = self._anchor if self._anchor is not None and self._anchor < len(self._doc.track) else None
        if modifiers & Qt.KeyboardModifier.ShiftModifier and anchor is not None:
            lo, hi = sorted((anchor, index))
            self._sel.set(range(lo, hi + 1))
            return  # the anchor stays: the next Shift+click reshapes the range from it
        if modifiers & Qt.KeyboardModifier.ControlModifier:
            self._sel.toggle(index)
        else:
            self._sel.set([index])
        self._anchor = index

    def click_empty(self, time: float, modifiers) -> None:
        """The playhead goes there; a plain click also clears the selection."""
        if not modifiers & _TOGGLE:
            self._sel.clear()
        self._playhead.set_time(time)

    def insert_and_select(self, time: float, label: str | None = None) -> int | None:
        """A viseme at `time` (on a frame with snap), selected alone; its label `label`, else the
        one `ask_label()` gives (None: cancelled, nothing inserted), else the set's default.
        Raises InputError (nothing changes) when the set cannot resolve the label."""
        if label is None:
            label = self.ask_label() if self.ask_label is not None else default_label(self._doc)
            if not label:
                return None
        index = self._doc.insert_key(time, label, snap=self._view.snap_to_frames)
        self._sel.set([index])
        self._anchor = index
        return index

    def nudge(self, frames: int) -> None:
        """The selected keys `frames` frames later (earlier when negative)."""
        self._doc.nudge(self._sel.indices, frames, snap=self._view.snap_to_frames)

    def select_range(self, start: float, end: float) -> None:
        lo, hi = sorted((start, end))
        self._sel.set(i for i, k in enumerate(self._doc.track) if lo <= k.time <= hi)

    # ------------------------------------------------------------------ drag
    def start_drag(self, index: int) -> None:
        """Press on key `index`: it joins the drag (alone, unless it is selected already)."""
        if index not in self._sel.indices:
            self._sel.set([index])
        self._drag = (self._sel.indices, self._doc.track)
        self._doc.begin_gesture()

    def drag_by(self, dt: float) -> None:
        """The dragged keys `dt` seconds from where they were at the press, bounded by their neighbours."""
        if self._drag is None:
            return  # the document was replaced mid-drag: the rest of it edits nothing
        indices, base = self._drag
        self._doc.move_keys(indices, base, dt, merge_key=self._doc.gesture_key, snap=self._view.snap_to_frames)

    def finish_drag(self) -> None:
        if self._drag is not None:
            self._drag = None
            self._doc.end_gesture()

    def _drop_drag(self) -> None:
        # a new document mid-drag (an open, a recovery): the drag's base track belongs to the old one
        self._drag = None


class WordController(QObject):
    """A drag on the word row: the word moves with its phonemes, or one edge moves and its
    phonemes rescale inside it; one gesture (one undo step), snapped to frames with snap on."""

    def __init__(self, document, view_state, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._doc, self._view = document, view_state
        self._drag: tuple[int, str, tr.Track, tuple] | None = None  # (word, part, track, words at the press)
        document.reset.connect(self._drop)

    def attach(self, item) -> None:
        item.drag_started.connect(self.start)
        item.dragged.connect(self.drag_by)
        item.drag_finished.connect(self.finish)

    def start(self, index: int, part: str) -> None:
        self._drag = (index, part, self._doc.track, self._doc.words)
        self._doc.begin_gesture()

    def drag_by(self, dt: float) -> None:
        if self._drag is None:
            return
        index, part, track, words = self._drag
        doc = self._doc
        fps = doc.settings.fps if self._view.snap_to_frames else None
        if part == "body":
            new_track, new_words = word_edits.word_moved(track, words, index, dt, doc.duration, fps)
            text = f"Move word {words[index].text}"
        else:
            edge = words[index].start if part == "start" else words[index].end
            new_track, new_words = word_edits.word_resized(track, words, index, part, edge + dt, doc.duration, fps)
            text = f"Stretch word {words[index].text}"
        doc.set_track_and_words(new_track, new_words, text, merge_key=doc.gesture_key)

    def finish(self) -> None:
        if self._drag is not None:
            self._drag = None
            self._doc.end_gesture()

    def _drop(self) -> None:
        self._drag = None


def default_label(doc) -> str:
    """The label an inserted viseme gets: an open vowel of the set, else its first label."""
    labels = doc.viseme_set.labels(doc.label_set)
    for candidate in ("AA", "A", "AI", "aa"):
        if candidate in labels:
            return candidate
    return labels[0]
