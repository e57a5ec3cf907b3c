"""Viseme Editor: the lip-sync application built on `solver`."""

from __future__ import annotations

import sys

__version__ = "0.1.0"


def editor_main(argv: list[str] | None = None) -> int:
    """The `viseme-editor` command. Its arguments are parsed before Qt is imported, so --help and
    --version answer without a display; `argv` as sys.argv (the program name first)."""
    from viseme_editor.cli.editor import parse_editor_arguments

    try:
        arguments = parse_editor_arguments(sys.argv if argv is None else argv)
    except SystemExit as e:  # --help, --version, bad usage
        return int(e.code or 0)
    from viseme_editor.app import run_editor

    return run_editor(arguments)
