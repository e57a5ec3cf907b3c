"""`viseme-solve batch` reads each input as the single solve does: --speaker on every input (an input
without that speaker fails alone), the dropped speakers reported, a Papagayo project at its own frame
rate and an editor project with its own settings unless options say otherwise."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from viseme_editor.io.project import save_project
from viseme_editor.pipeline import load_document

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "alignments"
MFA_TWO = "mfa_two_speakers.TextGrid"  # speakers 'anna' (the most speech) and 'ben'
PGO = "papagayo_my_name_is_not_baldy.pgo"  # one voice, 24 fps
TWO_VOICES = "two_voices.pgo"  # voices 'anna' and 'ben' (who says "bob" for "baldy"), 24 fps
SINGLE = "htk_my_name_is_not_baldy.lab"  # no speakers
DROPPED_HINT = "(choose another with --speaker NAME|INDEX)"


def batch(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", "batch", *args], capture_output=True,
                          text=True, timeout=timeout)


def solve(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def two_voice_pgo(path: Path) -> None:
    """The one-voice sample made into a two-voice Papagayo project (the voice block repeated)."""
    lines = (DATA / PGO).read_text().splitlines()
    assert lines[4].strip() == "1" and lines[5].strip() == "Voice 1"  # the voice count, then the voice
    anna = ["\tanna"] + lines[6:]
    ben = ["\tben"] + [line.replace("baldy", "bob") for line in lines[6:]]
    path.write_text("\n".join(lines[:4] + ["2"] + anna + ben) + "\n")


@pytest.fixture
def inputs(tmp_path: Path) -> Path:
    d = tmp_path / "in"
    d.mkdir()
    for name in (MFA_TWO, PGO, SINGLE):
        shutil.copy(DATA / name, d / name)
    two_voice_pgo(d / TWO_VOICES)
    return d


def rows(stdout: str) -> dict[str, list[str]]:
    out = {}
    for line in stdout.splitlines()[1:-1]:
        parts = line.split()
        out[Path(parts[0]).name] = parts[1:]
    return out


def table_lines(stdout: str) -> dict[str, str]:
    return {Path(line.split()[0]).name: line for line in stdout.splitlines()[1:-1]}


def output(outdir: Path, name: str) -> dict:
    return json.loads((outdir / (Path(name).stem + ".json")).read_text())


def words(doc: dict) -> list[str]:
    """The words of the output's track (one entry per phone: a word's phones name it once here)."""
    out: list[str] = []
    for e in doc["track"]:
        if e["word"] and (not out or out[-1] != e["word"]):
            out.append(e["word"])
    return out


def errors(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "error:" in line]


def test_without_speaker_the_default_is_read_and_the_dropped_ones_are_reported(inputs, tmp_path):
    out = tmp_path / "out"
    r = batch(str(inputs), "-o", str(out), "--jobs", "2")
    assert r.returncode == 0, r.stderr
    table = rows(r.stdout)
    assert {name: row[0] for name, row in table.items()} == {MFA_TWO: "ok", PGO: "ok", TWO_VOICES: "ok", SINGLE: "ok"}
    dropped = [line for line in r.stderr.splitlines() if DROPPED_HINT in line]
    assert len(dropped) == 2, r.stderr  # one line per multi-speaker input, none for the others
    assert any(MFA_TWO in line and "read the speaker 'anna' and dropped 'ben'" in line for line in dropped)
    assert any(TWO_VOICES in line and "read the speaker 'anna' and dropped 'ben'" in line for line in dropped)
    lines = table_lines(r.stdout)
    assert lines[MFA_TWO].endswith("(dropped the speakers 'ben')")
    assert lines[TWO_VOICES].endswith("(dropped the speakers 'ben')")
    assert "dropped" not in lines[SINGLE] and "dropped" not in lines[PGO]
    assert "baldy" in words(output(out, TWO_VOICES)) and "bob" not in words(output(out, TWO_VOICES))
    assert "<unk>" in words(output(out, MFA_TWO))  # anna's words


def test_speaker_applies_to_every_input_and_one_without_it_fails_alone(inputs, tmp_path):
    out = tmp_path / "out"
    r = batch(str(inputs), "-o", str(out), "--speaker", "ben", "--jobs", "2")
    assert r.returncode == 1, r.stderr  # some inputs failed
    table = rows(r.stdout)
    assert table[MFA_TWO][0] == "ok" and table[TWO_VOICES][0] == "ok", r.stdout
    assert table[PGO][0] == "failed" and table[SINGLE][0] == "failed"
    assert words(output(out, TWO_VOICES)) == ["my", "name", "is", "not", "bob"]  # ben's voice
    assert words(output(out, MFA_TWO)) == []  # ben's tier pair holds only silence
    assert not (out / "papagayo_my_name_is_not_baldy.json").exists() and not (out / "htk_my_name_is_not_baldy.json").exists()
    assert DROPPED_HINT not in r.stderr  # the choice was given: nothing is reported as dropped
    failed = errors(r.stderr)
    assert len(failed) == 2, r.stderr  # one line per failed input
    pgo_error = next(line for line in failed if PGO in line)
    assert "has no voice 'ben': its voices are 1: 'Voice 1'" in pgo_error
    assert any(SINGLE in line and "names no speakers" in line for line in failed)


def test_an_unknown_speaker_lists_each_files_speakers(inputs, tmp_path):
    r = batch(str(inputs / MFA_TWO), str(inputs / TWO_VOICES), "-o", str(tmp_path / "out"), "--speaker", "carl")
    assert r.returncode == 1
    failed = errors(r.stderr)
    assert len(failed) == 2, r.stderr
    assert any(MFA_TWO in line and "has no speaker 'carl': its speakers are 1: 'anna'; 2: 'ben'" in line
               for line in failed), failed
    assert any(TWO_VOICES in line and "has no voice 'carl': its voices are 1: 'anna'; 2: 'ben'" in line
               for line in failed), failed


def test_speaker_by_number(inputs, tmp_path):
    out = tmp_path / "out"
    r = batch(str(inputs / TWO_VOICES), "-o", str(out), "--speaker", "2")
    assert r.returncode == 0, r.stderr
    assert words(output(out, TWO_VOICES)) == ["my", "name", "is", "not", "bob"]


def test_a_papagayo_project_keeps_its_frame_rate_unless_fps_is_given(inputs, tmp_path):
    own, given = tmp_path / "own", tmp_path / "given"
    r = batch(str(inputs / PGO), str(inputs / SINGLE), "-o", str(own))
    assert r.returncode == 0, r.stderr
    assert output(own, PGO)["fps"] == 24
    assert output(own, SINGLE)["fps"] == 30  # a file without a frame rate: the default
    r = batch(str(inputs / PGO), str(inputs / SINGLE), "-o", str(given), "--fps", "60")
    assert r.returncode == 0, r.stderr
    assert output(given, PGO)["fps"] == 60 and output(given, SINGLE)["fps"] == 60
    assert output(given, PGO)["n_frames"] > 2 * output(own, PGO)["n_frames"]


def test_batch_and_the_single_solve_agree_on_a_multi_speaker_papagayo(inputs, tmp_path):
    out = tmp_path / "out"
    r = batch(str(inputs / TWO_VOICES), "-o", str(out), "--speaker", "ben")
    assert r.returncode == 0, r.stderr
    single = solve(str(inputs / TWO_VOICES), "--speaker", "ben")
    assert single.returncode == 0, single.stderr
    mine, theirs = output(out, TWO_VOICES), json.loads(single.stdout)
    assert mine["fps"] == theirs["fps"] == 24
    assert mine["curves"] == theirs["curves"] and mine["track"] == theirs["track"]


@pytest.fixture
def project(tmp_path: Path) -> Path:
    """An editor project at 25 fps and constraint 2 (not the command's defaults)."""
    from viseme_editor.visemes import BuildSettings

    loaded = load_document(DATA / SINGLE, settings=BuildSettings(fps=25.0, constraint=2.0))
    path = tmp_path / "proj" / "take.vproj"
    path.parent.mkdir()
    save_project(str(path), loaded.state, None)
    return path


def test_an_editor_project_keeps_its_own_settings_like_the_single_solve(project, tmp_path):
    out = tmp_path / "out"
    r = batch(str(project.parent), "-o", str(out))  # a folder: its .vproj is a job
    assert r.returncode == 0, r.stderr
    assert rows(r.stdout)["take.vproj"][0] == "ok"
    mine = output(out, "take.vproj")
    assert mine["fps"] == 25 and mine["constraint"] == 2
    single = solve(str(project))
    assert single.returncode == 0, single.stderr
    theirs = json.loads(single.stdout)
    assert mine["curves"] == theirs["curves"] and mine["track"] == theirs["track"]


def test_options_override_an_editor_projects_settings(project, tmp_path):
    out = tmp_path / "out"
    r = batch(str(project), "-o", str(out), "--fps", "30", "--constraint", "0.5")
    assert r.returncode == 0, r.stderr
    doc = output(out, "take.vproj")
    assert doc["fps"] == 30 and doc["constraint"] == 0.5


def test_speaker_on_an_editor_project_fails_that_input_only(project, inputs, tmp_path):
    out = tmp_path / "out"
    r = batch(str(project), str(inputs / MFA_TWO), "-o", str(out), "--speaker", "anna")
    assert r.returncode == 1
    table = rows(r.stdout)
    assert table["take.vproj"][0] == "failed" and table[MFA_TWO][0] == "ok"
    failed = errors(r.stderr)
    assert len(failed) == 1 and str(project) in failed[0] and "no speakers" in failed[0], r.stderr


def test_an_editor_projects_missing_recording_is_reported_and_the_job_goes_on(tmp_path):
    from viseme_editor.visemes import BuildSettings

    audio = tmp_path / "take.wav"
    shutil.copy(ROOT / "resources" / "demo" / "demo.wav", audio)
    loaded = load_document(DATA / SINGLE, settings=BuildSettings(fps=25.0))
    path = tmp_path / "take.vproj"
    save_project(str(path), loaded.state, str(audio))
    audio.unlink()
    r = batch(str(path), "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    assert rows(r.stdout)["take.vproj"][0] == "ok"
    assert any(str(path) in line and "recording" in line and "missing; solved without it" in line
               for line in r.stderr.splitlines()), r.stderr
