"""Autosave to a recovery file while there are unsaved changes; find recovery files at start.

One recovery file per editor instance in `directory` (named by process id and a counter). It is
written every `interval_ms` while the document is dirty, deleted when the document is saved, closed
cleanly or replaced. A file left behind means the editor did not exit cleanly: the next start offers it.

A write that fails (an unwritable folder, a full disk) is not silent: `failed(message)` is emitted
once, naming the folder and the reason; the timer keeps retrying, and `resumed(message)` says when
a write works again.
"""

from __future__ import annotations

import glob
import itertools
import os

from PySide6.QtCore import QObject, QTimer, Signal

from viseme_editor.core.errors import InputError
from viseme_editor.io import project as project_io
from viseme_editor.io.atomic import write_problem

_counter = itertools.count(1)
RECOVERY_SUFFIX = ".recovery.vproj"


class Autosaver(QObject):
    saved = Signal(str)
    failed = Signal(str)  # the first failed write of a run of them: what went wrong, where
    resumed = Signal(str)  # the first write that worked after failed ones

    def __init__(self, document, directory: str, interval_ms: int = 30_000, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._doc = document
        self.directory = directory
        self.path = os.path.join(directory, f"session-{os.getpid()}-{next(_counter)}{RECOVERY_SUFFIX}")
        self._timer = QTimer(self)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self.save_now)
        self.problem: str | None = None  # why the last write failed; None while writes work
        document.dirty_changed.connect(self._dirty_changed)
        document.reset.connect(self._on_reset)

    def _dirty_changed(self, dirty: bool) -> None:
        if dirty:
            if not self._timer.isActive():
                self._timer.start()
        else:
            self._timer.stop()
            self.discard()

    def _on_reset(self) -> None:
        if not self._doc.dirty:
            self.discard()

    def save_now(self) -> bool:
        if not self._doc.dirty:
            return False
        try:
            os.makedirs(self.directory, exist_ok=True)
            project_io.save_recovery(self.path, self._doc.state, self._doc.audio_path, self._doc.path)
        except OSError as e:
            return self._failed(write_problem(e, self.directory))
        except InputError as e:  # a failed write: its OSError says why in fewer words
            cause = e.__cause__
            return self._failed(write_problem(cause, self.directory) if isinstance(cause, OSError) else e.problem)
        if self.problem is not None:
            self.problem = None
            self.resumed.emit(f"Autosave works again: unsaved changes are kept in {self.directory}")
        self.saved.emit(self.path)
        return True

    def _failed(self, reason: str) -> bool:
        first = self.problem is None
        self.problem = reason
        if first:
            where = "" if self.directory in reason else f" in {self.directory}"
            self.failed.emit(f"Autosave cannot write the recovery file{where}: {reason}. Unsaved changes are "
                             "not protected against a crash until it can; it keeps trying.")
        return False

    def discard(self) -> None:
        try:
            os.remove(self.path)
        except FileNotFoundError:
            pass
        except OSError:
            pass

    def stop(self) -> None:
        self._timer.stop()


def find_recovery_files(directory: str) -> list[str]:
    """Recovery files left by editors that did not exit cleanly, newest first (files of other editors
    that are still running are not offered)."""
    files = [f for f in glob.glob(os.path.join(directory, "*" + RECOVERY_SUFFIX)) if not _owner_running(f)]
    return sorted(files, key=_mtime, reverse=True)


def _mtime(path: str) -> float:
    try:
        return os.path.getmtime(path)
    except OSError:  # gone meanwhile (its editor discarded it): sorted last, then not readable
        return 0.0


def _owner_running(path: str) -> bool:
    name = os.path.basename(path)
    try:
        pid = int(name.split("-")[1])
    except (IndexError, ValueError):
        return False
    if pid == os.getpid():
        return False  # this process: an earlier editor object in it is gone (tests simulate crashes so)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
