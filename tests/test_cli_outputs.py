"""`-o` never replaces a file the command reads: `viseme-solve` (as `python -m viseme_editor.cli`, in a
subprocess) refuses an output that is its INPUT, the --audio recording, the --visemes set, the
--text-file transcript or the --arkit-mapping file, by the same path, another spelling of it, a
symbolic link or a hard link, with one line naming both paths, exit status 2, and every file as it was.
``batch`` shares the check for its own outputs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "alignments"
DEMO = ROOT / "resources" / "demo"
ALIGNMENT = DATA / "simple_my_name_is_not_baldy.csv"
EXIT_USAGE = 2


def cli(*args, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "VISEME_SOLVE_DEBUG"}
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout, env=env)


def snapshot(folder: Path) -> dict[str, tuple[bool, bytes]]:
    """Every entry under `folder`: whether it is a symbolic link, and its bytes (or link target)."""
    state = {}
    for p in sorted(folder.rglob("*")):
        if p.is_symlink():
            state[str(p.relative_to(folder))] = (True, os.readlink(p).encode())
        elif p.is_file():
            state[str(p.relative_to(folder))] = (False, p.read_bytes())
    return state


@pytest.fixture
def work(tmp_path: Path) -> Path:
    """A folder with an alignment, a recording, its transcript, a viseme set, an ARKit mapping, a
    symbolic link and a hard link to the alignment, and a subfolder to spell ``../`` paths from."""
    shutil.copy(ALIGNMENT, tmp_path / "take.csv")
    shutil.copy(DEMO / "demo.wav", tmp_path / "take.wav")
    shutil.copy(DEMO / "demo.txt", tmp_path / "take.txt")
    shutil.copy(ROOT / "resources" / "visemes" / "default.json", tmp_path / "set.json")
    shutil.copy(ROOT / "resources" / "export" / "arkit_mapping.json", tmp_path / "mapping.json")
    os.symlink("take.csv", tmp_path / "link.csv")
    os.link(tmp_path / "take.csv", tmp_path / "hard.csv")
    (tmp_path / "sub").mkdir()
    return tmp_path


# (arguments before -o, the output, the option it overwrites, the input's path as given, run from sub/)
CASES = {
    "input": (["take.csv"], "take.csv", "INPUT", "take.csv", False),
    "input-dot-slash": (["take.csv"], "./take.csv", "INPUT", "take.csv", False),
    "input-dot-dot": (["../take.csv"], "../sub/../take.csv", "INPUT", "../take.csv", True),
    "input-other-folder-spelling": (["take.csv"], "sub/../take.csv", "INPUT", "take.csv", False),
    "input-through-symlink": (["take.csv"], "link.csv", "INPUT", "take.csv", False),
    "input-through-hard-link": (["take.csv"], "hard.csv", "INPUT", "take.csv", False),
    "symlink-input-to-its-target": (["link.csv"], "take.csv", "INPUT", "link.csv", False),
    "audio-input": (["take.wav", "--text", "my name is not baldy"], "take.wav", "INPUT", "take.wav", False),
    "audio-recording": (["take.csv", "--audio", "take.wav"], "./take.wav", "--audio", "take.wav", False),
    "transcript": (["take.wav", "--text-file", "take.txt", "--distribute"], "take.txt", "--text-file",
                   "take.txt", False),
    "viseme-set": (["take.csv", "--visemes", "set.json"], "set.json", "--visemes", "set.json", False),
    "arkit-mapping": (["take.csv", "--format", "arkit-csv", "--arkit-mapping", "mapping.json"], "mapping.json",
                      "--arkit-mapping", "mapping.json", False),
    "arkit-mapping-dot-dot": (["../take.csv", "--format", "arkit-csv", "--arkit-mapping", "../mapping.json"],
                              "../sub/../mapping.json", "--arkit-mapping", "../mapping.json", True),
}


@pytest.mark.parametrize("case", list(CASES))
def test_an_output_that_is_an_input_is_refused_and_nothing_changes(case, work):
    args, output, option, given, from_sub = CASES[case]
    before = snapshot(work)
    proc = cli(*args, "-o", output, cwd=work / "sub" if from_sub else work)
    assert proc.returncode == EXIT_USAGE, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and proc.stderr.endswith("\n"), proc.stderr
    assert lines[0].startswith("viseme-solve: error: -o "), lines[0]
    assert f"-o {output} " in lines[0] and f"{option} {given} " in lines[0], lines[0]
    assert snapshot(work) == before  # the same files, bytes and links; no temporary file either


def test_an_output_beside_the_inputs_is_still_written(work):
    before = snapshot(work)
    proc = cli("take.csv", "--visemes", "set.json", "--format", "arkit-csv", "--arkit-mapping", "mapping.json",
               "-o", "take.arkit.csv", cwd=work)
    assert proc.returncode == 0, proc.stderr
    after = snapshot(work)
    assert after.pop("take.arkit.csv")[1].startswith(b"Timecode")
    assert after == before


def test_an_output_replaces_an_earlier_output_that_is_not_an_input(work):
    (work / "curves.json").write_text("old")
    proc = cli("take.csv", "-o", "curves.json", cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert (work / "curves.json").read_text().startswith("{")


def test_batch_refuses_an_output_folder_that_is_the_input_folder_through_a_symlink(tmp_path):
    takes = tmp_path / "takes"
    takes.mkdir()
    src = takes / "line.TextGrid"
    shutil.copy(DATA / "mfa_my_name_is_not_baldy.TextGrid", src)
    os.symlink("takes", tmp_path / "same_takes")
    before = snapshot(takes)
    proc = cli("batch", "takes", "-o", "same_takes", "--format", "textgrid", cwd=tmp_path)
    assert proc.returncode == 1
    assert "would overwrite this input" in proc.stderr and str(Path("takes") / "line.TextGrid") in proc.stderr
    assert snapshot(takes) == before


def test_same_file_by_inode_when_it_exists_else_by_resolved_path(tmp_path):
    from viseme_editor.cli.options import same_file

    a = tmp_path / "a.csv"
    a.write_text("x")
    os.link(a, tmp_path / "b.csv")
    os.symlink("a.csv", tmp_path / "c.csv")
    assert same_file(a, tmp_path / "b.csv") and same_file(tmp_path / "c.csv", a)
    assert same_file(tmp_path / "sub" / ".." / "new.csv", tmp_path / "new.csv")  # neither exists yet
    assert not same_file(a, tmp_path / "new.csv")
    assert not same_file(a, "a\0.csv")
