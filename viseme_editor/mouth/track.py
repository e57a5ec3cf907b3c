"""Solved mouth curves sampled at a time, and the viseme label at that time. numpy only.

The sampling is the solver's own (solver/__init__.py): frames k at k/fps, and between frames
``(1 - f) x_k + f x_{k+1}`` with ``k = min(floor(t * fps), n - 2)``, ``f = t * fps - k``; times
outside the clip are clamped to it. So at a frame time the pose is exactly that frame's row.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from .pose import MouthPose, mouth_pose

__all__ = ["MouthTrack", "intervals_from_keys", "sample_trajectory"]


def sample_trajectory(trajectory: np.ndarray, fps: float, t: float) -> np.ndarray:
    """The row of ``trajectory`` (n_frames x n_params) at time ``t`` seconds, linearly interpolated."""
    traj = np.asarray(trajectory, dtype=float)
    n = traj.shape[0]
    if n == 0:
        raise ValueError("trajectory has no frames")
    if n == 1 or not math.isfinite(t):
        return traj[0].copy() if (n == 1 or t != t or t < 0) else traj[-1].copy()
    pos = min(max(t * fps, 0.0), n - 1.0)
    k = min(int(math.floor(pos)), n - 2)
    f = pos - k
    if f == 0.0:
        return traj[k].copy()
    if f == 1.0:
        return traj[k + 1].copy()
    return (1.0 - f) * traj[k] + f * traj[k + 1]


@dataclass(frozen=True, eq=False)
class MouthTrack:
    """Curves plus the labelled intervals they came from; what the preview and the PNG export read.

    ``labels`` is a sequence of (start, end, label) in time order (Phone objects with .start .end
    .label work too): ``label_at(t)`` is the label of the interval that holds t, or "".
    """

    trajectory: np.ndarray
    fps: float
    parameter_names: tuple[str, ...]
    labels: tuple[tuple[float, float, str], ...] = ()

    def __post_init__(self) -> None:
        traj = np.array(self.trajectory, dtype=float, copy=True)
        if traj.ndim != 2 or traj.shape[0] < 1:
            raise ValueError(f"trajectory must be n_frames x n_params with n_frames >= 1, got shape {traj.shape}")
        names = tuple(self.parameter_names)
        if traj.shape[1] != len(names):
            raise ValueError(f"trajectory has {traj.shape[1]} columns but parameter_names has {len(names)}")
        if not (isinstance(self.fps, (int, float)) and self.fps > 0 and math.isfinite(self.fps)):
            raise ValueError(f"fps must be a positive number, got {self.fps!r}")
        traj.setflags(write=False)
        labels = tuple(_interval(x) for x in self.labels)
        object.__setattr__(self, "trajectory", traj)
        object.__setattr__(self, "parameter_names", names)
        object.__setattr__(self, "fps", float(self.fps))
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "_starts", [s for s, _, _ in labels])

    @classmethod
    def from_result(cls, result: Any, phones: Iterable[Any] = (), keys: Iterable[Any] | None = None) -> "MouthTrack":
        """From a ``solver.SolveResult`` (``.trajectory``, ``.fps``, ``.parameter_names``).

        Labels come from ``phones`` (intervals: .start .end .label) or from ``keys`` (the editor's
        track: .time .label, see :func:`intervals_from_keys`).
        """
        n = result.trajectory.shape[0]
        labels = tuple(phones) if keys is None else intervals_from_keys(keys, end=(n - 1) / result.fps)
        return cls(result.trajectory, result.fps, tuple(result.parameter_names), labels)

    @property
    def n_frames(self) -> int:
        return int(self.trajectory.shape[0])

    @property
    def duration(self) -> float:
        """Time of the last frame."""
        return (self.n_frames - 1) / self.fps

    def params_at(self, t: float) -> np.ndarray:
        return sample_trajectory(self.trajectory, self.fps, t)

    def values_at(self, t: float) -> dict[str, float]:
        return dict(zip(self.parameter_names, self.params_at(t).tolist()))

    def pose_at(self, t: float) -> MouthPose:
        return mouth_pose(self.params_at(t), self.parameter_names)

    def label_at(self, t: float) -> str:
        i = bisect.bisect_right(self._starts, t) - 1  # type: ignore[attr-defined]
        if i < 0:
            return ""
        start, end, label = self.labels[i]
        return label if t < end or (t == end and i == len(self.labels) - 1) else ""


def _interval(x: Any) -> tuple[float, float, str]:
    if isinstance(x, Sequence) and not isinstance(x, str) and len(x) == 3:
        s, e, lab = x
    else:
        s, e, lab = x.start, x.end, x.label
    return float(s), float(e), str(lab)


def intervals_from_keys(keys: Iterable[Any], end: float | None = None) -> tuple[tuple[float, float, str], ...]:
    """Label intervals from keys at times (objects with .time .label, or (time, label) pairs).

    Each key's label holds from the midpoint with the previous key to the midpoint with the next;
    the first from 0 (or its own time if negative), the last to ``end`` (default: its own time).
    """
    pts = []
    for k in keys:
        t, lab = (k.time, k.label) if hasattr(k, "time") else k
        pts.append((float(t), str(lab)))
    pts.sort(key=lambda p: p[0])
    out = []
    for i, (t, lab) in enumerate(pts):
        a = min(0.0, t) if i == 0 else 0.5 * (pts[i - 1][0] + t)
        b = (max(t, end) if end is not None else t) if i == len(pts) - 1 else 0.5 * (t + pts[i + 1][0])
        if b > a or i == len(pts) - 1:
            out.append((a, b, lab))
    return tuple(out)
