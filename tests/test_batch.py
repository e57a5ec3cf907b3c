"""`viseme-solve batch` on real files: a folder of alignment files and audio + transcript pairs."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from viseme_editor.io.alignment import read_alignment
from viseme_editor.cli.batch import ProgressBar

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "alignments"
DEMO = ROOT / "resources" / "demo"
GOOD = ["mfa_my_name_is_not_baldy.TextGrid", "short_my_name_is_not_baldy.TextGrid",
        "htk_my_name_is_not_baldy.lab", "rhubarb_my_name_is_not_baldy.tsv"]


def batch(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", "batch", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture
def inputs(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for name in GOOD:
        shutil.copy(DATA / name, d / name)
    shutil.copy(DEMO / "demo.wav", d / "demo.wav")  # audio with its transcript beside it
    shutil.copy(DEMO / "demo.txt", d / "demo.txt")
    shutil.copy(DEMO / "demo.wav", d / "lonely.wav")  # audio without a transcript
    (d / "broken.lab").write_text("this is not a label file\n")
    (d / ".hidden.TextGrid").write_text("ignored")
    return d


def rows(stdout: str) -> dict[str, list[str]]:
    out = {}
    for line in stdout.splitlines()[1:-1]:
        parts = line.split()
        out[os.path.basename(parts[0])] = parts[1:]
    return out


def test_folder_in_parallel_reports_failures_per_file_and_exits_1(inputs, tmp_path):
    out = tmp_path / "out"
    r = batch(str(inputs), "-o", str(out), "--format", "rhubarb-json", "--jobs", "2")
    assert r.returncode == 1, r.stderr
    table = rows(r.stdout)
    assert set(table) == set(GOOD) | {"demo.wav", "lonely.wav", "broken.lab"}
    for name in GOOD + ["demo.wav"]:
        assert table[name][0] in ("ok", "relaxed"), (name, table[name])
        cues = out / (Path(name).stem + ".json")
        assert read_alignment(cues).label_set == "rhubarb"  # a real Rhubarb JSON, read back
    assert table["broken.lab"][0] == "failed" and table["lonely.wav"][0] == "failed"
    assert r.stdout.splitlines()[-1] == "2 failed, 5 ok" or "2 failed" in r.stdout.splitlines()[-1]
    errors = r.stderr.strip().splitlines()
    assert len(errors) == 2
    assert any("broken.lab" in e for e in errors) and any("lonely.wav" in e and "lonely.txt" in e for e in errors)
    assert all(e.startswith("viseme-solve: error: ") for e in errors)
    assert not (out / "broken.json").exists() and not (out / "lonely.json").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left
    assert "\x1b[K" not in r.stderr  # no progress bar when stderr is not a terminal


def test_rerun_skips_outputs_newer_than_inputs(inputs, tmp_path):
    out = tmp_path / "out"
    files = [str(inputs / n) for n in GOOD]
    assert batch(*files, "-o", str(out), "--format", "moho-dat", "--jobs", "2").returncode == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    r = batch(*files, "-o", str(out), "--format", "moho-dat", "--jobs", "2")
    assert r.returncode == 0
    assert all(v[0] == "skipped" for v in rows(r.stdout).values())
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    future = time.time() + 10
    os.utime(inputs / GOOD[0], (future, future))  # the input changed after its output
    r = batch(*files, "-o", str(out), "--format", "moho-dat")
    table = rows(r.stdout)
    assert table[GOOD[0]][0] == "ok" and all(table[n][0] == "skipped" for n in GOOD[1:])
    r = batch(*files, "-o", str(out), "--format", "moho-dat", "--force")
    assert all(v[0] == "ok" for v in rows(r.stdout).values())


def test_glob_patterns_same_stems_and_equal_results_for_1_and_2_jobs(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for name in ("htk_my_name_is_not_baldy.lab", "htk_my_name_is_not_baldy.mlf", "mfa_two_speakers.TextGrid"):
        shutil.copy(DATA / name, d / name)
    one, two = tmp_path / "one", tmp_path / "two"
    for jobs, out in (("1", one), ("2", two)):
        r = batch(str(d / "htk_*"), str(d / "*.TextGrid"), "-o", str(out), "--format", "keys-json", "--jobs", jobs)
        assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in one.iterdir())
    assert names == ["htk_my_name_is_not_baldy.lab.json", "htk_my_name_is_not_baldy.mlf.json",
                     "mfa_two_speakers.json"]
    for n in names:
        assert json.loads((one / n).read_text()) == json.loads((two / n).read_text())


@pytest.mark.parametrize("args, needle", [
    (["nothing_matches_*.TextGrid"], "nothing_matches_*.TextGrid: no file matches"),
    (["/nonexistent/x.TextGrid"], "/nonexistent/x.TextGrid: file not found"),
])
def test_missing_inputs_are_failures_naming_them(args, needle, tmp_path):
    good = str(DATA / GOOD[0])
    r = batch(good, *args, "-o", str(tmp_path / "o"), "--format", "textgrid")
    assert r.returncode == 1
    assert needle in r.stderr
    assert (tmp_path / "o" / "mfa_my_name_is_not_baldy.TextGrid").exists()  # the others still ran


def test_output_must_be_a_folder_and_usage_errors(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = batch(str(DATA / GOOD[0]), "-o", str(f), "--format", "csv")
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and str(f) in r.stderr
    r = batch(str(DATA / GOOD[0]), "-o", str(tmp_path / "o"), "--jobs", "0")
    assert r.returncode == 2 and "--jobs" in r.stderr
    r = batch(str(DATA / GOOD[0]), "--format", "csv")
    assert r.returncode == 2 and "-o" in r.stderr


def test_progress_bar_draws_on_a_terminal_only():
    s = io.StringIO()
    bar = ProgressBar(4, s, enabled=True)
    bar.step("a.TextGrid")
    bar.step("b.TextGrid")
    assert "[" + "#" * 15 + "-" * 15 + "] 2/4 b.TextGrid" in s.getvalue()
    bar.close()
    quiet = io.StringIO()
    ProgressBar(4, quiet).step("a")  # a StringIO is not a terminal
    assert quiet.getvalue() == ""


def test_an_output_that_would_overwrite_its_input_is_refused(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    src = d / "line.TextGrid"
    shutil.copy(DATA / GOOD[0], src)
    before = src.read_bytes()
    r = batch(str(d), "-o", str(d), "--format", "textgrid")
    assert r.returncode == 1 and "would overwrite this input" in r.stderr and str(src) in r.stderr
    assert src.read_bytes() == before


def test_a_folder_lists_only_alignment_and_audio_files(tmp_path):
    from viseme_editor.cli.batch import expand_inputs

    for name in ("take1.TextGrid", "take2.csv", "take3.wav", "take3.txt", "README.md", "notes.pdf", ".hidden.csv"):
        (tmp_path / name).write_text("x")
    files, problems = expand_inputs([str(tmp_path)])
    assert sorted(os.path.basename(f) for f in files) == ["take1.TextGrid", "take2.csv", "take3.wav"]
    assert problems == []
    explicit, _ = expand_inputs([str(tmp_path / "README.md")])
    assert [os.path.basename(f) for f in explicit] == ["README.md"]  # named on purpose: tried, and reported
