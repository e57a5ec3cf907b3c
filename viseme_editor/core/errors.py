"""The project's own error for bad input files: always names the file and what is wrong."""

from __future__ import annotations

import os


class InputError(Exception):
    """A file (or value) the user gave cannot be used. str() is a one-line message for the user."""

    def __init__(self, source: str | os.PathLike[str] | None, problem: str, *, line: int | None = None) -> None:
        self.source = None if source is None else os.fspath(source)
        self.problem = problem
        self.line = line
        where = self.source or "input"
        if line is not None:
            where = f"{where}, line {line}"
        super().__init__(f"{where}: {problem}")


def article(word: str) -> str:
    """'an' before a vowel sound written with a vowel letter (an arpabet label), else 'a'."""
    return "an" if word[:1].lower() in "aeiou" else "a"
