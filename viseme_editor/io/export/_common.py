"""What every exporter shares: the data it exports (:class:`ExportData`) and the atomic write.

``ExportData`` is built from a pipeline run (``from_pipeline``: the command line, batch jobs) or from
the editor's document and its latest solve (``from_document``). Exporters are pure functions
``render(data, **options) -> str``; :func:`write_atomic` puts the text in place through a temporary
file in the target folder renamed over the target, so a failed export never leaves a half file.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from viseme_editor.errors import InputError


@dataclass(frozen=True)
class Interval:
    start: float
    end: float
    text: str


@dataclass(frozen=True)
class ExportData:
    """Curves (n_frames x n_params at ``fps``) plus the track they came from."""

    trajectory: np.ndarray
    fps: float
    parameter_names: tuple[str, ...]
    phones: tuple[Interval, ...] = ()
    words: tuple[Interval, ...] = ()
    viseme_set: Any = None  # viseme_editor.visemes.VisemeSet (for the nearest mouth shape)
    source: str = ""
    sound_file: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        traj = np.asarray(self.trajectory, dtype=float)
        if traj.ndim != 2 or traj.shape[1] != len(self.parameter_names):
            raise ValueError(f"trajectory: expected n_frames x {len(self.parameter_names)}, got {traj.shape}")
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps: expected a positive number, got {self.fps!r}")
        object.__setattr__(self, "trajectory", traj)

    @property
    def n_frames(self) -> int:
        return int(self.trajectory.shape[0])

    @property
    def duration(self) -> float:
        """Seconds covered by the frames (frame k is at k / fps)."""
        return (self.n_frames - 1) / self.fps if self.n_frames > 1 else 0.0

    def curve(self, name: str) -> np.ndarray:
        return self.trajectory[:, self.parameter_names.index(name)]

    @classmethod
    def from_pipeline(cls, run: Any) -> "ExportData":
        """From a :class:`viseme_editor.pipeline.PipelineResult`."""
        r = run.result
        phones = tuple(Interval(float(e.start), float(e.end), e.phoneme) for e in run.track)
        words = tuple(Interval(float(w.start), float(w.end), w.text) for w in run.alignment.words)
        return cls(trajectory=r.trajectory, fps=float(run.problem.fps), parameter_names=tuple(r.parameter_names),
                   phones=phones, words=words, viseme_set=run.viseme_set, source=run.alignment.source or "")

    @classmethod
    def from_document(cls, document: Any, result: Any) -> "ExportData":
        """From the editor: the document (track of keys, words, viseme set) and the applied solve result.

        The editor's keys are instants; a phone's interval runs from the midpoint with the previous key
        to the midpoint with the next one (the first starts at 0, the last ends at the clip's end)."""
        fps = float(result.fps)
        n = int(result.trajectory.shape[0])
        end = (n - 1) / fps if n > 1 else 0.0
        keys = list(document.track)
        phones = []
        for i, k in enumerate(keys):
            a = 0.0 if i == 0 else 0.5 * (keys[i - 1].time + k.time)
            b = end if i == len(keys) - 1 else 0.5 * (k.time + keys[i + 1].time)
            phones.append(Interval(float(a), float(max(a, b)), k.label))
        words = tuple(Interval(float(w.start), float(w.end), getattr(w, "text", "")) for w in (document.words or ()))
        return cls(trajectory=result.trajectory, fps=fps, parameter_names=tuple(result.parameter_names),
                   phones=tuple(phones), words=words, viseme_set=document.viseme_set,
                   source=document.path or "", sound_file=document.audio_path or "")


def write_atomic(path: str | os.PathLike[str], data: str) -> None:
    """Write ``data`` (UTF-8) to ``path`` through a temporary file beside it, renamed into place.

    InputError naming the path when the folder is missing, the path is a folder, or the write fails;
    the old file (if any) is then untouched and no temporary file is left."""
    path = os.fspath(path)
    if not path:
        raise InputError(None, "no output file name was given")
    target = os.path.abspath(path)
    folder = os.path.dirname(target)
    if os.path.isdir(target):
        raise InputError(path, "is a folder; give a file name for the output")
    if not os.path.isdir(folder):
        raise InputError(path, f"cannot write the output: the folder {folder} does not exist")
    try:
        mode = os.stat(target).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(target)}.", suffix=".tmp")
    except OSError as e:
        raise InputError(path, f"cannot write the output ({e.strerror or e})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise InputError(path, f"cannot write the output ({e.strerror or e})") from None
        raise


def positive_int(name: str, value: Any, low: int = 1) -> int:
    """``value`` as a whole number >= ``low`` (ints, integral floats, digit strings); ValueError naming ``name``."""
    n: int | None = None
    if isinstance(value, bool):
        n = None
    elif isinstance(value, (int, np.integer)):
        n = int(value)
    elif isinstance(value, float) and value.is_integer():
        n = int(value)
    elif isinstance(value, str) and value.strip().isdigit():
        n = int(value)
    if n is None or n < low:
        raise ValueError(f"{name}: expected a whole number >= {low}, got {value!r}")
    return n
