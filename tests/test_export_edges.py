"""Edges of the exporters: no zero-length Rhubarb cue at the clip's end, and a Papagayo project
written back from a Papagayo input keeps its sound path and its phrase and word end frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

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
