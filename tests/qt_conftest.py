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


@pytest.fixture(autouse=True)
def no_thread_leaks():
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 2.0
    while True:
        leaked = [t for t in threading.enumerate() if t not in before and t.is_alive()
                  and not isinstance(t, threading._DummyThread)]
        if not leaked or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert not leaked, f"test leaked thread(s): {[t.name for t in leaked]}"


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
        self.answers: dict[str, list] = {}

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

    def ask_save_discard_cancel(self, title: str, text: str) -> str:
        return self._next("save_discard_cancel", "cancel")

    def open_path(self, title: str, filters: str) -> str | None:
        return self._next("open_path", None)

    def save_path(self, title: str, filters: str, suggested: str = "") -> str | None:
        return self._next("save_path", None)

    def text(self, title: str, label: str, default: str = "") -> str | None:
        return self._next("text", None)

    def item(self, title: str, label: str, items: list[str], current: str = "") -> str | None:
        return self._next("item", None)


@pytest.fixture
def prompter():
    return RecordingPrompter()
