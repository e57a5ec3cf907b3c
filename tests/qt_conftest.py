"""Fixtures for the editor tests (imported by tests/test_editor_*.py; tests/conftest.py is shared).

- `no_thread_leaks` (autouse where imported): fails a test that leaves a Python thread running.
- `isolated_settings`: QSettings in INI format under tmp_path, a fresh organisation per test.
- `prompter`: a recording stand-in for the message boxes and file dialogs (never blocks).
"""

from __future__ import annotations

import itertools
import threading
import time

import pytest

_org = itertools.count(1)


def _child_processes() -> set[int]:
    """Live child processes of this one (Linux /proc; empty elsewhere)."""
    import os

    me, out = os.getpid(), set()
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                fields = f.read().rsplit(b")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != b"Z":
            out.add(int(name))
    return out


@pytest.fixture(autouse=True)
def no_thread_leaks():
    """Fails a test that leaves a Python thread (or a child process: the solver process) running."""
    before = set(threading.enumerate())
    children = _child_processes()
    yield
    deadline = time.monotonic() + 3.0
    while True:
        leaked = [t for t in threading.enumerate() if t not in before and t.is_alive()
                  and not isinstance(t, threading._DummyThread)]
        procs = _child_processes() - children
        if (not leaked and not procs) or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert not leaked, f"test leaked thread(s): {[t.name for t in leaked]}"
    assert not procs, f"test leaked child process(es): {sorted(procs)}"


@pytest.fixture
def isolated_settings(tmp_path, qapp):
    from PySide6.QtCore import QCoreApplication, QSettings

    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, str(tmp_path / "settings"))
    QCoreApplication.setOrganizationName(f"viseme-editor-test-{next(_org)}")
    QCoreApplication.setApplicationName("viseme-editor")
    yield tmp_path / "settings"


class RecordingPrompter:
    """Answers every question from queues set by the test and records every message."""

    def __init__(self) -> None:
        self.errors: list[tuple[str, str]] = []
        self.infos: list[tuple[str, str]] = []
        self.items: list[tuple[str, str]] = []  # (title, preset text) of every pick-or-type question
        # (title, start folder or suggested path) of every file dialog, in order
        self.dialogs: list[tuple[str, str]] = []
        self.answers: dict[str, list] = {}
        self.recoveries: list[list] = []  # the entries offered by every recovery question
        self.voices: list[list[str]] = []  # the voices offered by every voice question

    def answer(self, kind: str, *values) -> None:
        self.answers.setdefault(kind, []).extend(values)

    def _next(self, kind: str, default):
        q = self.answers.get(kind)
        return q.pop(0) if q else default

    def error(self, title: str, text: str) -> None:
        self.errors.append((title, text))

    def info(self, title: str, text: str) -> None:
        self.infos.append((title, text))

    def ask_yes_no(self, title: str, text: str) -> bool:
        return self._next("yes_no", False)

    def choose_recovery(self, title: str, entries: list) -> tuple[int | None, bool]:
        """Answers (index, discard) from the "choose_recovery" queue; unanswered: (None, False), later."""
        self.recoveries.append(list(entries))
        return self._next("choose_recovery", (None, False))

    def ask_save_discard_cancel(self, title: str, text: str) -> str:
        return self._next("save_discard_cancel", "cancel")

    def open_path(self, title: str, filters: str, *, start_dir: str = "") -> str | None:
        self.dialogs.append((title, start_dir))
        return self._next("open_path", None)

    def save_path(self, title: str, filters: str, suggested: str = "") -> str | None:
        self.dialogs.append((title, suggested))
        return self._next("save_path", None)

    def text(self, title: str, label: str, default: str = "") -> str | None:
        return self._next("text", None)

    def directory(self, title: str, *, start_dir: str = "") -> str | None:
        self.dialogs.append((title, start_dir))
        return self._next("directory", None)

    def item(self, title: str, label: str, items: list[str], current: str = "") -> str | None:
        self.items.append((title, current))
        return self._next("item", None)

    def choose_voice(self, title: str, voices: list[str], current: int = 0) -> int | None:
        """Answers from the "choose_voice" queue; unanswered: the preset voice."""
        self.voices.append(list(voices))
        return self._next("choose_voice", current)


@pytest.fixture
def prompter():
    return RecordingPrompter()


@pytest.fixture
def assembled_editor(qtbot, isolated_settings, prompter, tmp_path):
    """The editor as `viseme-editor` builds it (player, preview, exports), on the demo, solved."""
    from viseme_editor.app import build_editor

    ed = build_editor(prompter=prompter, recovery_dir=str(tmp_path / "rec"), show=False)
    qtbot.addWidget(ed.window)
    try:
        with qtbot.waitSignal(ed.runner.applied, timeout=15000):
            ed.open(None)
        yield ed
    finally:
        ed.document.undo_stack.setClean()
        ed.close()
