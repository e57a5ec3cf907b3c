"""`viseme-solve --format <export>` and File > Export... in the editor, on real files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from viseme_editor.io.alignment import read_alignment

from qt_conftest import *  # noqa: F401,F403 - fixtures (qapp, isolated_settings)

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "tests" / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"


def solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", *args], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("fmt, first", [("arkit-csv", "Timecode,BlendShapeCount,EyeBlinkLeft"),
                                        ("moho-dat", "MohoSwitch1"), ("rhubarb-json", "{"),
                                        ("textgrid", 'File type = "ooTextFile"'), ("keys-json", "{")])
def test_every_export_format_from_the_command_line(fmt, first, tmp_path):
    out = tmp_path / f"line.{fmt}"
    r = solve(str(SRC), "--format", fmt, "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith(first)
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no temporary left


def test_fps_and_export_options_reach_the_exporter(tmp_path):
    r = solve(str(SRC), "--format", "moho-dat", "--shapes", "rhubarb", "--hold", "3", "--twos", "--fps", "24")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "MohoSwitch1"
    cues = [(int(f), s) for f, s in (line.split() for line in lines[1:])]
    # on twos: changes on odd (1-based) frames, except where the lips close or open between two frames
    assert all(cues[i - 1][1] in "AX" or s in "AX" for i, (f, s) in enumerate(cues) if f % 2 == 0)
    assert {line.split()[1] for line in lines[1:]} <= set("ABCDEFGHX")
    r = solve(str(SRC), "--format", "keys-json", "--fps", "24")
    assert json.loads(r.stdout)["fps"] == 24.0
    out = tmp_path / "tg.TextGrid"
    assert solve(str(SRC), "--format", "textgrid", "-o", str(out)).returncode == 0
    assert [p.label for p in read_alignment(out).phones][:3] == ["sil", "M", "AY1"]


@pytest.mark.parametrize("args, code, needle", [
    (["--format", "moho-dat", "--shapes", "disney"], 2, "--shapes"),
    (["--format", "moho-dat", "--hold", "0"], 2, "--hold"),
    (["--format", "keys-json", "--tolerance", "-1"], 2, "--tolerance"),
    (["--format", "arkit-csv", "--arkit-mapping", "/nonexistent/map.json"], 1, "/nonexistent/map.json"),
    (["--format", "textgrid", "-o", "/nonexistent/dir/x.TextGrid"], 1, "/nonexistent/dir/x.TextGrid"),
])
def test_bad_export_options_fail_in_one_line(args, code, needle):
    r = solve(str(SRC), *args)
    assert r.returncode == code, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("viseme-solve: error:")
    assert r.stdout == ""


def test_editor_file_export_writes_the_chosen_format(assembled_editor, prompter, tmp_path):
    from viseme_editor.app import export_curves

    ed = assembled_editor
    titles = [a.text() for a in ed.window.file_menu.actions()]
    assert "&Export..." in titles and titles.index("&Export...") < titles.index("&Quit")
    out = tmp_path / "demo.dat"
    prompter.answer("item", "moho-dat: whatever the label says", "rhubarb")
    prompter.answer("text", "2")  # minimum hold, frames
    prompter.answer("yes_no", True)  # on twos
    prompter.answer("save_path", str(out))
    assert export_curves(ed) == str(out)
    lines = out.read_text().splitlines()
    assert lines[0] == "MohoSwitch1" and lines[1].startswith("1 ")
    cues = [(int(f), s) for f, s in (line.split() for line in lines[1:])]
    # on twos, held at least 2 frames: except where the lips close or open (A, X) between two frames
    edge = [i for i in range(1, len(cues)) if cues[i - 1][1] in "AX" or cues[i][1] in "AX"]
    assert all(i in edge for i in range(1, len(cues)) if cues[i][0] % 2 == 0), cues
    assert all(i in edge or i + 1 in edge for i in range(1, len(cues) - 1)
               if cues[i + 1][0] - cues[i][0] < 2), cues
    # a tolerance typed in the prompt reaches the keyframe fit; nonsense is refused with a message
    loose, tight = tmp_path / "loose.json", tmp_path / "tight.json"
    prompter.answer("text", "0.2")
    assert export_curves(ed, "keys-json", str(loose)) == str(loose)
    prompter.answer("text", "0.002")
    assert export_curves(ed, "keys-json", str(tight)) == str(tight)
    def n_keys(f):
        return sum(len(keys) for keys in json.loads(f.read_text())["parameters"].values())

    assert json.loads(loose.read_text())["tolerance"] == 0.2
    assert n_keys(loose) < n_keys(tight)
    prompter.answer("text", "minus one")
    assert export_curves(ed, "keys-json", str(tmp_path / "never.json")) is None
    assert "not a valid value" in prompter.errors[-1][1] and not (tmp_path / "never.json").exists()
    prompter.errors.clear()
    assert {line.split()[1] for line in lines[1:]} <= set("ABCDEFGHX") and len(lines) > 3
    n = ed.solution.result.trajectory.shape[0]
    tg = tmp_path / "demo.TextGrid"
    assert export_curves(ed, "textgrid", str(tg)) == str(tg)
    back = read_alignment(tg)
    assert back.phones and back.phones[-1].end == pytest.approx((n - 1) / ed.solution.result.fps, abs=1e-6)
    keys = tmp_path / "k.json"
    assert export_curves(ed, "keys-json", str(keys), tolerance=0.02)
    assert json.loads(keys.read_text())["n_frames"] == n
    # the menu action itself: format, then path, through the prompter
    action = next(a for a in ed.window.file_menu.actions() if a.text() == "&Export...")
    csv_out = tmp_path / "menu.csv"
    prompter.answer("item", "arkit-csv: ARKit blendshapes, Unreal Live Link Face CSV layout")
    prompter.answer("save_path", str(csv_out))
    action.trigger()
    assert csv_out.read_text().startswith("Timecode,BlendShapeCount,")
    assert len(csv_out.read_text().splitlines()) == n + 1
    # cancelled choice: nothing written, no error
    assert export_curves(ed) is None and not prompter.errors
    # an unwritable target: a message naming it, the document untouched
    state = ed.document.state
    bad = tmp_path / "missing" / "x.csv"
    assert export_curves(ed, "arkit-csv", str(bad)) is None
    assert prompter.errors and str(bad) in prompter.errors[-1][1]
    assert ed.document.state == state
