"""One path from an input to the solver problem: the editor's document (File > Open through the
Session, then the solve engine) and `viseme-solve` (a real subprocess) give the same frames and the
same curves for the same input, with and without its recording, for files of several formats and
for alignments with gaps; and both take the same files for audio."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import solver
from qt_conftest import *  # noqa: F401,F403 - fixtures

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "resources" / "demo"
ALIGNMENT = DEMO / "demo_alignment.csv"
RECORDING = DEMO / "demo.wav"
DATA = ROOT / "tests" / "data" / "alignments"
FORMATS = [DATA / "mfa_my_name_is_not_baldy.TextGrid", DATA / "htk_my_name_is_not_baldy.lab",
           DATA / "papagayo_my_name_is_not_baldy.pgo", DATA / "rhubarb_my_name_is_not_baldy.tsv"]
# 0.1 s before the first phone and a pause of 0.2 s between words (no phone: silence keys), a 70 ms
# gap (no key), and silence up to the recording's end
GAPPED = ("start,end,phoneme,word\n0.10,0.18,M,my\n0.18,0.30,AY1,my\n0.50,0.56,N,name\n0.56,0.64,EY1,name\n"
          "0.64,0.72,M,name\n0.79,0.85,UW1,moo\n0.85,0.95,B,moo\n0.95,1.05,AA1,moo\n")


@pytest.fixture
def session(qapp, isolated_settings, prompter):
    from viseme_editor.model.document import Document
    from viseme_editor.services.session import Session

    return Session(Document(), prompter)


def cli_json(*args) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "viseme_editor.cli", *map(str, args), "--format", "json"],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def editor_curves(session) -> tuple[np.ndarray, list[str]]:
    """What the editor's solve engine computes for the open document."""
    from viseme_editor.services.solve.engine import SolveEngine

    doc = session.document
    problem = SolveEngine().problem(doc.state, doc.audio_duration)
    result = solver.solve(problem)
    assert result.status in (solver.OPTIMAL, solver.RELAXED)
    return result.trajectory, list(result.parameter_names)


def assert_same_curves(session, doc_json: dict) -> None:
    trajectory, names = editor_curves(session)
    assert trajectory.shape[0] == doc_json["n_frames"]
    assert names == doc_json["parameters"]
    for j, name in enumerate(names):
        np.testing.assert_allclose(trajectory[:, j], doc_json["curves"][name], rtol=0, atol=1e-9, err_msg=name)


def test_demo_alignment_with_its_recording(session, prompter):
    assert session.open_alignment(str(ALIGNMENT), audio_path=str(RECORDING)), prompter.errors
    out = cli_json(ALIGNMENT, "--audio", RECORDING)
    assert_same_curves(session, out)
    # the track the CLI reports is the document's: one entry per key, at the key's instant
    keys = session.document.track
    assert [(e["phoneme"], e["time"]) for e in out["track"]] == [(k.label, k.time) for k in keys]


def test_demo_alignment_without_audio_keeps_the_alignments_end(session, prompter):
    prompter.answer("open_path", None)  # no recording for it
    assert session.open_path(str(ALIGNMENT)), prompter.errors
    assert session.document.audio is None
    out = cli_json(ALIGNMENT)
    assert out["n_frames"] == 54  # floor(1.786 s x 30 fps) + 1: the last phone's real end, no tail
    assert_same_curves(session, out)


def test_the_demo_is_the_cli_on_the_demo(session, prompter):
    assert session.open_demo(), prompter.errors
    assert_same_curves(session, cli_json(ALIGNMENT, "--audio", RECORDING))


@pytest.mark.parametrize("path", FORMATS, ids=[p.name for p in FORMATS])
def test_alignment_files_of_other_formats(session, prompter, path):
    prompter.answer("open_path", None)
    assert session.open_path(str(path)), prompter.errors
    assert_same_curves(session, cli_json(path))


@pytest.mark.parametrize("with_audio", [False, True])
def test_gaps_become_silence_keys_and_curves_still_agree(session, prompter, tmp_path, with_audio):
    path = tmp_path / "gapped.csv"
    path.write_text(GAPPED)
    args = (path, "--audio", RECORDING) if with_audio else (path,)
    assert session.open_alignment(str(path), audio_path=str(RECORDING) if with_audio else None,
                                  ask_audio=False), prompter.errors
    out = cli_json(*args)
    assert_same_curves(session, out)
    labels = [k.label for k in session.document.track]
    # the 0.1 s before the first phone and the pause (0.30-0.50) are silence keys; the 70 ms gap is
    # not; with the recording (1.786 s) the stretch after the last phone is one too
    assert labels[:4] == ["sil", "M", "AY1", "sil"] and labels.count("sil") == (3 if with_audio else 2)
    assert [e["phoneme"] for e in out["track"]] == labels


def test_a_saved_project_solves_like_the_alignment_it_came_from(session, prompter, tmp_path):
    from viseme_editor.pipeline.problem import build_document_problem

    assert session.open_alignment(str(ALIGNMENT), audio_path=str(RECORDING)), prompter.errors
    doc = session.document
    before = build_document_problem(doc.state, doc.viseme_set, doc.audio_duration)
    assert session.save_as(str(tmp_path / "demo.vproj")), prompter.errors
    assert session.open_path(str(tmp_path / "demo.vproj")), prompter.errors
    assert all(k.span is not None for k in doc.track)
    assert build_document_problem(doc.state, doc.viseme_set, doc.audio_duration) == before


def test_a_dragged_key_carries_its_phone_and_the_derived_problem_is_exact(session, prompter):
    from dataclasses import replace

    from viseme_editor.core import track as tr
    from viseme_editor.pipeline.problem import build_document_problem, moved_keys_problem

    assert session.open_alignment(str(ALIGNMENT), audio_path=str(RECORDING)), prompter.errors
    doc = session.document
    state, vs, dur = doc.state, doc.viseme_set, doc.audio_duration
    m = next(i for i, k in enumerate(state.track) if k.label == "M")
    moved = replace(state, track=tr.moved_to(state.track, state.track, [m], 0.01, doc.duration))
    key = moved.track[m]
    assert key.span == pytest.approx((state.track[m].span[0] + 0.01, state.track[m].span[1] + 0.01))
    problem = build_document_problem(state, vs, dur)
    full = build_document_problem(moved, vs, dur)
    release = [c.time for c in full.parameter("lip_aperture").velocity_constraints]
    assert key.span[1] in release  # the lips part at the moved phone's end
    for how in ("map", "rebuild"):
        derived = moved_keys_problem(state, problem, moved, vs, dur, constraints=how)
        assert derived is not None and derived[0] == full


# ----------------------------------------------------------------------------- one sniffer


def _write(path: Path, head: bytes) -> str:
    path.write_bytes(head + b"\0" * 64)
    return str(path)


@pytest.mark.parametrize("name, head, audio", [
    ("take.rf64", b"RF64\xff\xff\xff\xffWAVEds64", True),
    ("take.caf", b"caff\x00\x01\x00\x00desc", True),
    ("noext", b"RF64\xff\xff\xff\xffWAVEds64", True),
    ("take.wav", b"start,end,phoneme\n0,1,M\n", False),  # text whatever its extension
    ("take.txt", b"ID3\x04\x00\x00\x00\x00\x00\x00", True),
])
def test_the_editor_and_the_cli_take_the_same_files_for_audio(tmp_path, name, head, audio):
    from viseme_editor import pipeline
    from viseme_editor.io.audio import is_audio_file
    from viseme_editor.services import session as session_module

    path = _write(tmp_path / name, head)
    assert is_audio_file(path) is audio
    assert session_module._is_audio(path) is audio
    assert pipeline.is_audio_file(path) is audio
