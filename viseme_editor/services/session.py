"""Opening, saving, importing and recovering documents: the logic behind the File menu.

No widgets: every question or message goes through the injected `prompter` (widgets/dialogs.py has
the QMessageBox / QFileDialog one; tests pass a recording one). Every bad file ends in
`prompter.error(title, "<file>: <problem>")` and leaves the current document untouched: files are
read and validated completely before `Document.load` replaces anything.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
from dataclasses import dataclass, replace
from importlib import resources

from PySide6.QtCore import QObject, QSettings, Signal
from PySide6.QtGui import QUndoCommand

from viseme_editor.core.errors import InputError, article
from viseme_editor.io import project as project_io
from viseme_editor.core.audio import Audio
from viseme_editor.io.audio import is_audio_file, load_audio
from viseme_editor.pipeline import document as loader
from viseme_editor.core import track as tr
from viseme_editor.core.alignment import Alignment
from viseme_editor.core.track import DocumentState, VisemeKey

PROJECT_FILTER = "Viseme editor projects (*.vproj *.json)"
OPEN_FILTER = ("Projects, audio and alignments (*.vproj *.json *.wav *.flac *.ogg *.opus *.mp3 *.aif *.aiff "
               "*.TextGrid *.lab *.mlf *.tsv *.xml *.pgo *.pg2 *.csv *.txt);;All files (*)")
AUDIO_FILTER = "Audio (*.wav *.flac *.ogg *.opus *.mp3 *.aif *.aiff);;All files (*)"
MAX_RECENT = 10
RECENT_KEY = "recent_files"
LAST_DIR_KEY = "last_dir"


def demo_dir() -> str:
    """resources/demo (shipped in the wheel as viseme_editor.resources)."""
    try:
        base = resources.files("viseme_editor.resources") / "demo"
        if base.is_dir():
            return str(base)
    except (ModuleNotFoundError, TypeError):
        pass
    return os.path.join(os.path.dirname(__file__), "..", "..", "resources", "demo")


def _is_project(path: str) -> bool:
    if path.lower().endswith(project_io.SUFFIX):
        return True
    if path.lower().endswith(".json"):
        try:
            with open(path, "rb") as f:
                head = f.read(4096)
            return b"viseme-editor-project" in head
        except OSError:
            return False
    return False


def _is_audio(path: str) -> bool:
    """The command line's test too (io.audio.is_audio_file)."""
    return is_audio_file(path)


class Session(QObject):
    recent_changed = Signal()
    alignment_started = Signal()
    alignment_finished = Signal(bool)  # applied?
    _aligned = Signal(object, object)  # (alignment | None, error | None), from the aligner thread

    def __init__(self, document, prompter, autosaver=None, selection=None, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.document = document
        self.prompter = prompter
        self.autosaver = autosaver
        self.selection = selection
        self._align_thread: threading.Thread | None = None
        self._align_spans: tuple[Span, ...] = ()
        self._superseded: str | None = None  # a recovered file this editor's own has not replaced yet
        if autosaver is not None:
            autosaver.saved.connect(self._drop_superseded)
        self._aligned.connect(self._on_aligned)

    # ------------------------------------------------------------------ errors
    def _fail(self, title: str, error: Exception, path: str | None = None) -> bool:
        text = str(error)
        if path and os.path.basename(path) not in text:
            text = f"{path}: {text}"
        self.prompter.error(title, text)
        return False

    # ------------------------------------------------------------------ open
    def open_path(self, path: str) -> bool:
        """Open whatever `path` is: a project, a recording or an alignment file."""
        path = os.fspath(path)
        if not os.path.exists(path):
            return self._fail("Cannot open file", InputError(path, "file not found"), path)
        if _is_project(path):
            return self.open_project(path)
        if _is_audio(path):
            return self.open_audio(path)
        return self.open_alignment(path)

    def open_project(self, path: str) -> bool:
        try:
            data = project_io.load_project(path)
            audio, warn = _linked_audio(data.audio_path)
            # the stored path is kept even when the file is missing: a save must not drop the link
            self.document.load(data.state, audio=audio, audio_path=data.audio_path, path=os.path.abspath(path))
        except InputError as e:
            return self._fail("Cannot open project", e, path)
        if warn:
            self.prompter.error("Audio missing", warn)
        self._say_ignored_overrides(path)
        self.add_recent(path)
        return True

    def open_audio(self, path: str, transcript: str | None = None, ask: bool = True) -> bool:
        """A recording: a new document with it; offers a transcript for automatic alignment."""
        try:
            audio = loader.load_recording(path)
        except InputError as e:
            return self._fail("Cannot open audio", e, path)
        text = transcript
        if text is None and ask:
            text = self.prompter.text("Automatic alignment",
                                      f"Transcript of {os.path.basename(path)} (leave empty for an empty track):", "")
        state = DocumentState(transcript=(text or "").strip())
        self.document.load(state, audio=audio, audio_path=os.path.abspath(path))
        self.add_recent(path)
        if text and text.strip():
            self.auto_align(text.strip())
        return True

    def open_alignment(self, path: str, audio_path: str | None = None, ask_audio: bool = True) -> bool:
        """An alignment file; its audio is the one the file names (a Papagayo project's), else looked
        for beside it (same name), else asked for (optional). A file with several speakers or voices
        asks which one to open (`prompter.choose_voice`); cancelling opens nothing."""
        try:
            alignment = loader.read_alignment_file(path)
            if len(alignment.speakers) > 1:
                index = self.prompter.choose_voice(f"Open {os.path.basename(path)}", list(alignment.speakers),
                                                   alignment.speakers.index(alignment.speaker))
                if index is None:
                    return False
                if alignment.speakers[index] != alignment.speaker:
                    alignment = loader.read_alignment_file(path, speaker=index + 1)
        except InputError as e:
            return self._fail("Cannot open alignment", e, path)
        named = None
        if audio_path is None and alignment.audio_path:
            try:  # the recording the project names; one that does not load is looked for as usual
                named = loader.load_recording(alignment.audio_path)
                audio_path = alignment.audio_path
            except InputError:
                named = None
        if audio_path is None:
            stem = os.path.splitext(path)[0]
            for suffix in (".wav", ".flac", ".ogg", ".mp3"):
                if os.path.exists(stem + suffix):
                    audio_path = stem + suffix
                    break
        if audio_path is None and ask_audio:
            audio_path = self.prompter.open_path(f"Audio for {os.path.basename(path)} (optional)", AUDIO_FILTER,
                                                 start_dir=self.start_dir(path))
        audio = named
        if audio_path and audio is None:
            try:
                audio = loader.load_recording(audio_path)
            except InputError as e:
                return self._fail("Cannot open audio", e, audio_path)
        try:
            state = self.state_from_alignment(alignment, audio_duration=None if audio is None else audio.duration)
            self.document.load(state, audio=audio, audio_path=os.path.abspath(audio_path) if audio else None,
                               name=os.path.splitext(os.path.basename(path))[0])
        except InputError as e:
            return self._fail("Cannot open alignment", e, path)
        if alignment.notes:
            self.prompter.info("Imported", "\n".join(alignment.notes))
        self.add_recent(path)
        return True

    def state_from_alignment(self, alignment: Alignment, base: DocumentState | None = None,
                             audio_duration: float | None = None) -> DocumentState:
        """The document of `alignment`, as `viseme-solve` makes it (pipeline.document). With `base`
        (a re-alignment of the open document) its settings, viseme set and recording are kept."""
        if base is not None and audio_duration is None:
            audio_duration = self.document.audio_duration
        return loader.state_from_alignment(alignment, audio_duration=audio_duration, base=base,
                                           viseme_set=self.document.viseme_set if base is not None else None)

    def open_demo(self) -> bool:
        d = demo_dir()
        try:
            loaded = loader.load_document(os.path.join(d, "demo_alignment.csv"), audio=os.path.join(d, "demo.wav"))
            with open(os.path.join(d, "demo.txt"), encoding="utf-8") as f:
                state = replace(loaded.state, transcript=f.read().strip())
            self.document.load(state, audio=loaded.audio, audio_path=os.path.abspath(os.path.join(d, "demo.wav")),
                               name="demo")
        except (InputError, OSError) as e:
            return self._fail("Cannot open the demo", e)
        return True

    # ------------------------------------------------------------------ relink audio
    def set_audio(self, path: str | None = None) -> bool:
        """Attach or relink the recording of the current document, keeping its track: one undo step."""
        doc = self.document
        if path is None:
            path = self.prompter.open_path("Set audio", AUDIO_FILTER,
                                           start_dir=self.start_dir(doc.audio_path, doc.path))
            if not path:
                return False
        try:
            audio = load_audio(path)
        except InputError as e:
            return self._fail("Cannot set audio", e, path)
        doc.undo_stack.push(_AudioCommand(doc, audio, os.path.abspath(path)))
        self._remember_dir(path)
        return True

    # ------------------------------------------------------------------ automatic alignment
    def auto_align(self, text: str | None = None, *, replace_all: bool | None = None) -> bool:
        """Time the transcript on the audio in a background thread; applied as one undo step.

        With a selection, only the stretch between each run of selected keys' unselected neighbours
        is replaced (see merge_realigned); a track that already has keys is replaced only after
        asking (manual edits are never silently discarded)."""
        doc = self.document
        if doc.audio is None:
            self.prompter.error("Automatic alignment", "Open a recording first: automatic alignment needs audio.")
            return False
        if self._align_thread is not None and self._align_thread.is_alive():
            return False
        if text is None:
            text = self.prompter.text("Automatic alignment", "Transcript:", doc.state.transcript)
            if not text:
                return False
        if doc.track and replace_all is None and not (self.selection and self.selection.indices):
            if not self.prompter.ask_yes_no("Automatic alignment",
                                            "Replace the whole track (your manual edits) with the automatic alignment? "
                                            "It can be undone."):
                return False
        self._align_spans = ()
        if self.selection is not None and self.selection.indices and doc.track:
            self._align_spans = selection_spans(doc.track, self.selection.indices)
        audio = doc.audio

        def work() -> None:
            try:
                from viseme_editor.phonetics import force_align

                self._aligned.emit(force_align(audio, text), None)
            except Exception as e:  # noqa: BLE001 - reported to the user
                self._aligned.emit(None, e)

        self._align_text = text
        self._align_thread = threading.Thread(target=work, name="viseme-aligner", daemon=True)
        self.alignment_started.emit()
        self._align_thread.start()
        return True

    def _on_aligned(self, alignment, error) -> None:
        if self._align_thread is not None:
            self._align_thread.join(1.0)
        if error is not None or alignment is None:
            return self._align_failed(error or RuntimeError("no result"))
        doc = self.document
        new = self.state_from_alignment(alignment, doc.state)
        track, words = new.track, new.words
        if self._align_spans:
            if doc.label_set != alignment.label_set:
                return self._align_failed(InputError("selection", f"the track uses {doc.label_set} labels: clear the "
                                                           "selection to align the whole track"))
            merged = merge_realigned(doc.track, doc.words, track, words, self._align_spans)
            if merged is None:
                self.prompter.info("Automatic alignment", "The alignment put no viseme between the selection's "
                                                          "neighbours: the track is unchanged.")
                self.alignment_finished.emit(False)
                return
            track, words = merged
        try:
            self._check_labels(track, alignment.label_set)
        except InputError as e:
            return self._align_failed(e)
        doc.push(replace(doc.state, track=track, words=words, label_set=alignment.label_set,
                         transcript=self._align_text), "Automatic alignment")
        if alignment.notes:
            self.prompter.info("Automatic alignment", "\n".join(alignment.notes))
        self.alignment_finished.emit(True)

    def _align_failed(self, error: Exception) -> None:
        self._fail("Automatic alignment failed", error)
        self.alignment_finished.emit(False)

    def _check_labels(self, track: tr.Track, label_set: str) -> None:
        vs = self.document.viseme_set
        for k in track:
            if not vs.can_resolve(k.label, label_set):
                raise InputError("alignment", f"{k.label!r} at {k.time:.3f} s is not {article(label_set)} {label_set} label "
                                              f"of viseme set {vs.name!r}")

    def wait_alignment(self, timeout: float = 30.0) -> None:
        """For tests and shutdown only."""
        if self._align_thread is not None:
            self._align_thread.join(timeout)

    # ------------------------------------------------------------------ save / close
    def save(self) -> bool:
        if self.document.path is None or self.document.path.endswith(project_io.SUFFIX) is False:
            return self.save_as()
        return self._save_to(self.document.path)

    def save_as(self, path: str | None = None) -> bool:
        if path is None:
            path = self.prompter.save_path("Save project", PROJECT_FILTER, self.suggested_project_path())
            if not path:
                return False
        if not os.path.splitext(path)[1]:
            path += project_io.SUFFIX
        return self._save_to(path)

    def suggested_project_path(self) -> str:
        """Save As starts as the project itself, else beside the audio, else in the last used folder."""
        doc = self.document
        name = doc.name + project_io.SUFFIX
        if doc.path:
            return os.path.splitext(doc.path)[0] + project_io.SUFFIX
        folder = self.start_dir(doc.audio_path)
        return os.path.join(folder, name) if folder else name

    def _save_to(self, path: str) -> bool:
        try:
            project_io.save_project(path, self.document.state, self.document.audio_path)
        except InputError as e:  # names the file already
            self.prompter.error("Cannot save", str(e))
            return False
        except (OSError, ValueError) as e:
            self.prompter.error("Cannot save", f"{path}: {e}")
            return False
        self.document.mark_saved(os.path.abspath(path))
        if self.autosaver is not None:
            self.autosaver.discard()
        self._drop_superseded()
        self.add_recent(path)
        return True

    def confirm_close(self) -> bool:
        """True when the document may be closed (saved, discarded, or clean)."""
        if not self.document.dirty:
            return True
        answer = self.prompter.ask_save_discard_cancel(
            "Unsaved changes", f"Save the changes to {self.document.name} before closing?")
        if answer == "save":
            return self.save()
        return answer == "discard"

    def open_with_prompt(self, path: str) -> bool:
        return self.confirm_close() and self.open_path(path)

    # ------------------------------------------------------------------ recovery
    def recover(self, directory: str) -> bool:
        """Offer every recovery file left by an editor that did not exit cleanly.

        `prompter.choose_recovery(title, entries)` answers (index, discard): (i, False) recovers
        entry i, (i, True) discards it and asks again about the rest, (None, True) discards them
        all, (None, False) is "later": the files stay and are offered at the next start. Files not
        recovered or discarded stay too. A damaged file is renamed aside (RecoveryEntry.DAMAGED) and
        named in a message: it is kept but never offered again, and never hides the others."""
        entries, damaged = self._recovery_entries(directory)
        if damaged:
            self.prompter.error("Cannot recover", "\n\n".join(damaged))
        while entries:
            index, discard = self.prompter.choose_recovery("Recover unsaved work", list(entries)) or (None, False)
            if index is None or not 0 <= index < len(entries):
                if discard:
                    for entry in entries:
                        _remove(entry.path)
                return False
            chosen = entries.pop(index)
            if not discard:
                return self._recover_entry(chosen)
            _remove(chosen.path)
        return False

    def _recovery_entries(self, directory: str) -> tuple[list[RecoveryEntry], list[str]]:
        """The readable recovery files of `directory` (newest first) and a message per damaged one."""
        from viseme_editor.services.autosave import find_recovery_files

        own = None if self.autosaver is None else self.autosaver.path
        entries, damaged = [], []
        for path in find_recovery_files(directory):
            if path == own or not os.path.exists(path):  # gone meanwhile: another editor took it
                continue
            try:
                entries.append(RecoveryEntry.read(path))
            except InputError as e:
                damaged.append(_set_aside(path, e))
        return entries, damaged

    def _recover_entry(self, entry: RecoveryEntry) -> bool:
        data = entry.data
        audio, _ = _linked_audio(data.audio_path)
        try:
            self.document.load(data.state, audio=audio, audio_path=data.audio_path,
                               path=data.recovery_of, dirty=True,
                               name=None if data.recovery_of else "Recovered")
        except InputError as e:
            self.prompter.error("Cannot recover", _set_aside(entry.path, e))
            return False
        self._say_ignored_overrides(entry.project)
        # the work now lives in this editor's own recovery file; the old one goes only once that is
        # written (autosaver.saved) or the project saved: until then it is what a crash would leave
        self._superseded = entry.path
        if self.autosaver is None or self.autosaver.save_now():
            self._drop_superseded()
        return True

    def _drop_superseded(self, *_) -> None:
        if self._superseded is not None:
            _remove(self._superseded)
            self._superseded = None

    def _say_ignored_overrides(self, source: str) -> None:
        lines = ignored_overrides(self.document.state, self.document.viseme_set)
        if lines:
            self.prompter.info("Overrides ignored",
                               f"{source}: the viseme set {self.document.viseme_set.name!r} has no parameter for "
                               "these overrides; they are kept in the project but not used:\n" + "\n".join(lines))

    # ------------------------------------------------------------------ recent files (QSettings)
    def recent_files(self) -> list[str]:
        value = QSettings().value(RECENT_KEY, [])
        if isinstance(value, str):
            value = [value]
        return [v for v in (value or []) if isinstance(v, str)]

    def add_recent(self, path: str) -> None:
        path = os.path.abspath(path)
        self._remember_dir(path)
        files = [path] + [f for f in self.recent_files() if f != path]
        QSettings().setValue(RECENT_KEY, files[:MAX_RECENT])
        self.recent_changed.emit()

    def clear_recent(self) -> None:
        QSettings().remove(RECENT_KEY)
        self.recent_changed.emit()

    # ------------------------------------------------------------------ where file dialogs start
    def start_dir(self, *hints: str | None) -> str:
        """The folder a file dialog starts in: the first existing folder of `hints` (the file being
        completed), of the document's project, the last used folder, then the document's audio
        (after the last folder: the startup demo's audio lives inside the package). "" if none."""
        doc = self.document
        for candidate in (*hints, doc.path):
            folder = None if _is_bundled(candidate) else _folder_of(candidate)
            if folder:
                return folder
        last = QSettings().value(LAST_DIR_KEY, "")
        if isinstance(last, str) and last and os.path.isdir(last):
            return last
        return (None if _is_bundled(doc.audio_path) else _folder_of(doc.audio_path)) or ""

    def _remember_dir(self, path: str) -> None:
        QSettings().setValue(LAST_DIR_KEY, os.path.dirname(os.path.abspath(path)))


@dataclass(frozen=True)
class RecoveryEntry:
    """One recovery file as the recovery question shows it: which project, when, how large."""

    DAMAGED = ".damaged"  # appended to a recovery file that cannot be read: kept, never offered again

    path: str
    data: project_io.ProjectData
    saved_at: float  # seconds since the epoch (the file's time when it does not say)
    size: int  # bytes

    @classmethod
    def read(cls, path: str) -> "RecoveryEntry":
        """Raises InputError naming the file when it cannot be read as a project."""
        data = project_io.load_project(path)
        try:
            stat = os.stat(path)
        except OSError as e:
            raise InputError(path, f"cannot be read ({e.strerror or e})") from None
        return cls(path, data, data.saved_at if data.saved_at is not None else stat.st_mtime, stat.st_size)

    @property
    def project(self) -> str:
        """The project it is an unsaved version of, else what it was made from."""
        if self.data.recovery_of:
            return self.data.recovery_of
        if self.data.audio_path:
            return f"unsaved document of {os.path.basename(self.data.audio_path)}"
        return "unsaved document"

    @property
    def time_text(self) -> str:
        return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(self.saved_at))

    @property
    def size_text(self) -> str:
        return f"{self.size} bytes" if self.size < 1024 else f"{self.size / 1024:.1f} KB"

    def describe(self) -> str:
        return f"{self.project} (saved {self.time_text}, {self.size_text})"


def ignored_overrides(state: DocumentState, viseme_set) -> list[str]:
    """One line per key override of a parameter `viseme_set` lacks (the problem builder skips them)."""
    names = set(viseme_set.parameter_names)
    return [f"key {i + 1} ({k.label!r} at {k.time:.3f} s): {p!r}"
            for i, k in enumerate(state.track) for p, _ in k.overrides if p not in names]


def _set_aside(path: str, error: InputError) -> str:
    """Rename a damaged recovery file so it is not offered again (nor in the way of the others);
    the message naming it and where it is kept."""
    text = str(error)
    if os.path.basename(path) not in text:
        text = f"{path}: {text}"
    target = path + RecoveryEntry.DAMAGED
    for n in itertools.count(2):
        if not os.path.exists(target):
            break
        target = f"{path}.{n}{RecoveryEntry.DAMAGED}"
    try:
        os.replace(path, target)
    except OSError as e:
        return f"{text}\nIt could not be set aside ({e.strerror or e}): it stays where it is."
    return f"{text}\nThe file is kept as {target} and not offered again."


@dataclass(frozen=True)
class Span:
    """A stretch of the track a partial re-alignment replaces: the open interval between the
    unselected neighbours of a run of selected keys (None: the track's end)."""

    before: VisemeKey | None
    after: VisemeKey | None

    @property
    def lo(self) -> float:
        return -math.inf if self.before is None else self.before.time

    @property
    def hi(self) -> float:
        return math.inf if self.after is None else self.after.time

    def holds(self, t: float, margin: float = 0.0) -> bool:
        return self.lo + margin < t < self.hi - margin


def selection_spans(track: tr.Track, indices) -> tuple[Span, ...]:
    """One span per run of consecutive selected keys. Between the neighbours, not [first, last]:
    a single selected key gave the empty range [t, t] and re-aligning it deleted it."""
    sel = sorted({i for i in indices if 0 <= i < len(track)})
    runs: list[list[int]] = []
    for i in sel:
        if runs and i == runs[-1][-1] + 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    return tuple(Span(track[r[0] - 1] if r[0] > 0 else None, track[r[-1] + 1] if r[-1] + 1 < len(track) else None)
                 for r in runs)


def merge_realigned(old_track: tr.Track, old_words, new_track: tr.Track, new_words,
                    spans: tuple[Span, ...]) -> tuple[tr.Track, tuple] | None:
    """The old track and words with each span's content taken from the new alignment; a span the
    new alignment puts no key in keeps its keys. None when no span changed."""
    keys, words, changed = list(old_track), list(old_words), False
    for span in spans:
        copies = {id(_counterpart(new_track, k, span)) for k in (span.before, span.after) if k is not None}
        # the kept neighbours' own re-timed keys would double them; MIN_SPACING keeps the track valid
        fresh = [k for k in new_track if span.holds(k.time, tr.MIN_SPACING) and id(k) not in copies]
        if not fresh:
            continue
        keys = [k for k in keys if not span.holds(k.time)] + fresh
        words = [w for w in words if not span.holds(_centre(w))] + [w for w in new_words if span.holds(_centre(w))]
        changed = True
    if not changed:
        return None
    return tr.sorted_track(keys), tuple(sorted(words, key=lambda w: w.start))


# A kept neighbour's re-timed copy outside the span is preferred when it is at most this far (s) from
# it: then a same-label key inside the span is a real one (the aligner found the sound twice).
COUNTERPART_REACH = 0.1


def _counterpart(track: tr.Track, key: VisemeKey, span) -> VisemeKey | None:
    """The key of `track` that is `key` re-timed: with its label, outside the span near it, else
    the nearest one anywhere."""
    same = [k for k in track if k.label == key.label]
    outside = [k for k in same if not span.holds(k.time, tr.MIN_SPACING) and abs(k.time - key.time) <= COUNTERPART_REACH]
    return min(outside or same, key=lambda k: abs(k.time - key.time), default=None)


def _centre(word) -> float:
    return 0.5 * (word.start + word.end)


class _AudioCommand(QUndoCommand):
    """Swaps the document's recording and its path (the track stays; audio is not part of the frozen
    DocumentState, so this is a command of its own)."""

    def __init__(self, document, audio: Audio, audio_path: str) -> None:
        super().__init__(f"Set audio {os.path.basename(audio_path)}")
        self.document = document
        self.old = (document.audio, document.audio_path)
        self.new = (audio, audio_path)

    def redo(self) -> None:
        self._apply(*self.new)

    def undo(self) -> None:
        self._apply(*self.old)

    def _apply(self, audio: Audio | None, audio_path: str | None) -> None:
        self.document.replace_audio(audio, audio_path)


def _folder_of(path: str | None) -> str | None:
    """The existing folder of a file path (the file itself may be missing: a relink)."""
    if not path:
        return None
    folder = os.path.dirname(os.path.abspath(path))
    return folder if os.path.isdir(folder) else None


def _is_bundled(path: str | None) -> bool:
    """True for the demo's own files: no place to save or browse from."""
    if not path:
        return False
    demo = os.path.normcase(os.path.abspath(demo_dir()))
    return os.path.normcase(os.path.dirname(os.path.abspath(path))) == demo


def _linked_audio(audio_path: str | None) -> tuple[Audio | None, str | None]:
    """The audio a project links to, or (None, warning) when it cannot be loaded."""
    if not audio_path:
        return None, None
    try:
        return load_audio(audio_path), None
    except InputError as e:
        return None, f"The project opened without its audio (File > Set Audio relinks it).\n{e}"


def _remove(path: str) -> None:
    try:
        os.remove(path)
    except OSError:
        pass
