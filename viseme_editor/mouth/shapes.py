"""Which drawing of a mouth set (Preston Blair, Rhubarb A-X) each frame of solved curves shows.

Pure numpy; the caller gives the drawings' poses (see ``viseme_editor.io.export.shapes`` for poses
from a viseme set). One function, :func:`choose_shapes`, serves every exporter and the preview.

Per frame, priorities come before distance:

1. lips at closure (``lip_aperture <= CLOSED_APERTURE``): a closed drawing. In speech that is the
   closed-mouth drawing (MBP / A) on every such frame; in silence the nearest closed drawing (rest / X).
2. lower lip tucked (``lower_lip_tuck >= TUCKED``) with the lips apart: the lip-tuck drawing (FV / G).
3. otherwise the nearest drawing in a weighted Euclidean distance (:data:`VISIBILITY`), among the
   open drawings; a closed drawing is only a candidate while the lips are barely apart
   (``lip_aperture <= AJAR``), so it is never shown on a frame whose lips are visibly open.

Then the animation rules, as one dynamic programme over the frames that keeps the choices above as
hard limits (so they never drop or shift a closure, never put a closed drawing on an open frame and
never remove a lip tuck) and, within them, minimises the distance plus a large penalty per broken rule:

- ``min_hold``: every drawing is held at least this many frames (rounded up to a pair on twos);
- ``on_twos``: a drawing changes only on every other frame (0-based even frames).

Where the hard limits leave no way to keep a rule (a one-frame closure between open frames, a closure
that begins on an odd frame), the closure wins and the rule is broken there alone. This follows the
spirit of Rhubarb Lip Sync's timing pass, which keeps its closed (A) and open segments apart and
lengthens a too-short segment instead of dropping it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .pose import CLOSED_APERTURE

__all__ = ["AJAR", "TUCKED", "VISIBILITY", "Cue", "ShapeSet", "allowed_shapes", "choose_shapes", "cues_to_frames",
           "frame_costs"]

# Lips this little apart still read as closed in a drawing: a closed drawing may be held over them.
AJAR = 0.05
# A lower lip tucked at least this far is the F V drawing.
TUCKED = 0.5
VISIBILITY = {"jaw_open": 1.0, "lip_aperture": 1.0, "lip_width": 1.0, "lip_protrusion": 1.0,
              "lower_lip_tuck": 1.0, "upper_lip_raise": 0.7, "lip_press": 0.5, "tongue_tip": 0.3,
              "tongue_out": 0.7, "tongue_back": 0.2}
# Cost of one broken hold or twos rule: far above any sum of pose distances over a clip's frames.
RULE_PENALTY = 1.0e6


@dataclass(frozen=True)
class Cue:
    """A held drawing: frames [first, last] (0-based, inclusive)."""

    first: int
    last: int
    shape: str

    @property
    def frames(self) -> int:
        return self.last - self.first + 1


@dataclass(frozen=True)
class ShapeSet:
    """The drawings of a set and their poses (n_shapes x n_params, in ``parameter_names`` order)."""

    names: tuple[str, ...]
    poses: np.ndarray
    parameter_names: tuple[str, ...]
    rest: str

    def column(self, parameter: str) -> np.ndarray:
        return self.poses[:, self.parameter_names.index(parameter)]

    @property
    def closed(self) -> np.ndarray:
        """Mask of the drawings whose lips are together."""
        return self.column("lip_aperture") <= CLOSED_APERTURE

    @property
    def closure(self) -> int:
        """Index of the closed-mouth drawing of speech (MBP, A): the closed one that is not rest."""
        closed = [i for i in np.flatnonzero(self.closed) if self.names[i] != self.rest]
        if not closed:
            raise ValueError(f"the mouth set {self.names} has no closed-mouth drawing besides {self.rest!r}")
        return int(closed[0])

    @property
    def tuck(self) -> int | None:
        """Index of the lip-tuck drawing (FV, G), or None when no drawing tucks the lower lip."""
        if "lower_lip_tuck" not in self.parameter_names:
            return None
        col = self.column("lower_lip_tuck")
        i = int(np.argmax(col))
        return i if col[i] >= TUCKED else None


def frame_costs(trajectory: np.ndarray, shapes: ShapeSet) -> np.ndarray:
    """Squared weighted distance of every frame to every drawing: n_frames x n_shapes."""
    w = np.array([VISIBILITY.get(p, 1.0) for p in shapes.parameter_names])
    diff = np.asarray(trajectory, float)[:, None, :] - shapes.poses[None, :, :]
    return np.einsum("fsp,p->fs", diff * diff, w)


def allowed_shapes(trajectory: np.ndarray, shapes: ShapeSet, speech: Sequence[bool] | None = None) -> np.ndarray:
    """The drawings each frame may show (n_frames x n_shapes, bool) under the priorities.

    ``speech``: per frame, True inside a spoken phone (a closure there is MBP / A); None when the
    track is unknown (any closed drawing, the nearest wins)."""
    traj = np.asarray(trajectory, float)
    names = shapes.parameter_names
    aperture = traj[:, names.index("lip_aperture")]
    tuck = traj[:, names.index("lower_lip_tuck")] if "lower_lip_tuck" in names else np.zeros(len(traj))
    n, k = len(traj), len(shapes.names)
    closed_shapes = shapes.closed
    allowed = np.ones((n, k), dtype=bool)
    open_frames = aperture > AJAR
    allowed[open_frames] = ~closed_shapes
    closed_frames = aperture <= CLOSED_APERTURE
    allowed[closed_frames] = closed_shapes
    if speech is not None:
        spoken = closed_frames & np.asarray(speech, dtype=bool)
        allowed[spoken] = False
        allowed[spoken, shapes.closure] = True
    tuck_index = shapes.tuck
    if tuck_index is not None:
        tucked = (tuck >= TUCKED) & ~closed_frames
        allowed[tucked] = False
        allowed[tucked, tuck_index] = True
    return allowed


def _effective_hold(min_hold: int, on_twos: bool) -> int:
    if min_hold < 1:
        raise ValueError(f"min_hold: expected a whole number >= 1, got {min_hold!r}")
    return min_hold + (min_hold % 2 if on_twos and min_hold > 1 else 0)


def choose_shapes(trajectory: np.ndarray, shapes: ShapeSet, *, speech: Sequence[bool] | None = None,
                  min_hold: int = 1, on_twos: bool = False) -> list[Cue]:
    """The held drawings over every frame (contiguous cues covering frames 0 .. n-1)."""
    traj = np.asarray(trajectory, float)
    hold = _effective_hold(int(min_hold), bool(on_twos))
    n = len(traj)
    if n == 0:
        return []
    cost = np.where(allowed_shapes(traj, shapes, speech), frame_costs(traj, shapes), np.inf)
    picks = _programme(cost, hold, bool(on_twos))
    cues: list[Cue] = []
    start = 0
    for f in range(1, n + 1):
        if f == n or picks[f] != picks[start]:
            cues.append(Cue(start, f - 1, shapes.names[picks[start]]))
            start = f
    return cues


def _programme(cost: np.ndarray, hold: int, on_twos: bool) -> np.ndarray:
    """The drawing per frame minimising cost plus rule penalties (states: drawing x frames held)."""
    n, k = cost.shape
    levels = hold  # run length 1 .. hold (hold means "held long enough")
    short = np.arange(1, levels + 1) < hold  # per level: changing away now breaks the hold
    best = np.full((k, levels), np.inf)
    best[:, 0] = cost[0]
    came_from = np.zeros((n, k, levels, 2), dtype=np.int32)  # previous (drawing, level)
    for f in range(1, n):
        leave = best + RULE_PENALTY * short[None, :]  # cost of ending each run here
        flat = np.argmin(leave, axis=1)
        run_end = leave[np.arange(k), flat]  # best way to end a run of drawing s
        order = np.argsort(run_end)
        first, second = order[0], order[1] if k > 1 else order[0]
        change = np.where(np.arange(k) == first, run_end[second], run_end[first])
        src = np.where(np.arange(k) == first, second, first)
        if on_twos and f % 2 == 1:
            change = change + RULE_PENALTY
        new = np.full((k, levels), np.inf)
        moved = np.zeros((k, levels, 2), dtype=np.int32)
        # keep holding: level l -> min(l + 1, top)
        new[:, 1:] = best[:, :-1]
        moved[:, 1:, 0] = np.arange(k)[:, None]
        moved[:, 1:, 1] = np.arange(levels - 1)[None, :]
        top_stay = best[:, -1]
        if levels > 1:
            better = top_stay < new[:, -1]
            new[better, -1] = top_stay[better]
            moved[better, -1, 1] = levels - 1
        else:
            new[:, 0] = top_stay
            moved[:, 0, 0] = np.arange(k)
            moved[:, 0, 1] = 0
        # change to a new drawing: level 0
        switch = change < new[:, 0] if levels == 1 else np.ones(k, dtype=bool)
        new[switch, 0] = change[switch]
        moved[switch, 0, 0] = src[switch]
        moved[switch, 0, 1] = flat[src[switch]]
        new += cost[f][:, None]
        best = new
        came_from[f] = moved
    final = best + RULE_PENALTY * short[None, :]
    s, level = np.unravel_index(int(np.argmin(final)), final.shape)
    picks = np.empty(n, dtype=int)
    for f in range(n - 1, -1, -1):
        picks[f] = s
        if f:
            s, level = came_from[f, s, level]
    return picks


def cues_to_frames(cues: Sequence[Cue]) -> list[str]:
    """The drawing of every frame from contiguous cues."""
    out: list[str] = []
    for c in cues:
        out.extend([c.shape] * c.frames)
    return out
