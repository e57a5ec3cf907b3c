"""Exit statuses of ``viseme-solve`` and its one-line messages on stderr."""

from __future__ import annotations

import sys

from viseme_editor.cli.options import PROG

EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_SOLVER, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130


class CommandFailed(Exception):
    """A failure with its own exit status (the solver did not finish: EXIT_SOLVER)."""

    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def one_line(text: object) -> str:
    return " ".join(str(text).split())


def say(line: str) -> None:
    """``viseme-solve: <line>`` on stderr, on one line."""
    sys.stderr.write(f"{PROG}: {one_line(line)}\n")
    sys.stderr.flush()


def fail(message: str, code: int) -> int:
    """Report an error on one line; returns the exit status `code`."""
    say(f"error: {message}")
    return code
