"""What every exporter shares: the data it exports (:class:`ExportData`).

``ExportData`` is built from a pipeline run (``from_pipeline``: the command line, batch jobs) or from
the editor's document and its latest solve (``from_document``). Exporters are pure functions
``render(data, **options) -> str``; viseme_editor.io.atomic.write_atomic puts the text in place through a temporary
file in the target folder renamed over the target, so a failed export never leaves a half file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np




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
    label_set: str = "arpabet"  # what the phones' labels are (arpabet, rhubarb, preston_blair, oculus)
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
                   phones=phones, words=words, viseme_set=run.viseme_set, source=run.alignment.source or "",
                   label_set=run.alignment.label_set, sound_file=run.alignment.audio_path or "")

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
                   source=document.path or "", sound_file=document.audio_path or "",
                   label_set=getattr(document, "label_set", None) or "arpabet")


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
