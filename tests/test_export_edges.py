"""Edges of the exporters: no zero-length Rhubarb cue at the clip's end, and a Papagayo project
written back from a Papagayo input keeps its sound path and its phrase and word end frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from viseme_editor.cli import main
from viseme_editor.io.alignment import read_alignment
from viseme_editor.io.export import ExportData, render
from viseme_editor.visemes import load_viseme_set

DATA = Path(__file__).parent / "data" / "alignments"


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


def posed(vs, visemes_per_frame, fps):
    names = vs.parameter_names
    traj = np.array([[vs.visemes[v].mean[p] for p in names] for v in visemes_per_frame])
    return ExportData(trajectory=traj, fps=fps, parameter_names=names, viseme_set=vs)


# ----------------------------------------------------------------------------- rhubarb-json


def test_rhubarb_json_has_no_zero_length_cue_when_the_last_frame_changes_shape(vs, tmp_path):
    # 1.5 s at 24 fps: frames 0..36, the last one (a closed M after an open AA) starts at the clip's end
    d = posed(vs, ["sil"] * 6 + ["AA"] * 30 + ["M"], fps=24.0)
    assert d.duration == 1.5
    doc = json.loads(render(d, "rhubarb-json"))
    cues = doc["mouthCues"]
    assert all(c["end"] > c["start"] for c in cues)
    assert cues[0]["start"] == 0 and cues[-1]["end"] == 1.5 == doc["metadata"]["duration"]
    assert all(a["end"] == b["start"] for a, b in zip(cues, cues[1:]))
    assert [c["value"] for c in cues] == ["X", "D"]
    out = tmp_path / "cues.json"
    out.write_text(json.dumps(doc))
    assert read_alignment(out).phones[-1].end == 1.5


def test_rhubarb_json_of_a_single_frame_keeps_its_one_cue(vs):
    cues = json.loads(render(posed(vs, ["sil"], fps=24.0), "rhubarb-json"))["mouthCues"]
    assert cues == [{"start": 0.0, "end": 0.0, "value": "X"}]


# ----------------------------------------------------------------------------- pgo round trip

PGO = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text()
# as Papagayo lets one write them: "my" ends on the frame "name" starts, the phrase ends after "baldy"
EDITED = PGO.replace("my 6 10 2", "my 6 11 2").replace("\t\t39\n", "\t\t42\n")


def _project_with_recording(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    sf.write(folder / "baldy.wav", np.zeros(16000 * 45 // 24), 16000)  # 45 frames at 24 fps
    project = folder / "baldy.pgo"
    project.write_text(text)
    return project


@pytest.mark.parametrize("text", [PGO, EDITED], ids=["sample", "touching-words-long-phrase"])
def test_pgo_round_trip_keeps_the_sound_path_and_the_frames(tmp_path, text):
    project = _project_with_recording(tmp_path / "project", text)
    beside = tmp_path / "project" / "again.pgo"
    assert main([str(project), "--format", "pgo", "-o", str(beside)]) == 0
    assert beside.read_text() == text  # as Papagayo saves it: the recording's bare name beside it
    elsewhere = tmp_path / "out" / "again.pgo"
    elsewhere.parent.mkdir()
    assert main([str(project), "--format", "pgo", "-o", str(elsewhere)]) == 0
    lines = elsewhere.read_text().splitlines()
    assert lines[1] == str(Path("..") / "project" / "baldy.wav")  # relative to the project written
    assert read_alignment(elsewhere).audio_path == str(tmp_path / "project" / "baldy.wav")


def test_pgo_export_of_moved_words_does_not_take_the_source_frames(tmp_path):
    from viseme_editor import pipeline
    from viseme_editor.io.export import Interval

    project = _project_with_recording(tmp_path / "project", EDITED)
    data = ExportData.from_pipeline(pipeline.run(project))
    later = 0.5  # 12 frames at 24 fps
    moved = ExportData(trajectory=data.trajectory, fps=24.0, parameter_names=data.parameter_names,
                       phones=tuple(Interval(p.start + later, p.end + later, p.text) for p in data.phones),
                       words=tuple(Interval(w.start + later, w.end + later, w.text) for w in data.words),
                       viseme_set=data.viseme_set, source=data.source, sound_file=data.sound_file)
    lines = [ln.strip() for ln in render(moved, "pgo").splitlines()]
    words = [ln.split() for ln in lines[12:] if len(ln.split()) == 4]
    assert [w[0] for w in words] == ["my", "name", "is", "not", "baldy"]
    assert words[0][1:3] == ["18", "22"]  # "my" no longer touches "name": its end is its own
    assert lines[9:11] == [words[0][1], words[-1][2]]  # the phrase spans the moved words
