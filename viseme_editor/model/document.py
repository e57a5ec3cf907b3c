"""The document: the truth every view shows. No widgets here.

`Document` holds one frozen `DocumentState` (track, words, settings, viseme set) that only undo
commands replace, the audio (not undoable: loading audio makes a new document), the file path and
the QUndoStack. Views subscribe to its signals; edits go through its methods, which push commands.

Signals do not overlap: one change is announced once.
- `changed(parts)`: an edit, undo or redo replaced these parts of the state (a frozenset of
  "track", "words", "settings", "viseme_set", "label_set", "snap").
- `audio_changed`: the recording was swapped (Set Audio and its undo).
- `reset`: `load` replaced the whole document (state, audio, path, history): views re-read all of it.
  No `changed` or `audio_changed` comes with it.
- `duration_changed(float)`: the derived `duration` moved (after any of the three above).
- `gesture_finished`, `dirty_changed(bool)`, `path_changed(str)` (a save under a new path).

A gesture (a drag, a slider held down) is begun and ended here, and the document keeps its merge
key (`gesture_key`): the gesture's edits pass it and merge into one undo step; other edits made
meanwhile (a Delete, an undo) stay steps of their own.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from typing import Hashable, Iterable

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoStack

from viseme_editor.core.errors import InputError, article
from viseme_editor.core.audio import Audio
from viseme_editor.core import track as tr
from viseme_editor.model import word_edits
from viseme_editor.model.commands import StateCommand
from viseme_editor.core.track import DocumentState, SolveSettings, VisemeKey
from viseme_editor.visemes import VisemeSet, load_viseme_set, parse_viseme_set

_gesture_ids = itertools.count(1)
_DEFAULT_SET: VisemeSet | None = None


def default_viseme_set() -> VisemeSet:
    global _DEFAULT_SET
    if _DEFAULT_SET is None:
        _DEFAULT_SET = load_viseme_set()
    return _DEFAULT_SET


def new_gesture() -> int:
    """A fresh merge key for one gesture (drag, slider press)."""
    return next(_gesture_ids)


PARTS = frozenset({"track", "words", "settings", "viseme_set", "label_set", "snap"})


class Document(QObject):
    changed = Signal(object)  # frozenset of PARTS: what an edit, undo or redo replaced
    audio_changed = Signal()
    reset = Signal()  # a new document was loaded: everything changed, undo history cleared
    duration_changed = Signal(float)
    gesture_finished = Signal()  # a drag or slider gesture ended: time for a full solve
    dirty_changed = Signal(bool)
    path_changed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._state = DocumentState()
        self._audio: Audio | None = None
        self._audio_path: str | None = None
        self._path: str | None = None
        self._name = "Untitled"
        self._viseme_set = default_viseme_set()
        self._gesture: Hashable | None = None
        self._generation = 0
        self._duration = self.duration
        self.undo_stack = QUndoStack(self)
        self.undo_stack.cleanChanged.connect(self._clean_changed)

    def _clean_changed(self, clean: bool) -> None:
        self.dirty_changed.emit(not clean)

    # ------------------------------------------------------------------ read
    @property
    def state(self) -> DocumentState:
        return self._state

    @property
    def track(self) -> tr.Track:
        return self._state.track

    @property
    def words(self):
        return self._state.words

    @property
    def settings(self) -> SolveSettings:
        return self._state.settings

    @property
    def label_set(self) -> str:
        return self._state.label_set

    @property
    def viseme_set(self) -> VisemeSet:
        return self._viseme_set

    @property
    def audio(self) -> Audio | None:
        return self._audio

    @property
    def audio_path(self) -> str | None:
        return self._audio_path

    @property
    def path(self) -> str | None:
        return self._path

    @property
    def name(self) -> str:
        return self._name

    @property
    def dirty(self) -> bool:
        return not self.undo_stack.isClean()

    @property
    def gesture_active(self) -> bool:
        return self._gesture is not None

    @property
    def gesture_key(self) -> Hashable | None:
        """The merge key of the gesture under way (None when there is none)."""
        return self._gesture

    @property
    def generation(self) -> int:
        """How many times `load` replaced the document: state derived from an older one is stale."""
        return self._generation

    @property
    def duration(self) -> float:
        """End of the editable time range: the audio, else the last key, plus a little."""
        audio = self._audio.duration if self._audio is not None else 0.0
        last = self.track[-1].time + 0.3 if self.track else 1.0
        return max(audio, last)

    @property
    def audio_duration(self) -> float | None:
        return None if self._audio is None else float(self._audio.duration)

    # ------------------------------------------------------------------ whole-document changes (not undoable)
    def load(self, state: DocumentState, *, audio: Audio | None = None, audio_path: str | None = None,
             path: str | None = None, name: str | None = None, dirty: bool = False) -> None:
        """Replace everything (open a project, import, recover). Validates first: on InputError nothing changes."""
        vs = self._parse_set(state.viseme_set_json)
        _check_labels(state, vs)
        self._state = state
        self._viseme_set = vs
        self._audio = audio
        self._audio_path = audio_path
        self._path = path
        self._name = name or (path and _stem(path)) or (audio_path and _stem(audio_path)) or "Untitled"
        self._gesture = None
        self._generation += 1
        # the stack reports its own clean state (dirty_changed) when clearing changes it
        self.undo_stack.clear()
        if dirty:  # recovered documents are unsaved: an empty step makes the stack not clean
            self.undo_stack.push(StateCommand(self, state, state, "Recovered"))
        self.undo_stack.setClean() if not dirty else None
        self.reset.emit()
        self._check_duration()

    def mark_saved(self, path: str) -> None:
        self._path = path
        self._name = _stem(path)
        self.undo_stack.setClean()
        self.path_changed.emit(path)

    def replace_audio(self, audio: Audio | None, audio_path: str | None) -> None:
        """Swap the recording and its path, keeping the track (the Set Audio command's redo/undo)."""
        self._audio = audio
        self._audio_path = audio_path
        self.audio_changed.emit()
        self._check_duration()

    # ------------------------------------------------------------------ edits (undoable)
    def push(self, new: DocumentState, text: str, merge_key: Hashable | None = None) -> None:
        """merge_key: edits with the same key merge into one undo step."""
        # a gesture's edits merge into one step as they come (so undo, the dirty flag and autosave
        # see them at once); a drag that ends where it began is removed by the merge (obsolete)
        if new == self._state:
            return
        self.undo_stack.push(StateCommand(self, self._state, new, text, merge_key))

    def begin_gesture(self) -> int:
        """Start a gesture: its edits are one undo step until `end_gesture`. Returns its merge key."""
        self._gesture = new_gesture()
        return self._gesture

    def end_gesture(self) -> None:
        if self._gesture is not None:
            self._gesture = None
            self.gesture_finished.emit()

    def set_track(self, track: tr.Track, text: str, merge_key: Hashable | None = None) -> None:
        self.push(replace(self._state, track=tuple(track)), text, merge_key)

    def move_keys(self, indices: Iterable[int], base: tr.Track, dt: float, merge_key: Hashable | None = None,
                  snap: bool = False) -> None:
        """Keys `indices` of `base` (the track when the gesture began) shifted by dt, bounded by neighbours."""
        indices = list(indices)
        new = tr.moved_to(self.track, base, indices, dt, self.duration, self.settings.fps if snap else None)
        self.set_track(new, "Move viseme" if len(indices) == 1 else f"Move {len(indices)} visemes", merge_key)

    def nudge(self, indices: Iterable[int], frames: int, snap: bool = False) -> None:
        indices = list(indices)
        if indices:
            self.set_track(tr.nudged(self.track, indices, frames, self.settings.fps, self.duration, snap), "Nudge")

    def insert_key(self, time: float, label: str, snap: bool = False) -> int:
        self._check_label(label)
        time = tr.snapped(float(time), self.settings.fps) if snap else float(time)
        new, index = tr.inserted(self.track, VisemeKey(time=time, label=label))
        self.set_track(new, f"Insert {label}")
        return index

    def delete_keys(self, indices: Iterable[int]) -> None:
        indices = list(indices)
        if indices:
            self.set_track(tr.deleted(self.track, indices), "Delete" if len(indices) == 1 else f"Delete {len(indices)}")

    def relabel(self, indices: Iterable[int], label: str) -> None:
        """Raises InputError (nothing changes) when the viseme set cannot resolve `label`."""
        self._check_label(label)
        self.set_track(tr.replaced(self.track, indices, label=label), f"Relabel as {label}")

    def set_dominance(self, indices: Iterable[int], value: float, merge_key: Hashable | None = None) -> None:
        self.set_track(tr.replaced(self.track, indices, dominance=max(0.0, float(value))), "Dominance", merge_key)

    def set_override(self, indices: Iterable[int], parameter: str, value: float | None,
                     merge_key: Hashable | None = None) -> None:
        sel = set(indices)
        new = tuple(k.with_override(parameter, value) if i in sel else k for i, k in enumerate(self.track))
        self.set_track(new, f"Dominance of {parameter}", merge_key)

    def set_sigma_scale(self, indices: Iterable[int], value: float, merge_key: Hashable | None = None) -> None:
        self.set_track(tr.replaced(self.track, indices, sigma_scale=max(1e-3, float(value))), "Sigma scale", merge_key)

    def set_settings(self, merge_key: Hashable | None = None, text: str = "Settings", **changes) -> None:
        self.push(replace(self._state, settings=replace(self.settings, **changes)), text, merge_key)

    @property
    def snap_to_frames(self) -> bool:
        """Dragged, nudged and inserted visemes land on frames (saved with the project)."""
        return self._state.snap_to_frames

    def set_snap_to_frames(self, on: bool) -> None:
        self.push(replace(self._state, snap_to_frames=bool(on)), "Snap to frames" if on else "No snap to frames")

    def snap_all_keys(self) -> None:
        """Every key on its nearest frame: one undo step."""
        self.set_track(word_edits.snapped_to_frames(self.track, self.settings.fps), "Snap all keys to frames")

    def set_track_and_words(self, track: tr.Track, words, text: str, merge_key: Hashable | None = None) -> None:
        """A word edit: the words and the track in one step (its phonemes move with it)."""
        self.push(replace(self._state, track=tuple(track), words=tuple(words)), text, merge_key)

    def retype_word(self, index: int, text: str, phones, weights) -> None:
        """Word `index` retyped as `text` with these phones (labels checked first): one undo step."""
        for p in phones:
            self._check_label(p)
        track, words = word_edits.word_retyped(self.track, self.words, index, text, phones, weights)
        self.set_track_and_words(track, words, f"Retype {text}")

    def set_viseme_set_json(self, doc: dict | None, text: str = "Viseme set") -> None:
        """A custom set (its JSON object) or None for the bundled default; InputError when it is bad or
        cannot resolve a label of the track (nothing changes then)."""
        text_json = None if doc is None else json.dumps(doc, sort_keys=True)
        new = replace(self._state, viseme_set_json=text_json)
        _check_labels(new, self._parse_set(text_json))
        self.push(new, text)

    # ------------------------------------------------------------------ internals
    def _check_label(self, label: str) -> None:
        if not self._viseme_set.can_resolve(label, self.label_set):
            raise InputError("label", f"{label!r} is not {article(self.label_set)} {self.label_set} label of viseme set {self._viseme_set.name!r}")

    def _parse_set(self, text_json: str | None) -> VisemeSet:
        if text_json is None:
            return default_viseme_set()
        if self._state.viseme_set_json == text_json and self._viseme_set is not default_viseme_set():
            return self._viseme_set
        return parse_viseme_set(json.loads(text_json), source="project viseme set")

    def _apply(self, state: DocumentState) -> None:
        """Only undo commands call this."""
        old = self._state
        what = {name for name in ("track", "words", "settings", "viseme_set_json", "label_set", "snap_to_frames")
                if getattr(old, name) != getattr(state, name)}
        if "viseme_set_json" in what:
            self._viseme_set = self._parse_set(state.viseme_set_json)
        self._state = state
        if not what:
            return
        names = {"viseme_set_json": "viseme_set", "snap_to_frames": "snap"}
        self.changed.emit(frozenset(names.get(w, w) for w in what))
        if "track" in what:
            self._check_duration()

    def _check_duration(self) -> None:
        d = self.duration
        if d != self._duration:
            self._duration = d
            self.duration_changed.emit(d)


def _check_labels(state: DocumentState, vs: VisemeSet) -> None:
    for i, k in enumerate(state.track):
        if not vs.can_resolve(k.label, state.label_set):
            raise InputError("track", f"viseme {i} (label {k.label!r} at {k.time:.3f} s) is not "
                                      f"{article(state.label_set)} {state.label_set} label of viseme set {vs.name!r}")


def _stem(path: str) -> str:
    import os

    return os.path.splitext(os.path.basename(path))[0]
