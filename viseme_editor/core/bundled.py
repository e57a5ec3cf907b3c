"""Files shipped in resources/: inside an installed wheel they are the package viseme_editor.resources;
in a source checkout (editable install, or running from the repo) they are the top-level resources/."""

from __future__ import annotations

import importlib.resources
from importlib.resources.abc import Traversable
from pathlib import Path


def resource(*parts: str) -> Traversable:
    """resource("demo", "demo.wav"): a Traversable (a Path in a checkout); str() names it."""
    try:
        root: Traversable = importlib.resources.files("viseme_editor.resources")
    except ModuleNotFoundError:
        root = Path(__file__).resolve().parents[2] / "resources"
    for part in parts:  # one part at a time: a namespace package's MultiplexedPath (Python 3.11) takes one
        root = root.joinpath(part)
    return root


def resource_path(*parts: str) -> Path:
    """The same as a filesystem path (wheels install unzipped, so this always exists on disk)."""
    return Path(str(resource(*parts)))
