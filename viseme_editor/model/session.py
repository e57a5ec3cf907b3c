"""Opening, saving, importing and recovering documents: the logic behind the File menu.

No widgets: every question or message goes through the injected `prompter` (widgets/dialogs.py has
the QMessageBox / QFileDialog one; tests pass a recording one). Every bad file ends in
`prompter.error(title, "<file>: <problem>")` and leaves the current document untouched: files are
read and validated completely before `Document.load` replaces anything.
"""

from __future__ import annotations

import os
import threading
from importlib import resources

from PySide6.QtCore import QObject, QSettings, Signal

from viseme_editor.errors import InputError
from viseme_editor.io import project as project_io
from viseme_editor.io.alignment import read_alignment
from viseme_editor.io.audio import load_audio
from viseme_editor.model import track as tr
from viseme_editor.model.alignment import Alignment
from viseme_editor.model.track import DocumentState

AUDIO_SUFFIXES = {".wav", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".aif", ".aiff", ".au", ".w64", ".caf"}
PROJECT_FILTER = "Viseme editor projects (*.vproj *.json)"
OPEN_FILTER = ("Projects, audio and alignments (*.vproj *.json *.wav *.flac *.ogg *.opus *.mp3 *.aif *.aiff "
               "*.TextGrid *.lab *.mlf *.tsv *.xml *.pgo *.pg2 *.csv *.txt);;All files (*)")
AUDIO_FILTER = "Audio (*.wav *.flac *.ogg *.opus *.mp3 *.aif *.aiff);;All files (*)"
MAX_RECENT = 10
RECENT_KEY = "recent_files"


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
    try:
        with open(path, "rb") as f:
            head = f.read(12)
    except OSError:
        head = b""
    if head[:4] in (b"RIFF", b"fLaC", b"OggS", b"FORM", b"ID3\x03", b"ID3\x04", b".snd") or head[:2] in (b"\xff\xfb", b"\xff\xf3"):
        return True
    return os.path.splitext(path)[1].lower() in AUDIO_SUFFIXES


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
        self._align_replace = False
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
            audio, warn = None, None
            if data.audio_path:
                try:
                    audio = load_audio(data.audio_path)
                except InputError as e:
                    warn = f"The project opened without its audio.\n{e}"
            self.document.load(data.state, audio=audio, audio_path=data.audio_path if audio is not None else None,
                               path=os.path.abspath(path))
        except InputError as e:
            return self._fail("Cannot open project", e, path)
        if warn:
            self.prompter.error("Audio missing", warn)
        self.add_recent(path)
        return True

    def open_audio(self, path: str, transcript: str | None = None, ask: bool = True) -> bool:
        """A recording: a new document with it; offers a transcript for automatic alignment."""
        try:
            audio = load_audio(path)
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
        """An alignment file; its audio is looked for beside it (same name), else asked for (optional)."""
        try:
            alignment = read_alignment(path)
        except InputError as e:
            return self._fail("Cannot open alignment", e, path)
        if audio_path is None:
            stem = os.path.splitext(path)[0]
            for suffix in (".wav", ".flac", ".ogg", ".mp3"):
                if os.path.exists(stem + suffix):
                    audio_path = stem + suffix
                    break
        if audio_path is None and ask_audio:
            audio_path = self.prompter.open_path(f"Audio for {os.path.basename(path)} (optional)", AUDIO_FILTER)
        audio = None
        if audio_path:
            try:
                audio = load_audio(audio_path)
            except InputError as e:
                return self._fail("Cannot open audio", e, audio_path)
        state = self.state_from_alignment(alignment)
        try:
            self.document.load(state, audio=audio, audio_path=os.path.abspath(audio_path) if audio else None,
                               name=os.path.splitext(os.path.basename(path))[0])
        except InputError as e:
            return self._fail("Cannot open alignment", e, path)
        if alignment.notes:
            self.prompter.info("Imported", "\n".join(alignment.notes))
        self.add_recent(path)
        return True

    def state_from_alignment(self, alignment: Alignment, base: DocumentState | None = None) -> DocumentState:
        from viseme_editor.visemes import BuildSettings, target_times

        times = target_times(alignment, BuildSettings())
        track = tr.track_from_alignment(alignment, times)
        text = " ".join(w.text for w in alignment.words)
        base = base or DocumentState()
        return DocumentState(track=track, words=alignment.words, label_set=alignment.label_set,
                             settings=base.settings, viseme_set_json=base.viseme_set_json,
                             transcript=text or base.transcript)

    def open_demo(self) -> bool:
        d = demo_dir()
        try:
            alignment = read_alignment(os.path.join(d, "demo_alignment.csv"))
            audio = load_audio(os.path.join(d, "demo.wav"))
            state = self.state_from_alignment(alignment)
            with open(os.path.join(d, "demo.txt"), encoding="utf-8") as f:
                state = DocumentState(track=state.track, words=state.words, label_set=state.label_set,
                                      transcript=f.read().strip())
            self.document.load(state, audio=audio, audio_path=os.path.abspath(os.path.join(d, "demo.wav")), name="demo")
        except (InputError, OSError) as e:
            return self._fail("Cannot open the demo", e)
        return True

    # ------------------------------------------------------------------ automatic alignment
    def auto_align(self, text: str | None = None, *, replace_all: bool | None = None) -> bool:
        """Time the transcript on the audio in a background thread; applied as one undo step.

        With a selection, only the selected keys' time range is replaced; a track that already has
        keys is replaced only after asking (manual edits are never silently discarded)."""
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
        self._align_range = None
        if self.selection is not None and self.selection.indices and doc.track:
            ts = [doc.track[i].time for i in self.selection.indices]
            self._align_range = (min(ts), max(ts))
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
            self._fail("Automatic alignment failed", error or RuntimeError("no result"))
            self.alignment_finished.emit(False)
            return
        doc = self.document
        new = self.state_from_alignment(alignment, doc.state)
        track = new.track
        if self._align_range is not None:
            lo, hi = self._align_range
            inside = [k for k in track if lo <= k.time <= hi]
            keep = [k for k in doc.track if not lo <= k.time <= hi]
            track = tr.sorted_track(keep + inside)
        try:
            if doc.label_set != alignment.label_set:
                from dataclasses import replace

                doc.push(replace(doc.state, track=track, words=new.words, label_set=alignment.label_set,
                                 transcript=self._align_text), "Automatic alignment")
            else:
                doc.replace_track(track, new.words, "Automatic alignment")
        except InputError as e:
            self._fail("Automatic alignment failed", e)
            self.alignment_finished.emit(False)
            return
        if alignment.notes:
            self.prompter.info("Automatic alignment", "\n".join(alignment.notes))
        self.alignment_finished.emit(True)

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
            path = self.prompter.save_path("Save project", PROJECT_FILTER, self.document.name + project_io.SUFFIX)
            if not path:
                return False
        if not os.path.splitext(path)[1]:
            path += project_io.SUFFIX
        return self._save_to(path)

    def _save_to(self, path: str) -> bool:
        try:
            project_io.save_project(path, self.document.state, self.document.audio_path)
        except (OSError, ValueError) as e:
            self.prompter.error("Cannot save", f"{path}: {e}")
            return False
        self.document.mark_saved(os.path.abspath(path))
        if self.autosaver is not None:
            self.autosaver.discard()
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
        """Offer the newest recovery file left by an editor that did not exit cleanly."""
        from viseme_editor.model.autosave import find_recovery_files

        files = [f for f in find_recovery_files(directory) if self.autosaver is None or f != self.autosaver.path]
        if not files:
            return False
        newest = files[0]
        try:
            data = project_io.load_project(newest)
        except InputError as e:
            self._fail("Cannot recover", e, newest)
            return False
        what = data.recovery_of or "an unsaved document"
        if not self.prompter.ask_yes_no("Recover unsaved work",
                                        f"The editor did not close cleanly. Recover the unsaved version of {what}?"):
            for f in files:
                _remove(f)
            return False
        audio = None
        if data.audio_path:
            try:
                audio = load_audio(data.audio_path)
            except InputError:
                audio = None
        try:
            self.document.load(data.state, audio=audio, audio_path=data.audio_path if audio else None,
                               path=data.recovery_of, dirty=True,
                               name=None if data.recovery_of else "Recovered")
        except InputError as e:
            return self._fail("Cannot recover", e, newest)
        for f in files:
            _remove(f)
        if self.autosaver is not None:
            self.autosaver.save_now()
        return True

    # ------------------------------------------------------------------ recent files (QSettings)
    def recent_files(self) -> list[str]:
        value = QSettings().value(RECENT_KEY, [])
        if isinstance(value, str):
            value = [value]
        return [v for v in (value or []) if isinstance(v, str)]

    def add_recent(self, path: str) -> None:
        path = os.path.abspath(path)
        files = [path] + [f for f in self.recent_files() if f != path]
        QSettings().setValue(RECENT_KEY, files[:MAX_RECENT])
        self.recent_changed.emit()

    def clear_recent(self) -> None:
        QSettings().remove(RECENT_KEY)
        self.recent_changed.emit()


def _remove(path: str) -> None:
    try:
        os.remove(path)
    except OSError:
        pass
