"""``--format pgo``: a Papagayo project that Papagayo-NG's reader takes and that reads back, through
our own Papagayo importer, as the same track, words and frame rate."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from viseme_editor import pipeline
from viseme_editor.io.alignment import read_alignment
from viseme_editor.io.alignment.papagayo import read_pgo
from viseme_editor.io.export import EXPORTERS, ExportData, Interval, export, render
from viseme_editor.visemes import BuildSettings, load_viseme_set

from qt_conftest import *  # noqa: F401,F403 - fixtures (assembled_editor, prompter)

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "alignments"
PGO = DATA / "papagayo_my_name_is_not_baldy.pgo"
TEXTGRID = DATA / "mfa_my_name_is_not_baldy.TextGrid"


def papagayo_ng_open(text: str) -> dict:
    """What Papagayo-NG's LipsyncDoc.open reads, the way it reads it: one readline per value,
    int() on numbers, str.split() on word and phoneme lines (so a word is one token)."""
    lines = iter(text.splitlines(keepends=True))
    nxt = lambda: next(lines)  # noqa: E731
    nxt()  # header
    doc = {"sound": nxt().strip(), "fps": int(nxt()), "duration": int(nxt()), "voices": []}
    for _ in range(int(nxt())):
        voice = {"name": nxt().strip(), "text": nxt().strip().replace("|", "\n"), "words": []}
        for _ in range(int(nxt())):
            nxt(), int(nxt()), int(nxt())
            for _ in range(int(nxt())):
                fields = nxt().split()
                word = {"text": fields[0], "start": int(fields[1]), "end": int(fields[2]), "phonemes": []}
                for _ in range(int(fields[3])):
                    frame, label = nxt().split()
                    word["phonemes"].append((int(frame), label))
                voice["words"].append(word)
        doc["voices"].append(voice)
    assert next(lines, None) is None  # nothing left over
    return doc


def solved(path: Path, fps: float) -> ExportData:
    return ExportData.from_pipeline(pipeline.run(path, settings=BuildSettings(fps=fps)))


def test_a_papagayo_file_makes_the_round_trip_unchanged(tmp_path):
    original = read_alignment(PGO)
    out = tmp_path / "back.pgo"
    export(solved(PGO, 24.0), "pgo", out)
    back = read_pgo(out)
    assert back.label_set == original.label_set == "preston_blair"
    assert [(p.label, round(p.start * 24), round(p.end * 24)) for p in back.phones] == \
        [(p.label, round(p.start * 24), round(p.end * 24)) for p in original.phones]
    assert [(w.text, w.start, w.end) for w in back.words] == [(w.text, w.start, w.end) for w in original.words]
    # Papagayo-NG's own reading: one voice, its words and phoneme keys, 24 fps
    doc = papagayo_ng_open(out.read_text())
    assert doc["fps"] == 24 and len(doc["voices"]) == 1
    assert [w["text"] for w in doc["voices"][0]["words"]] == ["my", "name", "is", "not", "baldy"]
    assert doc["voices"][0]["words"][0]["phonemes"] == [(6, "MBP"), (7, "AI")]


@pytest.mark.parametrize("fps", [24.0, 30.0])
def test_an_arpabet_track_round_trips_as_its_preston_blair_drawings(tmp_path, fps):
    data = solved(TEXTGRID, fps)
    out = tmp_path / "line.pgo"
    export(data, "pgo", out)
    back = read_pgo(out)
    papagayo_ng_open(out.read_text())
    vs = load_viseme_set()
    spoken = [p for p in data.phones if vs.viseme_for(p.text).name != "sil"]
    expected = {"M": "MBP", "AY1": "AI", "N": "etc", "EY1": "E", "IH1": "E", "Z": "etc", "AA1": "AI",
                "T": "etc", "B": "MBP", "AO1": "O", "L": "L", "D": "etc", "IY0": "E"}
    got = [p for p in back.phones if p.label != "rest"]
    assert [p.label for p in got] == [expected[p.text] for p in spoken]
    # the same frames: every phone starts on its frame, the words are the track's, frame-rounded
    assert [round(p.start * fps) for p in got] == [round(p.start * fps) for p in spoken]
    assert [(w.text, round(w.start * fps)) for w in back.words] == [(w.text, round(w.start * fps)) for w in data.words]
    assert all(abs(b.end - w.end) <= 1 / fps + 1e-9 for b, w in zip(back.words, data.words))


def test_closures_and_lip_tucks_keep_their_drawings_and_crowded_phones_get_a_frame_each(tmp_path):
    vs = load_viseme_set()
    names = vs.parameter_names
    traj = np.zeros((20, len(names)))
    phones = (Interval(0.0, 0.10, "sil"), Interval(0.10, 0.12, "B"), Interval(0.12, 0.13, "AH0"),
              Interval(0.13, 0.20, "V"), Interval(0.20, 0.30, "W"), Interval(0.30, 0.6, "sil"))
    words = (Interval(0.10, 0.30, "of-what"),)
    data = ExportData(trajectory=traj, fps=10.0, parameter_names=names, phones=phones, words=words, viseme_set=vs)
    doc = papagayo_ng_open(render(data, "pgo"))
    word = doc["voices"][0]["words"][0]
    assert [label for _, label in word["phonemes"]] == ["MBP", "E", "FV", "WQ"]  # AH0: the nearest drawing
    frames = [f for f, _ in word["phonemes"]]
    assert frames == sorted(set(frames)) and frames[0] == 1  # one phoneme per frame, in order
    assert doc["fps"] == 10


def test_the_command_line_writes_pgo(tmp_path):
    out = tmp_path / "line.pgo"
    r = subprocess.run([sys.executable, "-m", "viseme_editor.cli", str(TEXTGRID), "--format", "pgo", "--fps", "24",
                        "-o", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert read_pgo(out).words[0].text == "my"


def test_the_editors_export_offers_pgo_and_writes_the_demo_track(assembled_editor, prompter, tmp_path):
    from viseme_editor.app import export_curves

    out = tmp_path / "demo.pgo"
    prompter.answer("item", "pgo: " + EXPORTERS["pgo"].description)
    prompter.answer("save_path", str(out))
    assert export_curves(assembled_editor) == str(out)
    back = read_pgo(out)
    doc = assembled_editor.document
    fps = round(doc.settings.fps)
    assert papagayo_ng_open(out.read_text())["fps"] == fps
    assert [w.text for w in back.words] == [w.text for w in doc.words]
    spoken = [k for k in doc.track if load_viseme_set().viseme_for(k.label).name != "sil"]
    assert len([p for p in back.phones if p.label != "rest"]) == len(spoken)


def test_a_rhubarb_track_is_drawn_by_its_own_shapes_not_read_as_arpabet(tmp_path):
    # Rhubarb's B is a slightly open mouth with clenched teeth, D wide open, F rounded: as ARPAbet
    # letters they would be a closure (MBP), a D (etc) and a labiodental (FV)
    src = tmp_path / "line.tsv"
    src.write_text("0.00\tX\n0.20\tB\n0.50\tD\n0.90\tF\n1.20\tX\n")
    data = solved(src, 30.0)
    assert data.label_set == "rhubarb"
    out = tmp_path / "line.pgo"
    export(data, "pgo", out)
    phonemes = [label for w in papagayo_ng_open(out.read_text())["voices"][0]["words"] for _, label in w["phonemes"]]
    assert phonemes == ["etc", "AI", "U"]
    assert "MBP" not in phonemes and "FV" not in phonemes
