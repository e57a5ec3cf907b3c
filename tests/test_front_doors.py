"""The front doors: `viseme-solve` and `viseme-editor` answer --help and --version (the editor without
a display and without importing Qt), the editor hands Qt's own options to QApplication, and the
README's command lines name only options the parsers know."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import viseme_editor
from viseme_editor.cli.editor import editor_parser, parse_editor_arguments, split_qt_options

ROOT = Path(__file__).resolve().parent.parent
ALIGNMENT = ROOT / "tests" / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"
HEADLESS = {k: v for k, v in os.environ.items()
            if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM", "VISEME_SOLVE_DEBUG")}


def python(*args: str, env: dict | None = None, cwd=None, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, env=env or HEADLESS,
                          cwd=cwd, timeout=timeout)


def solve(*args: str) -> subprocess.CompletedProcess:
    return python("-m", "viseme_editor.cli", *args)


# ----------------------------------------------------------------------------- viseme-solve


def test_solve_help_names_the_batch_subcommand_and_batch_has_its_own_help():
    r = solve("--help")
    assert r.returncode == 0 and r.stderr == ""
    assert "batch INPUTS... -o OUTDIR" in r.stdout and "viseme-solve batch --help" in r.stdout
    r = solve("batch", "--help")
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.startswith("usage: viseme-solve batch") and "--jobs" in r.stdout and "--dask" in r.stdout
    assert "--tolerance" in r.stdout and "--fps" in r.stdout  # the options it shares with the single solve


@pytest.mark.parametrize("args", [["--version"], ["batch", "--version"]])
def test_solve_version_is_the_package_version(args):
    r = solve(*args)
    assert (r.returncode, r.stdout, r.stderr) == (0, f"viseme-solve {viseme_editor.__version__}\n", "")


def test_usage_errors_point_at_the_right_help():
    r = solve("batch", str(ALIGNMENT), "-o", "out", "--jobs", "1.5")
    assert r.returncode == 2 and "(see viseme-solve batch --help)" in r.stderr and "--jobs" in r.stderr
    r = solve(str(ALIGNMENT), "--hold", "1.5")
    assert r.returncode == 2 and "(see viseme-solve --help)" in r.stderr and "--hold" in r.stderr


# ----------------------------------------------------------------------------- viseme-editor


NO_QT = """
import sys
import viseme_editor
code = viseme_editor.editor_main(["viseme-editor", *sys.argv[1:]])
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("PySide6", "shiboken6", "pyqtgraph"))
assert not loaded, loaded
sys.exit(code)
"""


def test_editor_help_and_version_need_no_display_and_import_no_qt(tmp_path):
    r = python("-c", NO_QT, "--help", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: viseme-editor [-h] [--version] [FILE]") and "Qt's own options" in r.stdout
    r = python("-c", NO_QT, "--version", cwd=tmp_path)
    assert (r.returncode, r.stdout, r.stderr) == (0, f"viseme-editor {viseme_editor.__version__}\n", "")
    assert list(tmp_path.iterdir()) == []  # "--help" was not opened (or created) as a file


def test_editor_refuses_an_unknown_option_with_its_usage(tmp_path):
    r = python("-c", NO_QT, "--bogus", cwd=tmp_path)
    assert r.returncode == 2 and "unrecognized arguments: --bogus" in r.stderr and "usage: viseme-editor" in r.stderr


def test_qt_options_are_set_apart_from_the_editors():
    assert split_qt_options(["-platform", "offscreen", "take.wav", "-reverse", "--style=fusion"]) == (
        ["take.wav"], ["-platform", "offscreen", "-reverse", "--style=fusion"])
    assert split_qt_options(["--platform", "minimal", "--", "-odd name.json"]) == (
        ["--", "-odd name.json"], ["--platform", "minimal"])
    args = parse_editor_arguments(["/usr/bin/viseme-editor", "-style", "fusion", "project.json"])
    assert (args.file, args.qt_argv) == ("project.json", ["/usr/bin/viseme-editor", "-style", "fusion"])
    assert parse_editor_arguments(["viseme-editor"]).file is None  # the demo
    assert parse_editor_arguments(["viseme-editor", "--", "-odd name.json"]).file == "-odd name.json"


RUN_EDITOR = """
import json, os, sys
import viseme_editor
import viseme_editor.app as app
from PySide6.QtCore import QCoreApplication, QSettings, QTimer
from PySide6.QtGui import QGuiApplication

folder = sys.argv[1]


class Prompter:
    def __getattr__(self, name):  # every question: no answer; every message: recorded
        return lambda *a, **k: asked.append(name)


asked = []
build = app.build_editor


def build_then_report(**kwargs):
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, os.path.join(folder, "settings"))
    QCoreApplication.setOrganizationName("viseme-editor-front-door-test")
    editor = build(prompter=Prompter(), recovery_dir=os.path.join(folder, "recovery"), show=False, **kwargs)

    def report():  # runs once app.exec() has started, after the file was opened
        print(json.dumps({"platform": QGuiApplication.platformName(), "document": editor.document.name,
                          "style": QGuiApplication.instance().style().name(), "asked": asked}))
        QGuiApplication.quit()

    QTimer.singleShot(0, report)
    return editor


app.build_editor = build_then_report
sys.exit(viseme_editor.editor_main(["viseme-editor", *sys.argv[2:]]))
"""


def test_qt_options_reach_qapplication_and_file_opens(tmp_path):
    """No display and no QT_QPA_PLATFORM: only `-platform offscreen` on the command line lets Qt start;
    the file after it is the one opened (not "offscreen")."""
    env = dict(HEADLESS, XDG_CONFIG_HOME=str(tmp_path / "config"), XDG_DATA_HOME=str(tmp_path / "data"))
    r = python("-c", RUN_EDITOR, tmp_path, "-platform", "offscreen", "-style", "fusion", ALIGNMENT, env=env,
               timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    report = json.loads(r.stdout.splitlines()[-1])
    assert report["platform"] == "offscreen" and report["style"].lower() == "fusion"
    assert report["document"] == ALIGNMENT.stem
    assert "error" not in report["asked"], report


# ----------------------------------------------------------------------------- the README


def _readme_section(title: str) -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index(f"\n## {title}")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def _parser_options() -> set[str]:
    from viseme_editor.cli import batch, editor, solve

    ours = {s for p in (solve.parser(), batch.parser(), editor_parser()) for a in p._actions for s in a.option_strings}
    return ours | {f"-{name}" for name in editor.QT_OPTIONS_WITH_VALUE | editor.QT_FLAGS}


@pytest.mark.parametrize("section", ["The command line", "Exports and batch", "The editor"])
def test_every_option_the_readme_names_exists(section):
    text = _readme_section(section)
    text = re.sub(r"`blender [^`]*`", "", text)  # Blender's own command line
    named = set(re.findall(r"(?<![\w-])(--?[a-z][a-z-]*)", text))
    unknown = sorted(named - _parser_options() - {"--"})
    assert unknown == [], f"README section {section!r} names options no parser has: {unknown}"


def test_the_readme_synopsis_parses():
    """Each command of the synopsis of "The command line", its placeholders filled in (the first of
    each a | b), parses."""
    from viseme_editor.cli import batch, solve

    synopsis = _readme_section("The command line").split("\n\n")[1]
    commands = [" ".join(c.split()) for c in re.split(r"\n(?=    \S)", synopsis)]
    fill = {"INPUT": "in.lab", "FILE": "a.wav", "TEXT": "hello", "N": "24", "SET.json": "set.json", "X": "1",
            "F": "moho-dat", "OUT": "out.dat", "FRAMES": "2", "INPUTS...": "a.lab", "OUTDIR": "out",
            "ADDRESS": "tcp://127.0.0.1:1"}

    def argv(command: str) -> list[str]:
        command = re.sub(r"\[\.\.\.[^\]]*\]", "", command)  # [...the export options]
        command = re.sub(r"\[([^\]|]*)\|[^\]]*\]", r"\1", command)
        return [fill.get(word, word) for word in command.replace("[", " ").replace("]", " ").split()[1:]]

    single, many = (argv(c) for c in commands if "--help" not in c)
    args = solve.parser().parse_args(single)
    assert (args.input, args.format, args.output, args.hold) == ("in.lab", "moho-dat", "out.dat", "2")
    assert many[0] == "batch"
    args = batch.parser().parse_args(many[1:])
    assert (args.inputs, args.output, args.format, args.fps) == (["a.lab"], "out", "moho-dat", "24")
