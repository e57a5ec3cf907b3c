"""Autosave to a recovery file while there are unsaved changes; find recovery files at start.

One recovery file per editor instance in `directory` (named by process id and a counter). It is
written every `interval_ms` while the document is dirty, deleted when the document is saved, closed
cleanly or replaced. A file left behind means the editor did not exit cleanly: the next start offers it.
"""

from __future__ import annotations

import glob
import itertools
import os

from PySide6.QtCore import QObject, QTimer, Signal

from viseme_editor.core.errors import InputError
from viseme_editor.io import project as project_io

_counter = itertools.count(1)
RECOVERY_SUFFIX = ".recovery.vproj"


class Autosaver(QObject):
    saved = Signal(str)

    def __init__(self, document, directory: str, interval_ms: int = 30_000, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._doc = document
        self.directory = directory
        self.path = os.path.join(directory, f"session-{os.getpid()}-{next(_counter)}{RECOVERY_SUFFIX}")
        self._timer = QTimer(self)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self.save_now)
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
        except (OSError, InputError):
            return False
        self.saved.emit(self.path)
        return True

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
    return sorted(files, key=os.path.getmtime, reverse=True)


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
