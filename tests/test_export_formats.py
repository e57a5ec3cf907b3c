"""The exporters of viseme_editor.io.export on real solved curves (a real alignment file) and on
poses built from the viseme set, checked by reading the files back."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np
import pytest

from viseme_editor import pipeline
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment
from viseme_editor.io.alignment.textgrid import read_textgrid
from viseme_editor.io.export import EXPORTERS, ExportData, export, nearest_shapes, render
from viseme_editor.io.export import arkit_csv
from viseme_editor.io.export.shapes import frame_allowed
from viseme_editor.visemes import load_viseme_set

DATA = Path(__file__).parent / "data" / "alignments"
SRC = DATA / "mfa_my_name_is_not_baldy.TextGrid"


@pytest.fixture(scope="module")
def run():
    return pipeline.run(SRC)


@pytest.fixture(scope="module")
def data(run):
    return ExportData.from_pipeline(run)


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


def posed(vs, visemes_per_frame, fps=30.0):
    """ExportData whose frames are exactly the means of the given visemes."""
    names = vs.parameter_names
    traj = np.array([[vs.visemes[v].mean[p] for p in names] for v in visemes_per_frame])
    return ExportData(trajectory=traj, fps=fps, parameter_names=names, viseme_set=vs)


def test_registry_has_every_format():
    assert set(EXPORTERS) == {"csv", "json", "arkit-csv", "moho-dat", "rhubarb-json", "textgrid", "keys-json", "pgo"}


# ----------------------------------------------------------------------------- arkit-csv


def test_arkit_csv_has_the_live_link_face_columns_and_mapped_values(data):
    rows = list(csv.reader(io.StringIO(render(data, "arkit-csv"))))
    header = rows[0]
    assert len(header) == 2 + 52 + 9
    assert header[:2] == ["Timecode", "BlendShapeCount"]
    assert header[2] == "EyeBlinkLeft" and header[-1] == "RightEyeRoll" and header[-9] == "HeadYaw"
    assert header.index("JawOpen") == 19 and header.index("TongueOut") == 53
    assert header[20:23] == ["MouthClose", "MouthFunnel", "MouthPucker"]
    assert len(rows) == 1 + data.n_frames
    assert all(r[1] == "61" and len(r) == len(header) for r in rows[1:])
    assert rows[1][0] == "00:00:00:00.000" and rows[32][0] == "00:00:01:01.000"
    col = {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(header) if i >= 2}
    jaw, lips = data.curve("jaw_open"), data.curve("lip_aperture")
    np.testing.assert_allclose(col["JawOpen"], np.clip(jaw, 0, 1), atol=1e-6)
    np.testing.assert_allclose(col["MouthClose"], np.clip(jaw - lips, 0, 1), atol=1e-6)
    assert col["JawOpen"].max() > 0.3  # the line opens the jaw
    for name in ("EyeBlinkLeft", "BrowInnerUp", "CheekPuff", "HeadYaw", "LeftEyePitch"):
        assert not col[name].any(), name
    assert all(((v >= 0) & (v <= 1)).all() for k, v in col.items() if k in arkit_csv.BLENDSHAPES)


def test_arkit_timecode_at_24_fps():
    assert arkit_csv.timecode(25, 24.0) == "00:00:01:01.000"
    assert arkit_csv.timecode(24 * 3661, 24.0) == "01:01:01:00.000"


def test_arkit_user_mapping_changes_a_column_and_a_bad_one_names_the_file(data, tmp_path):
    m = tmp_path / "mine.json"
    m.write_text(json.dumps({"blendshapes": {"JawOpen": {"weights": {"jaw_open": 0.5}}}}))
    rows = list(csv.reader(io.StringIO(render(data, "arkit-csv", arkit_mapping=str(m)))))
    jaw = np.array([float(r[19]) for r in rows[1:]])
    np.testing.assert_allclose(jaw, np.clip(0.5 * data.curve("jaw_open"), 0, 1), atol=1e-6)
    assert not any(float(r[20]) for r in rows[1:])  # MouthClose is no longer mapped
    m.write_text(json.dumps({"blendshapes": {"JawOpenWide": {"weights": {"jaw_open": 1}}}}))
    with pytest.raises(InputError, match="mine.json.*JawOpenWide"):
        render(data, "arkit-csv", arkit_mapping=str(m))
    m.write_text(json.dumps({"blendshapes": {"JawOpen": {"weights": {"chin": 1}}}}))
    with pytest.raises(ValueError, match="chin"):
        render(data, "arkit-csv", arkit_mapping=str(m))


def test_bundled_arkit_mapping_is_valid_and_uses_known_parameters(vs):
    mapping = arkit_csv.load_mapping()
    assert "JawOpen" in mapping and "MouthPucker" in mapping
    for name, (_, weights) in mapping.items():
        assert set(weights) <= set(vs.parameter_names), name


# ----------------------------------------------------------------------------- nearest shapes, moho, rhubarb


def moho_cues(text):
    lines = text.splitlines()
    assert lines[0] == "MohoSwitch1"
    return [(int(a), b) for a, b in (line.split() for line in lines[1:])]


def test_moho_chooses_the_drawing_of_the_solved_pose(vs):
    d = posed(vs, ["sil"] * 4 + ["AA"] * 6 + ["M"] * 5 + ["UW"] * 5 + ["F"] * 4)
    cues = moho_cues(render(d, "moho-dat", shapes="preston_blair"))
    assert cues == [(1, "rest"), (5, "AI"), (11, "MBP"), (16, "U"), (21, "FV")]
    cues = moho_cues(render(d, "moho-dat", shapes="rhubarb"))
    assert cues == [(1, "X"), (5, "D"), (11, "A"), (16, "F"), (21, "G")]


def test_shape_follows_the_pose_not_the_label(vs):
    # an M whose lips did not close (the solver could not reach it) is not drawn closed
    names = vs.parameter_names
    m = dict(vs.visemes["M"].mean)
    m["lip_aperture"], m["jaw_open"], m["lip_press"] = vs.visemes["AA"].mean["lip_aperture"], 0.6, 0.0
    traj = np.array([[m[p] for p in names]] * 3)
    d = ExportData(trajectory=traj, fps=30.0, parameter_names=names, viseme_set=vs)
    assert [c.shape for c in nearest_shapes(d, "preston_blair")] != ["MBP"]


def forced_breaks(d, shapes, cues, hold, on_twos):
    """The cues that break the hold or the twos rule although the frames' allowed drawings leave a way.

    A change between frames k-1 and k may break the rules only where no drawing is allowed on both
    (a closure edge); a run shorter than the hold only where its drawing is the only one allowed on
    one of its frames and its neighbours cannot take that frame either."""
    names, allowed = frame_allowed(d, shapes)
    bad = []
    for c in cues[1:]:
        k = c.first
        if on_twos and k % 2 == 1 and (allowed[k - 1] & allowed[k]).any():
            bad.append(("twos", c))
    for i, c in enumerate(cues):
        if c.frames >= hold or len(cues) == 1:
            continue
        s = names.index(c.shape)
        neighbours = [names.index(cues[j].shape) for j in (i - 1, i + 1) if 0 <= j < len(cues)]
        pinned = any(not allowed[f, n] for f in range(c.first, c.last + 1) for n in neighbours)
        if not pinned:
            bad.append(("hold", c))
    return bad


def test_min_hold_and_on_twos(vs):
    d = posed(vs, ["sil"] * 5 + ["AA"] * 1 + ["sil"] * 2 + ["M"] * 6 + ["UW"] * 7)
    one = nearest_shapes(d, "preston_blair")
    assert [c.shape for c in one] == ["rest", "AI", "rest", "MBP", "U"]
    held = nearest_shapes(d, "preston_blair", min_hold=3)
    # the one wide-open AA frame keeps an open drawing (a closed one must never cover it): it is the
    # only run shorter than the hold
    assert [c.shape for c in held if c.frames < 3] == ["AI"]
    assert forced_breaks(d, "preston_blair", held, 3, False) == []
    assert held[0].first == 0 and held[-1].last == d.n_frames - 1
    assert all(a.last + 1 == b.first for a, b in zip(held, held[1:]))
    twos = moho_cues(render(d, "moho-dat", on_twos=True))
    # 1-based frames 1, 3, 5 ... except where the lips open or close between a pair's frames
    assert [f for f, _ in twos if f % 2 == 0] == [6]
    with pytest.raises(ValueError, match="min_hold"):
        nearest_shapes(d, "rhubarb", min_hold=0)
    with pytest.raises(ValueError, match="shapes"):
        nearest_shapes(d, "disney")


def test_moho_on_real_curves_with_hold_and_twos(data):
    text = render(data, "moho-dat", shapes="rhubarb", min_hold=3, on_twos=True)
    cues = moho_cues(text)
    assert cues[0][0] == 1
    held = nearest_shapes(data, "rhubarb", min_hold=3, on_twos=True)
    assert [(c.first + 1, c.shape) for c in held] == cues
    assert forced_breaks(data, "rhubarb", held, 4, True) == []  # 3 rounded up to a pair
    # a drawing changes on an even (1-based) frame only where the lips close or open
    closed = {"A", "X"}
    assert all(cues[i - 1][1] in closed or s in closed for i, (f, s) in enumerate(cues) if f % 2 == 0)
    assert {s for _, s in cues} <= set("ABCDEFGHX") and "A" in {s for _, s in cues}  # M of "my", "name"


def test_rhubarb_json_reads_back_with_our_reader(data, tmp_path):
    out = tmp_path / "cues.json"
    export(data, "rhubarb-json", out)
    doc = json.loads(out.read_text())
    cues = doc["mouthCues"]
    assert cues[0]["start"] == 0 and cues[-1]["end"] == pytest.approx(data.duration, abs=1e-3)
    assert all(a["end"] == b["start"] for a, b in zip(cues, cues[1:]))
    assert doc["metadata"]["duration"] == pytest.approx(data.duration, abs=1e-3)
    back = read_alignment(out)
    assert back.label_set == "rhubarb"
    assert [p.label for p in back.phones] == [c["value"] for c in cues]


# ----------------------------------------------------------------------------- textgrid


def test_textgrid_reads_back_as_the_same_track(run, data, tmp_path):
    out = tmp_path / "line.TextGrid"
    export(data, "textgrid", out)
    back = read_textgrid(out)
    end = run.alignment.phones[-1].end
    # the grid spans the whole clip and the whole track (without audio the clip's last frame can lie
    # up to a frame before the last phone's end: floor(duration x fps) + 1 frames)
    assert back.phones[-1].end == pytest.approx(max(data.duration, end), abs=1e-6)
    extra = [p for p in back.phones if p.start >= end - 1e-9]  # the clip's padding after the last phone
    assert all(p.label == "sil" for p in extra)
    phones = [p for p in back.phones if p.start < end - 1e-9]
    assert [p.label for p in phones] == [p.label for p in run.alignment.phones]
    for a, b in zip(phones, run.alignment.phones):
        assert a.start == pytest.approx(b.start, abs=1e-6) and a.end == pytest.approx(b.end, abs=1e-6)
    assert [w.text for w in back.words] == [w.text for w in run.alignment.words]
    assert 'name = "phones"' in out.read_text() and 'name = "words"' in out.read_text()


def test_textgrid_doubles_quotes_and_fills_gaps(vs, tmp_path):
    from viseme_editor.io.export import Interval

    d = ExportData(trajectory=np.zeros((31, len(vs.parameter_names))), fps=30.0, parameter_names=vs.parameter_names,
                   phones=(Interval(0.2, 0.4, "M"), Interval(0.6, 0.8, "AA1")),
                   words=(Interval(0.2, 0.8, 'say "ma"'),))
    out = tmp_path / "q.TextGrid"
    export(d, "textgrid", out)
    text = out.read_text()
    assert 'text = "say ""ma"""' in text
    back = read_textgrid(out)
    assert [p.label for p in back.phones] == ["sil", "M", "sil", "AA1", "sil"]  # gaps are silences
    assert [(p.start, p.end) for p in back.phones][1:4] == [(0.2, 0.4), (0.4, 0.6), (0.6, 0.8)]
    assert back.words[0].text == 'say "ma"'


# ----------------------------------------------------------------------------- keys-json


def bezier_eval(keys, n_frames):
    """Evaluate the keys as Blender would: cubic Bezier through the handles (x linear in the parameter)."""
    out = np.empty(n_frames)
    for a, b in zip(keys, keys[1:]):
        p0, p1, p2, p3 = a["value"], a["handle_right"][1], b["handle_left"][1], b["value"]
        for f in range(a["frame"], b["frame"] + 1):
            t = (f - a["frame"]) / (b["frame"] - a["frame"])
            out[f] = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t * t * p2 + t ** 3 * p3
    return out


@pytest.mark.parametrize("tol", [0.02, 0.002])
def test_keys_reproduce_the_curve_within_the_tolerance(data, tol):
    doc = json.loads(render(data, "keys-json", tolerance=tol))
    assert doc["format"] == "viseme-editor-keys" and doc["fps"] == data.fps and doc["tolerance"] == tol
    for name in data.parameter_names:
        keys = doc["parameters"][name]
        assert keys[0]["frame"] == 0 and keys[-1]["frame"] == data.n_frames - 1
        y = data.curve(name)
        err = np.abs(bezier_eval(keys, data.n_frames) - y).max()
        assert err <= tol + 1e-9, (name, err)
        for k in keys:
            assert k["time"] == pytest.approx(k["frame"] / data.fps)
            assert k["handle_right"][0] > k["frame"] > k["handle_left"][0]


def test_a_looser_tolerance_gives_fewer_keys(data):
    def count(tol):
        doc = json.loads(render(data, "keys-json", tolerance=tol))
        return sum(len(v) for v in doc["parameters"].values())

    loose, tight = count(0.05), count(0.001)
    assert loose < tight
    assert loose < 0.5 * data.n_frames * len(data.parameter_names)  # sparse
    with pytest.raises(ValueError, match="tolerance"):
        render(data, "keys-json", tolerance=0)


# ----------------------------------------------------------------------------- atomic writes


def test_unwritable_paths_give_an_error_naming_them_and_leave_no_file(data, tmp_path):
    missing = tmp_path / "no" / "x.dat"
    with pytest.raises(InputError, match=str(missing.parent)):
        export(data, "moho-dat", missing)
    with pytest.raises(InputError, match="is a folder"):
        export(data, "moho-dat", tmp_path)
    old = tmp_path / "old.csv"
    old.write_text("keep me")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(InputError, match="bad.json"):
        export(data, "arkit-csv", old, arkit_mapping=str(bad))
    assert old.read_text() == "keep me"
    assert sorted(os.listdir(tmp_path)) == ["bad.json", "old.csv"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder(data, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(InputError, match="cannot write"):
            export(data, "textgrid", ro / "x.TextGrid")
    finally:
        ro.chmod(0o700)


def test_curves_csv_and_json_exporters_write_every_frame():
    import json as _json

    import numpy as np

    from viseme_editor.io.export import EXPORTERS, ExportData, Interval

    traj = np.array([[0.1, 0.5], [0.2, 0.4], [0.3, 0.35]])
    data = ExportData(trajectory=traj, fps=24.0, parameter_names=("jaw_open", "lip_width"),
                      phones=(Interval(0.0, 0.05, "M"), Interval(0.05, 0.0833, "AA1")))
    rows = EXPORTERS["csv"].render(data).splitlines()
    assert rows[0] == "frame,time,jaw_open,lip_width"
    assert rows[2] == "1,0.041667,0.200000,0.400000" and len(rows) == 4
    doc = _json.loads(EXPORTERS["json"].render(data))
    assert doc["n_frames"] == 3 and doc["curves"]["lip_width"] == [0.5, 0.4, 0.35]
    assert [p["phoneme"] for p in doc["track"]] == ["M", "AA1"]
