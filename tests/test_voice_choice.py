"""Opening a file with several speakers or voices asks which one; a Papagayo project brings its
frame rate and its recording."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QApplication

from qt_conftest import *  # noqa: F401,F403 - fixtures
from viseme_editor.io.alignment import read_alignment

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "alignments"
TWO = DATA / "mfa_two_speakers.TextGrid"


@pytest.fixture
def session(qapp, isolated_settings, prompter):
    from viseme_editor.model.document import Document
    from viseme_editor.services.session import Session

    return Session(Document(), prompter)


def _labels(session) -> list[str]:
    return [k.label for k in session.document.state.track]


def test_the_session_asks_which_speaker_and_opens_the_chosen_one(session, prompter):
    prompter.answer("choose_voice", 1)
    assert session.open_alignment(str(TWO), ask_audio=False)
    assert prompter.voices == [["anna", "ben"]]
    ben = read_alignment(TWO, speaker="ben")
    assert [w.text for w in session.document.state.words] == [w.text for w in ben.words]
    assert _labels(session) != []


def test_cancelling_the_voice_question_opens_nothing(session, prompter):
    session.open_alignment(str(DATA / "mfa_my_name_is_not_baldy.TextGrid"), ask_audio=False)
    before = session.document.state
    prompter.answer("choose_voice", None)
    assert not session.open_alignment(str(TWO), ask_audio=False)
    assert session.document.state is before


def test_a_file_with_one_speaker_asks_nothing(session, prompter):
    assert session.open_alignment(str(DATA / "mfa_my_name_is_not_baldy.TextGrid"), ask_audio=False)
    assert prompter.voices == []


def test_a_papagayo_project_opens_at_its_fps_with_its_recording_unasked(session, prompter, tmp_path):
    shutil.copy(ROOT / "resources" / "demo" / "demo.wav", tmp_path / "baldy.wav")
    shutil.copy(DATA / "papagayo_my_name_is_not_baldy.pgo", tmp_path / "p.pgo")
    assert session.open_alignment(str(tmp_path / "p.pgo"))
    assert prompter.dialogs == []  # the recording was not asked for
    assert session.document.audio_path == str(tmp_path / "baldy.wav")
    assert session.document.state.settings.fps == 24.0


def test_the_voice_dialog_opens_the_row_clicked(qtbot):
    from viseme_editor.widgets.dialogs import QtPrompter

    seen = []

    def click_second_row_then_open():
        dialog = QApplication.activeModalWidget()
        if dialog is None:
            QTimer.singleShot(20, click_second_row_then_open)
            return
        rect = dialog.list.visualItemRect(dialog.list.item(1))
        qtbot.mouseClick(dialog.list.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
        seen.append(dialog.list.currentRow())
        qtbot.mouseClick(dialog.open_button, Qt.MouseButton.LeftButton)
        QTimer.singleShot(1000, lambda: dialog.reject() if dialog.isVisible() else None)

    QTimer.singleShot(20, click_second_row_then_open)
    answer = QtPrompter().choose_voice("Open two.TextGrid", ["anna", "ben"], 0)
    assert seen == [1] and answer == 1


def test_the_voice_dialog_cancel_answers_none(qtbot):
    from viseme_editor.widgets.dialogs import QtPrompter

    def cancel():
        dialog = QApplication.activeModalWidget()
        if dialog is None:
            QTimer.singleShot(20, cancel)
            return
        qtbot.mouseClick(dialog.cancel_button, Qt.MouseButton.LeftButton)

    QTimer.singleShot(20, cancel)
    assert QtPrompter().choose_voice("Open", ["Alice", "Bob"], 1) is None


def test_a_recording_the_project_names_that_does_not_load_is_asked_for_instead(session, prompter, tmp_path):
    (tmp_path / "baldy.wav").write_bytes(b"RIFF not really a wave file")
    shutil.copy(DATA / "papagayo_my_name_is_not_baldy.pgo", tmp_path / "p.pgo")
    assert session.open_alignment(str(tmp_path / "p.pgo"))
    assert [title for title, _ in prompter.dialogs] == ["Audio for p.pgo (optional)"]
    assert session.document.audio is None and prompter.errors == []
