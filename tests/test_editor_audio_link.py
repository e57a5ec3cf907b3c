"""The document's link to its recording, re-alignment of a selection and where file dialogs start.

Real editor windows (offscreen), real files under tmp_path, File-menu actions triggered as a click
does; the automatic aligner is the real one where the reviewer's steps used it (about 1 s on the
demo) and a stand-in returning a fixed alignment where a changed transcript is needed.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest

from qt_conftest import *  # noqa: F401,F403 - fixtures

DEMO = os.path.join(os.path.dirname(__file__), "..", "resources", "demo")
TRANSCRIPT = "my name is not baldy"


@pytest.fixture
def editor(qtbot, isolated_settings, prompter, tmp_path):
    from viseme_editor.app import Editor

    ed = Editor(prompter=prompter, recovery_dir=str(tmp_path / "recovery"), show=False)
    qtbot.addWidget(ed.window)
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        assert ed.open(None)
    yield ed
    ed.document.undo_stack.setClean()
    ed.close()


def file_action(ed, text: str):
    """The File menu's action labelled `text` (mnemonic ampersands ignored)."""
    found = [a for a in ed.window.file_menu.actions() if a.text().replace("&", "") == text]
    assert found, f"no File > {text}"
    return found[0]


def copy_demo_wav(folder, name: str = "speech.wav") -> str:
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(str(folder), name)
    shutil.copy(os.path.join(DEMO, "demo.wav"), path)
    return path


def project_with_missing_audio(ed, tmp_path) -> tuple[str, str]:
    """The reviewer's steps: a project saved with "audio": "speech.wav", then the WAV renamed."""
    wav = copy_demo_wav(tmp_path)
    assert ed.session.open_audio(wav, transcript="", ask=False)
    ed.document.insert_key(0.5, "M")
    project = str(tmp_path / "take.vproj")
    assert ed.session.save_as(project)
    assert json.load(open(project))["audio"] == "speech.wav"
    renamed = str(tmp_path / "speech_renamed.wav")
    os.rename(wav, renamed)
    assert ed.session.open_path(project)
    return project, renamed


def nudge_first_key(ed) -> None:
    ed.selection.set([0])
    ed.document.nudge(ed.selection.indices, 1)  # what Edit > Nudge Right (the Right key) does
    assert ed.document.dirty


# ----------------------------------------------------------------------------- 1. missing audio


def test_missing_audio_keeps_its_link_through_save_and_save_as(qtbot, editor, tmp_path):
    ed = editor
    project, _ = project_with_missing_audio(ed, tmp_path)
    assert ed.prompter.errors[-1][0] == "Audio missing" and "not found" in ed.prompter.errors[-1][1]
    assert ed.document.audio is None
    nudge_first_key(ed)
    file_action(ed, "Save").trigger()
    assert not ed.document.dirty
    assert json.load(open(project))["audio"] == "speech.wav"
    # Save As elsewhere: still the same file, written relative to the new project
    other = str(tmp_path / "sub" / "moved.vproj")
    os.makedirs(os.path.dirname(other))
    ed.prompter.answer("save_path", other)
    file_action(ed, "Save As...").trigger()
    assert json.load(open(other))["audio"] == "../speech.wav"


def test_recovery_file_of_a_project_with_missing_audio_keeps_the_link(qtbot, editor, tmp_path):
    from viseme_editor.io import project as project_io

    ed = editor
    project_with_missing_audio(ed, tmp_path)
    nudge_first_key(ed)
    assert ed.autosaver.save_now()
    assert project_io.load_project(ed.autosaver.path).audio_path == str(tmp_path / "speech.wav")


def test_set_audio_relinks_a_missing_recording_as_one_undo_step(qtbot, editor, tmp_path):
    ed = editor
    doc = ed.document
    project, renamed = project_with_missing_audio(ed, tmp_path)
    track = doc.track
    assert ed.window.timeline.waveform.pyramid is None
    ed.prompter.answer("open_path", renamed)
    file_action(ed, "Set Audio...").trigger()
    # the dialog started where the missing file was, not in the working directory
    assert ed.prompter.dialogs[-1] == ("Set audio", str(tmp_path))
    assert doc.audio is not None and doc.audio_path == renamed and doc.track == track
    assert ed.window.timeline.waveform.pyramid is not None  # the waveform shows it
    assert doc.dirty and doc.undo_stack.count() == 1
    file_action(ed, "Save").trigger()
    assert json.load(open(project))["audio"] == "speech_renamed.wav"
    doc.undo_stack.undo()
    assert doc.audio is None and doc.audio_path == str(tmp_path / "speech.wav")
    assert ed.window.timeline.waveform.pyramid is None
    doc.undo_stack.redo()
    assert doc.audio_path == renamed and ed.window.timeline.waveform.pyramid is not None


def test_an_alignment_opened_without_audio_gets_it_from_set_audio(qtbot, editor, tmp_path):
    ed = editor
    doc = ed.document
    align_dir = tmp_path / "alignments"
    align_dir.mkdir()
    csv = str(align_dir / "ok_align.csv")
    shutil.copy(os.path.join(DEMO, "demo_alignment.csv"), csv)
    ed.prompter.answer("open_path", None)  # "Audio for ok_align.csv (optional)": skipped
    assert ed.open(csv)
    # the question started in the alignment's folder (defect 3)
    assert ed.prompter.dialogs[-1] == ("Audio for ok_align.csv (optional)", str(align_dir))
    assert doc.audio is None and not doc.dirty
    wav = copy_demo_wav(tmp_path / "audio", "take.wav")
    ed.prompter.answer("open_path", wav)
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):  # re-solved for the new duration
        file_action(ed, "Set Audio...").trigger()
    assert doc.audio is not None and doc.audio_path == wav and doc.dirty
    assert ed.window.timeline.waveform.pyramid is not None
    # Save As suggests the full path beside the audio
    ed.prompter.answer("save_path", None)
    file_action(ed, "Save As...").trigger()
    assert ed.prompter.dialogs[-1] == ("Save project", str(tmp_path / "audio" / "ok_align.vproj"))


@pytest.mark.parametrize("content", [b"", b"RIFF\x10\x00\x00\x00WAVEjunkjunk", b"not audio at all" * 10])
def test_set_audio_with_a_bad_file_names_it_and_changes_nothing(qtbot, editor, tmp_path, content):
    ed = editor
    doc = ed.document
    bad = tmp_path / "broken.wav"
    bad.write_bytes(content)
    before = (doc.state, doc.audio, doc.audio_path, doc.undo_stack.count(), doc.dirty)
    ed.prompter.answer("open_path", str(bad))
    file_action(ed, "Set Audio...").trigger()
    title, text = ed.prompter.errors[-1]
    assert title == "Cannot set audio" and "broken.wav" in text and len(text) > len(str(bad)) + 5
    assert (doc.state, doc.audio, doc.audio_path, doc.undo_stack.count(), doc.dirty) == before


# ----------------------------------------------------------------------------- 2. re-align a selection


def open_aligned_demo(qtbot, ed) -> None:
    ed.prompter.answer("text", TRANSCRIPT)
    with qtbot.waitSignal(ed.session.alignment_finished, timeout=60000):
        assert ed.session.open_audio(os.path.join(DEMO, "demo.wav"))
    ed.session.wait_alignment()


def realign_selection(qtbot, ed, transcript: str = TRANSCRIPT) -> list:
    ed.prompter.answer("text", transcript)
    with qtbot.waitSignal(ed.session.alignment_finished, timeout=60000) as blocker:
        file_action(ed, "Automatic Alignment...").trigger()
    ed.session.wait_alignment()
    return blocker.args


def test_realigning_one_nudged_key_retimes_it_and_keeps_every_key(qtbot, editor):
    ed = editor
    doc = ed.document
    open_aligned_demo(qtbot, ed)
    aligned = doc.track
    i = 5
    ed.selection.set([i])
    doc.nudge([i], 1)
    doc.nudge([i], 1)
    nudged = doc.state
    assert doc.track[i].time != aligned[i].time
    steps = doc.undo_stack.count()
    assert realign_selection(qtbot, ed) == [True]
    assert len(doc.track) == len(aligned)
    assert doc.track == aligned  # the key is back at its aligned time, the others never moved
    assert doc.words == nudged.words
    assert doc.undo_stack.count() == steps + 1
    doc.undo_stack.undo()
    assert doc.state == nudged


def _changed_word_alignment(tail_phones):
    """The demo's alignment with the last word replaced (a transcript edit)."""
    from viseme_editor.io.alignment import read_alignment
    from viseme_editor.core.alignment import Alignment, Phone, Word

    base = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    head = [p for p in base.phones if p.end <= 0.98 + 1e-9]
    phones = head + [Phone(s, e, label, "bobby") for s, e, label in tail_phones]
    phones.append(Phone(tail_phones[-1][1], base.duration, "sil", ""))
    # the aligner also moved the first word (its phone and the word): outside the span, never taken
    phones[1] = Phone(phones[1].start + 0.01, phones[1].end, phones[1].label, phones[1].word)
    words = tuple(Word(w.start + 0.01, w.end, w.text) if w.text == "my" else w
                  for w in base.words if w.text != "baldy") + (Word(0.98, tail_phones[-1][1], "bobby"),)
    return Alignment(phones=tuple(phones), words=words, label_set=base.label_set, source="stand-in")


def test_realigning_a_word_with_a_changed_transcript_touches_only_that_span(qtbot, editor, monkeypatch):
    import viseme_editor.phonetics as phonetics

    ed = editor
    doc = ed.document
    old, old_words = doc.track, doc.words
    sel = [i for i, k in enumerate(old) if k.word == "baldy"]
    assert len(sel) == 5
    tail = [(0.98, 1.03, "B"), (1.03, 1.15, "AA1"), (1.15, 1.22, "B"), (1.22, 1.40, "IY0")]
    monkeypatch.setattr(phonetics, "force_align", lambda audio, text: _changed_word_alignment(tail))
    ed.selection.set(sel)
    steps = doc.undo_stack.count()
    assert realign_selection(qtbot, ed, "my name is not bobby") == [True]
    lo, hi = old[sel[0] - 1].time, old[sel[-1] + 1].time
    assert [k for k in doc.track if not lo < k.time < hi] == [k for k in old if not lo < k.time < hi]
    assert [k.label for k in doc.track if lo < k.time < hi] == ["B", "AA1", "B", "IY0"]
    assert [w.text for w in doc.words] == ["my", "name", "is", "not", "bobby"]
    assert doc.words[:4] == old_words[:4]  # words outside the span are the old ones
    assert doc.state.transcript == "my name is not bobby"
    assert doc.undo_stack.count() == steps + 1
    doc.undo_stack.undo()
    assert doc.track == old and doc.words == old_words


def test_a_span_the_alignment_leaves_empty_keeps_its_keys(qtbot, editor, monkeypatch):
    import viseme_editor.phonetics as phonetics
    from viseme_editor.core.alignment import Alignment, Phone

    ed = editor
    doc = ed.document
    before = doc.state
    # the aligner found only silence: nothing lands between the selection's neighbours
    monkeypatch.setattr(phonetics, "force_align",
                        lambda audio, text: Alignment(phones=(Phone(0.0, 1.78, "sil"),)))
    ed.selection.set([6])
    assert realign_selection(qtbot, ed) == [False]
    assert doc.state == before and not doc.dirty
    assert "unchanged" in ed.prompter.infos[-1][1]


def test_merge_drops_the_kept_neighbours_own_retimed_keys():
    from viseme_editor.services.session import merge_realigned, selection_spans
    from viseme_editor.core.track import VisemeKey

    # the user moved the unselected neighbour N earlier; the aligner puts it back at 0.40, inside the
    # span of the selected key: taking it would give two N in a row
    old = (VisemeKey(0.2, "M"), VisemeKey(0.334, "N"), VisemeKey(0.47, "EY1"), VisemeKey(0.55, "M"))
    new = (VisemeKey(0.2, "M"), VisemeKey(0.40, "N"), VisemeKey(0.45, "EY1"), VisemeKey(0.55, "M"))
    spans = selection_spans(old, [2])
    track, _ = merge_realigned(old, (), new, (), spans)
    assert [(k.time, k.label) for k in track] == [(0.2, "M"), (0.334, "N"), (0.45, "EY1"), (0.55, "M")]
    # a same-label key inside the span is a real one when the neighbour's copy is just outside it
    # (found by review: the aligner's AA at 0.14 was dropped as the copy of the kept AA at 0.10)
    old2 = (VisemeKey(0.10, "AA"), VisemeKey(0.20, "B"), VisemeKey(0.30, "S"))
    new2 = (VisemeKey(0.04, "AA"), VisemeKey(0.14, "AA"), VisemeKey(0.22, "B"), VisemeKey(0.34, "S"))
    track2, _ = merge_realigned(old2, (), new2, (), selection_spans(old2, [1]))
    assert [(k.time, k.label) for k in track2] == [(0.10, "AA"), (0.14, "AA"), (0.22, "B"), (0.30, "S")]
    # runs of selected keys are separate spans: the unselected key between them stays
    assert [(s.lo, s.hi) for s in selection_spans(old, [0, 2])] == [(float("-inf"), 0.334), (0.334, 0.55)]


# ----------------------------------------------------------------------------- 3. where dialogs start


def test_open_starts_in_the_projects_folder_then_the_last_used_one(qtbot, editor, tmp_path):
    ed = editor
    # the startup demo, nothing used yet: not the demo's folder inside the package
    file_action(ed, "Open...").trigger()
    assert ed.prompter.dialogs[-1] == ("Open", "")
    project, _ = project_with_missing_audio(ed, tmp_path / "work")
    file_action(ed, "Open...").trigger()
    assert ed.prompter.dialogs[-1] == ("Open", str(tmp_path / "work"))
    # back on the demo (no project path): the last used folder, kept in the settings
    assert ed.session.open_demo()
    file_action(ed, "Open...").trigger()
    assert ed.prompter.dialogs[-1] == ("Open", str(tmp_path / "work"))


def test_save_as_suggests_the_project_beside_its_audio_or_itself(qtbot, editor, tmp_path):
    ed = editor
    wav = copy_demo_wav(tmp_path / "takes", "line_04.wav")
    assert ed.session.open_audio(wav, transcript="", ask=False)
    file_action(ed, "Save As...").trigger()
    assert ed.prompter.dialogs[-1] == ("Save project", str(tmp_path / "takes" / "line_04.vproj"))
    assert ed.session.save_as(str(tmp_path / "elsewhere.vproj"))
    file_action(ed, "Save As...").trigger()
    assert ed.prompter.dialogs[-1] == ("Save project", str(tmp_path / "elsewhere.vproj"))


def test_export_and_viseme_set_dialogs_start_beside_the_project(qtbot, editor, tmp_path):
    """The export and 'Load a viseme set' dialogs start in the project's folder too (they started in
    the process's working directory)."""
    from viseme_editor.app import export_curves

    ed = editor
    prompter = ed.prompter
    project = tmp_path / "takes" / "take.vproj"
    project.parent.mkdir()
    assert ed.session.save_as(str(project))
    qtbot.waitUntil(lambda: not ed.runner.busy, timeout=15000)
    prompter.answer("save_path", None)
    export_curves(ed, "csv")
    title, suggested = prompter.dialogs[-1]
    assert os.path.dirname(suggested) == str(project.parent) and suggested.endswith("take.csv")
    prompter.answer("open_path", None)
    combo = ed.window.inspector.viseme_set
    combo.activated.emit(combo.findData("load"))
    assert prompter.dialogs[-1] == ("Load a viseme set", str(project.parent))


def test_a_file_that_fails_at_startup_leaves_an_empty_document_with_its_rows(qtbot, isolated_settings, prompter,
                                                                              tmp_path):
    from viseme_editor.app import Editor

    bad = tmp_path / "corrupt.wav"
    bad.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunk")
    ed = Editor(prompter=prompter, recovery_dir=str(tmp_path / "recovery"), show=False)
    qtbot.addWidget(ed.window)
    assert not ed.open(str(bad))
    assert prompter.errors and "corrupt.wav" in str(prompter.errors[-1])
    tl = ed.window.timeline
    assert len(tl.visible) == 4 and all(n in tl.param_plots for n in tl.visible)
    ed.close()
