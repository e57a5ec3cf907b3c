"""viseme-solve on multi-speaker files, Papagayo projects and the editor's own projects."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

from viseme_editor.cli import main
from viseme_editor.io.project import save_project
from viseme_editor.pipeline.document import load_document

DATA = Path(__file__).parent / "data" / "alignments"


def _solve(capsys, *argv: str) -> tuple[int, dict | None, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    try:
        doc = json.loads(captured.out) if captured.out.strip() else None
    except json.JSONDecodeError:
        doc = None
    return code, doc, captured.err


def test_without_speaker_the_default_is_read_and_stderr_names_the_dropped(capsys):
    code, doc, err = _solve(capsys, str(DATA / "mfa_two_speakers.TextGrid"))
    assert code == 0 and doc is not None
    assert "read the speaker 'anna' and dropped 'ben'" in err and "--speaker" in err
    assert len(err.strip().splitlines()) == 1


def test_speaker_by_name_and_index_gives_that_speakers_track(capsys):
    _, by_name, err = _solve(capsys, str(DATA / "mfa_two_speakers.TextGrid"), "--speaker", "ben")
    _, by_index, _ = _solve(capsys, str(DATA / "mfa_two_speakers.TextGrid"), "--speaker", "2")
    _, anna, _ = _solve(capsys, str(DATA / "mfa_two_speakers.TextGrid"), "--speaker", "anna")
    assert by_name["track"] == by_index["track"] != anna["track"]
    assert "dropped" not in err


def test_an_unknown_speaker_is_one_line_listing_the_speakers(capsys):
    code, doc, err = _solve(capsys, str(DATA / "mfa_two_speakers.TextGrid"), "--speaker", "carl")
    assert code == 1 and doc is None
    assert err.count("\n") == 1 and "1: 'anna'; 2: 'ben'" in err and "mfa_two_speakers.TextGrid" in err


def test_the_help_describes_speaker(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "--speaker NAME|INDEX" in out


def test_a_papagayo_project_is_solved_at_its_own_frame_rate(capsys):
    _, doc, err = _solve(capsys, str(DATA / "papagayo_my_name_is_not_baldy.pgo"))
    assert doc["fps"] == 24.0
    _, doc, _ = _solve(capsys, str(DATA / "papagayo_my_name_is_not_baldy.pgo"), "--fps", "30")
    assert doc["fps"] == 30.0
    _, doc, _ = _solve(capsys, str(DATA / "mfa_my_name_is_not_baldy.TextGrid"))
    assert doc["fps"] == 30.0


def test_a_papagayo_projects_recording_is_found_beside_it(tmp_path, capsys):
    from viseme_editor.core.bundled import resource_path

    audio = resource_path("demo", "demo.wav")  # the bundled recording of the Papagayo sample's line
    shutil.copy(audio, tmp_path / "baldy.wav")
    shutil.copy(DATA / "papagayo_my_name_is_not_baldy.pgo", tmp_path / "p.pgo")
    _, found, _ = _solve(capsys, str(tmp_path / "p.pgo"))
    _, given, _ = _solve(capsys, str(tmp_path / "p.pgo"), "--audio", str(tmp_path / "baldy.wav"))
    _, without, _ = _solve(capsys, str(DATA / "papagayo_my_name_is_not_baldy.pgo"))
    assert found == given != without


def test_the_editors_own_project_is_an_input(tmp_path, capsys):
    state = load_document(DATA / "mfa_my_name_is_not_baldy.TextGrid").state
    state = dataclasses.replace(state, settings=dataclasses.replace(state.settings, fps=25.0))
    save_project(str(tmp_path / "take.vproj"), state, None)
    code, doc, _ = _solve(capsys, str(tmp_path / "take.vproj"))
    _, direct, _ = _solve(capsys, str(DATA / "mfa_my_name_is_not_baldy.TextGrid"), "--fps", "25")
    assert code == 0 and doc["fps"] == 25.0 and doc["source"] == str(tmp_path / "take.vproj")
    assert [e["phoneme"] for e in doc["track"]] == [e["phoneme"] for e in direct["track"]]
    assert doc["curves"] == direct["curves"]
    _, doc, _ = _solve(capsys, str(tmp_path / "take.vproj"), "--fps", "50")
    assert doc["fps"] == 50.0
    code, _, err = _solve(capsys, str(tmp_path / "take.vproj"), "--speaker", "1")
    assert code == 2 and "no speakers" in err
