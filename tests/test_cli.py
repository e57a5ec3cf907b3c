"""`viseme-solve` run as a user runs it: the installed console script (and `python -m viseme_editor.cli`)
in a subprocess, on the sample alignments of every format and on the demo recording with its transcript
(real forced alignment). Outputs are checked for structure and for values; every bad input must give a
non-zero exit, one line on stderr naming the file (or option) and no output file."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pty
import resource
import select
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

import solver
from viseme_editor.io.alignment import read_alignment
from viseme_editor.visemes import BuildSettings, build_problem, clip_frames, load_viseme_set, target_times
from viseme_editor.visemes.builder import SHAPE_LABEL_SETS

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "alignments"
SAMPLES = sorted(p for p in DATA.iterdir() if p.is_file())
DEMO = ROOT / "resources" / "demo"
SCRIPT = Path(sys.executable).with_name("viseme-solve")
REQUIRED = ["fps", "n_frames", "parameters", "curves", "track", "status"]
TRACK_KEYS = {"start", "end", "time", "phoneme", "viseme", "word"}
BILABIAL_VISEMES = {"P", "B", "M"}


def cli(*args, module: bool = False, cwd=None, timeout=120, **kw) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "viseme_editor.cli"] if module else [str(SCRIPT)]
    env = {k: v for k, v in os.environ.items() if k != "VISEME_SOLVE_DEBUG"}
    return subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          env=env, **kw)


def ok(proc: subprocess.CompletedProcess, *, stderr_empty: bool = True) -> None:
    assert proc.returncode == 0, proc.stderr
    if stderr_empty:  # stderr is not a terminal here: no progress, nothing extra
        assert proc.stderr == ""


def one_line_error(proc: subprocess.CompletedProcess, *names: str) -> str:
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and proc.stderr.endswith("\n"), proc.stderr
    line = lines[0]
    assert line.startswith("viseme-solve: error: "), line
    for name in names:
        assert str(name) in line, (name, line)
    assert proc.stdout == ""
    return line


def only_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


def check_json_structure(doc: dict) -> None:
    for key in REQUIRED:
        assert key in doc, key
    assert isinstance(doc["fps"], (int, float)) and doc["fps"] > 0
    n = doc["n_frames"]
    assert isinstance(n, int) and n >= 3
    assert isinstance(doc["parameters"], list) and doc["parameters"]
    assert list(doc["curves"]) == doc["parameters"]
    for name, values in doc["curves"].items():
        assert len(values) == n, name
        assert all(isinstance(v, float) and math.isfinite(v) for v in values), name
    for e in doc["track"]:
        assert TRACK_KEYS <= set(e), e
        assert e["start"] <= e["time"] <= e["end"] + 1e-9
        assert all(isinstance(e[k], str) for k in ("phoneme", "viseme", "word"))
    assert doc["status"] in ("optimal", "relaxed")


def at(doc: dict, name: str, t: float) -> float:
    times = np.arange(doc["n_frames"]) / doc["fps"]
    return float(np.interp(t, times, doc["curves"][name]))


# ----------------------------------------------------------------------------- alignment files


@pytest.mark.parametrize("path", SAMPLES, ids=[p.name for p in SAMPLES])
def test_every_sample_alignment_gives_curves_that_match_the_input(path, tmp_path, vs):
    out = tmp_path / "out.json"
    proc = cli(path, "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert only_files(tmp_path) == ["out.json"]  # no temporary file left beside it
    doc = json.loads(out.read_text())
    check_json_structure(doc)
    # stderr is not a terminal: nothing but the relaxed warning, and that only when relaxed
    missed = {m["index"] for m in doc["missed"]}
    al = read_alignment(path)
    # a file with several speakers says on stderr which were dropped, in one line of its own
    dropped = [line for line in proc.stderr.splitlines(True) if "(choose another with --speaker" in line]
    assert len(dropped) == (1 if al.dropped_speakers else 0)
    stderr = "".join(line for line in proc.stderr.splitlines(True) if line not in dropped)
    if doc["status"] == "optimal":
        assert stderr == "" and not missed
    else:
        assert missed and stderr.startswith("viseme-solve: warning: ") and stderr.count("\n") == 1
    settings = BuildSettings(fps=al.fps or 30.0)  # a Papagayo project is solved at its own frame rate
    assert doc["fps"] == (al.fps or 30.0) and doc["parameters"] == list(vs.parameter_names)
    assert doc["n_frames"] == clip_frames(al, settings)
    # the track is the input's phones, with the viseme each resolved to and the instant targeted
    assert len(doc["track"]) == len(al.phones)
    times = target_times(al, settings)
    for e, ph, t in zip(doc["track"], al.phones, times):
        assert (e["start"], e["end"], e["phoneme"], e["word"]) == (ph.start, ph.end, ph.label, ph.word)
        assert e["viseme"] == vs.viseme_for(ph.label, al.label_set).name
        assert e["time"] == pytest.approx(t, abs=1e-12)
        expected = ph.start if al.label_set in SHAPE_LABEL_SETS else ph.centre  # shapes are keyed at onset
        assert e["time"] == pytest.approx(min(expected, (doc["n_frames"] - 1) / doc["fps"]), abs=1e-12)
    # values: the solver's own curves for this track; lips closed at every bilabial (that the solver
    # did not report as missed); rest at both ends
    problem = build_problem(al, vs, settings)
    reference = solver.solve(problem)
    for j, name in enumerate(doc["parameters"]):
        np.testing.assert_allclose(doc["curves"][name], reference.trajectory[:, j], atol=1e-9)
    closures = [e for e in doc["track"] if e["viseme"] in BILABIAL_VISEMES]
    assert len(closures) >= (3 if "baldy" in path.name else 1)  # m(y), (na)me, b(aldy)
    for i, e in enumerate(doc["track"]):
        if e["viseme"] in BILABIAL_VISEMES and i not in missed:
            assert at(doc, "lip_aperture", e["time"]) <= 0.05, e
    assert len(missed) <= 2
    # rest at both ends where the clip has silence to rest in (every sample but the Papagayo ones,
    # whose phrase ends on its last shape: the curves end in motion there, see test_speech_edges.py)
    for spec, par in zip(vs.parameters, problem.parameters):
        if par.rest_start is not None:
            assert doc["curves"][spec.name][0] == pytest.approx(spec.rest, abs=1e-6)
        if par.rest_end is not None:
            assert doc["curves"][spec.name][-1] == pytest.approx(spec.rest, abs=1e-6)
    if "papagayo" not in path.name:
        assert all(par.rest_start is not None and par.rest_end is not None for par in problem.parameters)
    aa = [at(doc, "jaw_open", e["time"]) for e in doc["track"] if e["viseme"] == "AA"]
    iy = [at(doc, "jaw_open", e["time"]) for e in doc["track"] if e["viseme"] == "IY"]
    if aa and iy:
        assert min(aa) > max(iy) + 0.1


def read_csv_text(text: str):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], rows[1:]


def test_csv_output_has_a_frame_and_time_column_and_the_json_values(tmp_path):
    src = DATA / "mfa_my_name_is_not_baldy.TextGrid"
    ok(cli(src, "-o", tmp_path / "out.json"))
    doc = json.loads((tmp_path / "out.json").read_text())
    ok(cli(src, "--format", "csv", "-o", tmp_path / "explicit.txt"))
    ok(cli(src, "-o", tmp_path / "by_extension.csv"))  # .csv picks the format
    a = (tmp_path / "explicit.txt").read_text()
    assert a == (tmp_path / "by_extension.csv").read_text()
    header, rows = read_csv_text(a)
    assert header == ["frame", "time", *doc["parameters"]]
    assert len(rows) == doc["n_frames"]
    for k, row in enumerate(rows):
        assert len(row) == len(header)
        assert int(row[0]) == k
        assert float(row[1]) == pytest.approx(k / doc["fps"], abs=1e-6)
        for name, cell in zip(doc["parameters"], row[2:]):
            assert float(cell) == pytest.approx(doc["curves"][name][k], abs=1e-6)
    # to stdout as well
    proc = cli(src, "--format", "csv")
    ok(proc)
    assert proc.stdout == a


def test_json_to_stdout_with_python_dash_m(tmp_path):
    src = DATA / "simple_my_name_is_not_baldy.csv"
    proc = cli(src, module=True, cwd=tmp_path)
    ok(proc)
    assert only_files(tmp_path) == []
    doc = json.loads(proc.stdout)
    check_json_structure(doc)
    ok(cli(src, "-o", tmp_path / "same.json"))
    assert json.loads((tmp_path / "same.json").read_text()) == doc


@pytest.mark.parametrize("src", [DATA / "mfa_my_name_is_not_baldy.TextGrid", DEMO / "demo_alignment.csv"],
                         ids=["textgrid", "demo-csv"])
def test_fps_changes_the_number_of_frames(src, tmp_path):
    docs = {}
    for fps in (24, 30, 60):
        proc = cli(src, "--fps", fps)
        ok(proc)
        docs[fps] = doc = json.loads(proc.stdout)
        check_json_structure(doc)
        al = read_alignment(src)
        assert doc["fps"] == fps
        assert doc["n_frames"] == clip_frames(al, BuildSettings(fps=fps))
    assert docs[24]["n_frames"] < docs[30]["n_frames"] < docs[60]["n_frames"]
    # the same clip length at every rate, and the same track and target times
    for fps, doc in docs.items():
        assert (doc["n_frames"] - 1) / fps == pytest.approx((docs[30]["n_frames"] - 1) / 30, abs=1.0 / 24)
        assert doc["track"] == docs[30]["track"]
        for e in doc["track"]:
            if e["viseme"] in BILABIAL_VISEMES:
                assert at(doc, "lip_aperture", e["time"]) <= 0.05


def test_tighter_constraint_gives_smaller_peak_to_peak(tmp_path):
    src = DEMO / "demo_alignment.csv"
    ptp = {}
    for c in ("0", "0.5", "1", "2", "4"):
        proc = cli(src, "--constraint", c)
        ok(proc)
        doc = json.loads(proc.stdout)
        ptp[float(c)] = {name: float(np.ptp(v)) for name, v in doc["curves"].items()}
    # the jaw (the slowest articulator, the one the limits bind first) is damped at every step
    jaw = [ptp[c]["jaw_open"] for c in sorted(ptp)]
    assert all(a > b + 0.01 for a, b in zip(jaw, jaw[1:])), jaw
    # over all parameters: tighter is smaller (not at every small step for every parameter: a
    # tighter bound can move an overshoot, e.g. lip_aperture 1.334 at 0.5 -> 1.362 at 1)
    total = {c: sum(v.values()) for c, v in ptp.items()}
    assert total[0.0] > total[1.0] > total[4.0], total
    assert total[2.0] > total[4.0]
    for name in ptp[0.0]:
        # (lower_lip_tuck stays ~1e-4 here; lip_protrusion's AO rounding peaks at 0.63 at 4 vs 0.58 at
        # 0: four times slower lips start rounding late after the T of "not", now on its closure at
        # 0.878 s, and overshoot the rounding target of "baldy" by 0.05 on the way)
        assert ptp[4.0][name] <= ptp[0.0][name] + 0.06, name


def test_user_copy_of_the_viseme_set_changes_a_mean(tmp_path, vs):
    src = DEMO / "demo_alignment.csv"
    doc = json.loads((Path(vs.source)).read_text())
    doc["visemes"]["AA"]["parameters"]["jaw_open"]["mean"] = 0.5
    user = tmp_path / "my_set.json"
    user.write_text(json.dumps(doc))
    # constraint 0: no limits, the curve meets every target exactly, so the mean shows as it is
    base = cli(src, "--constraint", "0")
    mine = cli(src, "--constraint", "0", "--visemes", user)
    ok(base)
    ok(mine)
    b, m = json.loads(base.stdout), json.loads(mine.stdout)
    aa = [e["time"] for e in b["track"] if e["viseme"] == "AA"]
    assert aa
    rest = vs.parameter("jaw_open").rest
    for t in aa:  # AA1: primary stress scales the distance from rest by 1.1
        assert at(b, "jaw_open", t) == pytest.approx(rest + (0.8 - rest) * 1.1, abs=2e-3)
        assert at(m, "jaw_open", t) == pytest.approx(rest + (0.5 - rest) * 1.1, abs=2e-3)
    # elsewhere far from the AA the curves agree
    far = [e["time"] for e in b["track"] if e["viseme"] == "M"][:1]
    assert far and at(b, "jaw_open", far[0]) == pytest.approx(at(m, "jaw_open", far[0]), abs=0.05)


RELAXED_CSV = """start,end,phoneme
0.00,0.20,sil
0.20,0.24,AA1
0.24,0.28,M
0.28,0.32,AA1
0.32,0.36,M
0.36,0.40,AA1
0.40,0.44,P
0.44,0.48,IY1
0.48,0.70,sil
"""


def test_relaxed_status_is_success_with_a_warning_naming_the_missed_visemes(tmp_path):
    # an open AA and a closed M every 40 ms: the lips cannot move that fast
    src = tmp_path / "too_fast.csv"
    src.write_text(RELAXED_CSV)
    out = tmp_path / "out.json"
    proc = cli(src, "-o", out)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    check_json_structure(doc)
    assert doc["status"] == "relaxed"
    assert doc["missed"] and doc["violations"]
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("viseme-solve: warning: "), proc.stderr
    for m in doc["missed"]:
        assert f"{m['phoneme']} ({m['viseme']}) at {m['time']:.3f} s" in lines[0]
        assert doc["track"][m["index"]]["phoneme"] == m["phoneme"]
    assert {m["viseme"] for m in doc["missed"]} <= {"AA", "M", "P", "IY"}


def test_audio_input_with_its_recording_sets_the_clip(tmp_path):
    proc = cli(DEMO / "demo_alignment.csv", "--audio", DEMO / "demo.wav")
    ok(proc)
    doc = json.loads(proc.stdout)
    duration = sf.info(DEMO / "demo.wav").duration
    assert doc["n_frames"] == math.floor(duration * doc["fps"]) + 1  # the recording, no more


# ----------------------------------------------------------------------------- audio + transcript


def demo_rows():
    with open(DEMO / "demo_alignment.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_demo_audio_with_transcript_is_force_aligned(tmp_path):
    out = tmp_path / "demo.json"
    proc = cli(DEMO / "demo.wav", "--text-file", DEMO / "demo.txt", "-o", out)
    ok(proc)
    doc = json.loads(out.read_text())
    check_json_structure(doc)
    assert doc["status"] == "optimal" and doc["source"] == "pocketsphinx"
    rows = demo_rows()
    # the same phones as the aligner's shipped result for this recording
    assert [(e["phoneme"], e["word"]) for e in doc["track"]] == [(r["phoneme"], r["word"]) for r in rows]
    for e, r in zip(doc["track"], rows):
        assert abs(e["start"] - float(r["start"])) < 0.0015 and abs(e["end"] - float(r["end"])) < 0.0015
        assert e["time"] == pytest.approx(0.5 * (e["start"] + e["end"]), abs=1e-9)
    words = [e["word"] for e in doc["track"] if e["word"]]
    assert list(dict.fromkeys(words)) == (DEMO / "demo.txt").read_text().split()
    duration = sf.info(DEMO / "demo.wav").duration
    assert doc["n_frames"] == math.floor(duration * 30 + 1e-9) + 1
    for e in doc["track"]:
        if e["viseme"] in BILABIAL_VISEMES:
            assert at(doc, "lip_aperture", e["time"]) <= 0.05
    assert any("baldy" in n for n in doc["notes"])  # the g2p guess is in the notes, not on stderr
    # --text gives the same result
    again = cli(DEMO / "demo.wav", "--text", "my name is not baldy")
    ok(again)
    assert json.loads(again.stdout)["curves"] == doc["curves"]


def test_distribute_times_the_transcript_without_the_aligner(tmp_path):
    proc = cli(DEMO / "demo.wav", "--text", "my name is not baldy", "--distribute")
    ok(proc)
    doc = json.loads(proc.stdout)
    check_json_structure(doc)
    assert doc["source"] == "distribute"
    assert [e["phoneme"] for e in doc["track"] if e["phoneme"] != "sil"] == [
        r["phoneme"] for r in demo_rows() if r["phoneme"] != "sil"]


def test_progress_is_shown_only_on_a_terminal(tmp_path):
    out = tmp_path / "demo.csv"
    master, slave = pty.openpty()
    try:
        proc = subprocess.Popen([str(SCRIPT), str(DEMO / "demo.wav"), "--text-file", str(DEMO / "demo.txt"),
                                 "-o", str(out)], stdout=subprocess.PIPE, stderr=slave)
        os.close(slave)
        seen = b""
        while True:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:
                    chunk = b""
                if not chunk:
                    break
                seen += chunk
            elif proc.poll() is not None:
                break
        proc.wait(120)
    finally:
        os.close(master)
    assert proc.returncode == 0, seen
    text = seen.decode()
    assert "aligning 5 words" in text and "\r" in text
    assert text.endswith("\r\x1b[K")  # the status line is cleared at the end
    header, rows = read_csv_text(out.read_text())
    assert header[:2] == ["frame", "time"] and rows


# ----------------------------------------------------------------------------- bad input


def write_bad_set(tmp_path: Path, vs) -> Path:
    doc = json.loads(Path(vs.source).read_text())
    doc["visemes"]["AA"]["parameters"]["jaw_open"]["mean"] = 2.0
    p = tmp_path / "broken_set.json"
    p.write_text(json.dumps(doc))
    return p


def silent_wav(tmp_path: Path) -> Path:
    p = tmp_path / "silence.wav"
    sf.write(p, np.zeros(22050, np.float32), 22050)
    return p


BAD_CASES = {
    # name: (function (tmp_path, vs) -> (args, names that the message must contain))
    "missing-input": lambda d, vs: ([d / "nope.TextGrid"], [d / "nope.TextGrid"]),
    "garbage-bytes": lambda d, vs: ([w(d / "garbage.bin", bytes(range(256)) * 40)], ["garbage.bin"]),
    "garbage-textgrid": lambda d, vs: ([w(d / "garbage.TextGrid", b"\x00\xff\x13junk" * 100)], ["garbage.TextGrid"]),
    "text-not-alignment": lambda d, vs: ([w(d / "notes.txt", b"hello there, this is no alignment\n")], ["notes.txt"]),
    "empty-file": lambda d, vs: ([w(d / "empty.lab", b"")], ["empty.lab"]),
    "overlapping-times": lambda d, vs: ([w(d / "overlap.csv", b"0,0.5,AA\n0.2,0.6,M\n")], ["overlap.csv"]),
    "unknown-label": lambda d, vs: ([w(d / "unknown.csv", b"0,0.2,QQQ\n0.2,0.4,AA\n")], ["unknown.csv"]),
    "bad-viseme-set": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--visemes", write_bad_set(d, vs)],
                                     ["broken_set.json", "AA", "jaw_open"]),
    "viseme-set-not-json": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--visemes",
                                           w(d / "set.json", b"{not json")], ["set.json"]),
    "missing-viseme-set": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--visemes", d / "none.json"],
                                         ["none.json"]),
    "fps-zero": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--fps", "0"], ["--fps"]),
    "fps-negative": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--fps", "-24"], ["--fps"]),
    "fps-text": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--fps", "fast"], ["--fps", "fast"]),
    "fps-nan": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--fps", "nan"], ["--fps"]),
    "fps-huge": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--fps", "1e9"], ["--fps"]),
    "constraint-negative": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--constraint", "-1"],
                                          ["--constraint"]),
    "bad-format": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--format", "xml"], ["--format"]),
    "audio-without-transcript": lambda d, vs: ([DEMO / "demo.wav"], [DEMO / "demo.wav", "transcript"]),
    "garbage-audio": lambda d, vs: ([w(d / "broken.wav", b"RIFF\x10\x00\x00\x00WAVEjunkjunk" * 20), "--text", "hi"],
                                    ["broken.wav"]),
    "silent-audio": lambda d, vs: ([silent_wav(d), "--text", "my name is not baldy"], ["silence.wav", "speech"]),
    "missing-transcript-file": lambda d, vs: ([DEMO / "demo.wav", "--text-file", d / "none.txt"], ["none.txt"]),
    "empty-transcript": lambda d, vs: ([DEMO / "demo.wav", "--text-file", w(d / "empty.txt", b"  \n")], ["empty.txt"]),
    "text-with-alignment": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--text", "hello"],
                                          ["simple_my_name_is_not_baldy.csv", "--text"]),
    "missing-audio-option": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--audio", d / "none.wav"],
                                           ["none.wav"]),
    "no-input": lambda d, vs: ([], ["INPUT"]),
    "text-and-text-file": lambda d, vs: ([DEMO / "demo.wav", "--text", "hi", "--text-file", DEMO / "demo.txt"],
                                         ["--text-file", "--text"]),
    "distribute-without-transcript": lambda d, vs: ([DEMO / "demo.wav", "--distribute"], ["--distribute"]),
    "audio-and-other-audio": lambda d, vs: ([DEMO / "demo.wav", "--text", "hi", "--audio", silent_wav(d)],
                                            [DEMO / "demo.wav", "--audio"]),
    # pipes must be refused, not opened (reading one blocks until a writer comes)
    "fifo-input": lambda d, vs: ([fifo(d / "pipe.lab")], ["pipe.lab"]),
    "fifo-audio": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--audio", fifo(d / "pipe.wav")],
                                 ["pipe.wav"]),
    "fifo-visemes": lambda d, vs: ([DATA / "simple_my_name_is_not_baldy.csv", "--visemes", fifo(d / "pipe.json")],
                                   ["pipe.json"]),
    "fifo-transcript": lambda d, vs: ([DEMO / "demo.wav", "--text-file", fifo(d / "pipe.txt")], ["pipe.txt"]),
}


def fifo(path: Path) -> Path:
    if not path.exists():
        os.mkfifo(path)
    return path


def w(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_input_fails_with_one_line_naming_the_file_and_no_output(case, tmp_path, vs):
    inputs = tmp_path / "in"
    inputs.mkdir()
    outdir = tmp_path / "out"
    outdir.mkdir()
    args, names = BAD_CASES[case](inputs, vs)
    proc = cli(*args, "-o", outdir / "result.json", timeout=60)
    one_line_error(proc, *names)
    assert only_files(outdir) == []
    # without -o nothing reaches stdout either
    proc = cli(*args)
    one_line_error(proc, *names)


def test_unwritable_output_fails_and_leaves_nothing(tmp_path):
    src = DATA / "simple_my_name_is_not_baldy.csv"
    missing_dir = tmp_path / "no" / "such" / "dir" / "out.json"
    one_line_error(cli(src, "-o", missing_dir), str(missing_dir))
    assert not (tmp_path / "no").exists()
    a_file = tmp_path / "plain.txt"
    a_file.write_text("x")
    under_file = a_file / "out.json"
    one_line_error(cli(src, "-o", under_file), str(under_file))
    a_dir = tmp_path / "folder"
    a_dir.mkdir()
    one_line_error(cli(src, "-o", a_dir), str(a_dir))
    assert only_files(a_dir) == []
    assert only_files(tmp_path) == ["folder", "plain.txt"]
    assert a_file.read_text() == "x"


def _limit_file_size():
    # files larger than 4 kB cannot be written: the output fails in the middle of writing
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))


def test_a_failure_in_the_middle_of_writing_leaves_the_old_file_and_no_temporary(tmp_path):
    src = DATA / "mfa_my_name_is_not_baldy.TextGrid"
    out = tmp_path / "out.json"
    out.write_text("previous result\n")
    proc = cli(src, "-o", out, preexec_fn=_limit_file_size)
    one_line_error(proc, str(out), "cannot write")
    assert out.read_text() == "previous result\n"
    assert only_files(tmp_path) == ["out.json"]  # the temporary file is gone
    # a bad input does not touch an existing output either
    one_line_error(cli(tmp_path / "missing.lab", "-o", out), "missing.lab")
    assert out.read_text() == "previous result\n"
    # and a success replaces it whole
    ok(cli(src, "-o", out))
    check_json_structure(json.loads(out.read_text()))
    assert only_files(tmp_path) == ["out.json"]


def test_solver_failure_is_a_one_line_error_without_output(tmp_path, monkeypatch, capsys):
    """A status other than optimal/relaxed is not a result: exit 3, one line, no output. No real input
    makes the solver stop early now, so this one runs main() in-process with solver.solve returning
    its real result marked "max_iterations"."""
    import dataclasses

    from viseme_editor import cli as cli_module

    real = solver.solve

    def stopped(problem, **kw):
        return dataclasses.replace(real(problem, **kw), status=solver.MAX_ITERATIONS, message="iteration limit reached")

    monkeypatch.setattr(solver, "solve", stopped)
    out = tmp_path / "out.json"
    src = DATA / "mfa_my_name_is_not_baldy.TextGrid"
    assert cli_module.main([str(src), "-o", str(out)]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("viseme-solve: error: ")
    assert str(src) in err and "max_iterations" in err and "iteration limit reached" in err
    assert only_files(tmp_path) == []


def test_tight_constraints_still_give_a_result(tmp_path):
    proc = cli(DATA / "mfa_my_name_is_not_baldy.TextGrid", "--constraint", "10", "-o", tmp_path / "out.json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["status"] in ("optimal", "relaxed")
    if doc["status"] == "relaxed":
        assert proc.stderr.startswith("viseme-solve: warning: ") and proc.stderr.count("\n") == 1


def test_help_and_exit_codes():
    proc = cli("--help")
    assert proc.returncode == 0 and "INPUT" in proc.stdout and "--constraint" in proc.stdout
    assert cli("--fps", "0", DATA / "simple_my_name_is_not_baldy.csv").returncode == 2  # usage
    assert cli(DATA / "missing.csv").returncode == 1  # input
