"""Shared assertions for the importer tests."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest

from viseme_editor.core.errors import InputError


def expect_input_error(reader: Callable[[Path], object], path: Path, *words: str,
                       line: int | None = None) -> InputError:
    """reader(path) must raise InputError whose message starts with the file and holds every word."""
    with pytest.raises(InputError) as e:
        reader(path)
    msg = str(e.value)
    assert msg.startswith(str(path)), msg
    for w in words:
        assert w in msg, msg
    if line is not None:
        assert e.value.line == line, msg
    return e.value
