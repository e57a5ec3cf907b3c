"""The arguments of ``viseme-editor``, parsed before anything imports Qt, so that ``--help`` and
``--version`` answer without a display (and without the Qt libraries loading at all).

    viseme-editor [FILE] [Qt options]
    viseme-editor --help | --version

Qt's own options (``-platform offscreen``, ``-style fusion``, ``-reverse`` ...) are set apart and
handed to QApplication; everything else is ours, so an unknown option is a usage error.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Sequence

from viseme_editor.cli.options import add_version

EDITOR_PROG = "viseme-editor"
# QGuiApplication's and QApplication's documented options (also spelt with two dashes, or -name=value)
QT_OPTIONS_WITH_VALUE = frozenset({"platform", "platformpluginpath", "platformtheme", "plugin", "qmljsdebugger",
                                   "qwindowgeometry", "qwindowicon", "qwindowtitle", "session", "display",
                                   "geometry", "style", "stylesheet"})
QT_FLAGS = frozenset({"reverse", "widgetcount", "nograb", "dograb", "sync"})


@dataclass(frozen=True)
class EditorArguments:
    file: str | None  # a project, audio or alignment file; None opens the demo
    qt_argv: list[str]  # the program name and Qt's options, for QApplication


def editor_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=EDITOR_PROG, description="The lip-sync editor: viseme track, mouth-parameter curves, preview.",
        epilog="Qt's own options (-platform NAME, -style NAME, -reverse, ...) are passed to Qt.")
    add_version(p, EDITOR_PROG)
    p.add_argument("file", metavar="FILE", nargs="?",
                   help="a project, an audio file (asks for its transcript and aligns it) or an alignment file; "
                        "without one the bundled demo opens")
    return p


def split_qt_options(args: Sequence[str]) -> tuple[list[str], list[str]]:
    """(ours, Qt's) from the arguments after the program name; ``--`` ends Qt's options."""
    ours: list[str] = []
    qt: list[str] = []
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == "--":
            ours += args[i:]
            break
        name = arg[2:] if arg.startswith("--") else arg[1:] if arg.startswith("-") else ""
        if name in QT_FLAGS or ("=" in name and name.split("=", 1)[0] in QT_OPTIONS_WITH_VALUE):
            qt.append(arg)
        elif name in QT_OPTIONS_WITH_VALUE:
            qt += args[i:i + 2]
            i += 1
        else:
            ours.append(arg)
        i += 1
    return ours, qt


def parse_editor_arguments(argv: Sequence[str]) -> EditorArguments:
    """`argv` as in sys.argv (the program name first). --help and --version print and raise
    SystemExit(0); bad usage prints the usage and raises SystemExit(2), as argparse does."""
    program, rest = (argv[0] if argv else EDITOR_PROG), list(argv[1:])
    ours, qt = split_qt_options(rest)
    args = editor_parser().parse_args(ours)
    return EditorArguments(file=args.file, qt_argv=[program, *qt])
