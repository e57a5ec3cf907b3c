"""The nearest mouth shape of a drawn set (Preston Blair or Rhubarb A-X) to each *solved* frame.

Each shape of a set maps to a viseme of the viseme set (resources/visemes/rhubarb.json,
preston_blair.json); its pose is that viseme's mean. Per frame the chosen shape is the one whose pose
is nearest to the solved parameter vector in a weighted Euclidean distance: the parameters that
change what a drawing shows (jaw, lip opening, width, rounding, lip tuck, upper lip) weigh 1; the
ones that hardly show on a 2D mouth weigh less (:data:`VISIBILITY`). So a bilabial that the solver
could not close fully (fast speech) may come out as a slightly open shape: the drawing follows the
curve, not the label.

Then the sequence is made animatable:
- ``on_twos``: a drawing may only change on every other frame (frames 1, 3, 5 ... 1-based);
- ``min_hold``: no drawing is held for fewer frames (a run that is too short is merged into the
  neighbour whose pose is nearer over its frames; the ends are merged inwards).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._common import ExportData, positive_int

SHAPE_SETS = ("rhubarb", "preston_blair")
# Rest shape of each set (the pose of silence).
REST = {"rhubarb": "X", "preston_blair": "rest"}
VISIBILITY = {"jaw_open": 1.0, "lip_aperture": 1.0, "lip_width": 1.0, "lip_protrusion": 1.0,
              "lower_lip_tuck": 1.0, "upper_lip_raise": 0.7, "lip_press": 0.5, "tongue_tip": 0.3,
              "tongue_out": 0.7, "tongue_back": 0.2}


@dataclass(frozen=True)
class Cue:
    """A held drawing: frames [first, last] (0-based, inclusive)."""

    first: int
    last: int
    shape: str

    @property
    def frames(self) -> int:
        return self.last - self.first + 1


def shape_poses(viseme_set, shape_set: str, parameter_names) -> tuple[list[str], np.ndarray]:
    """The shape names of ``shape_set`` and their poses (n_shapes x n_params, the visemes' means)."""
    if shape_set not in SHAPE_SETS:
        raise ValueError(f"shapes: expected one of {', '.join(SHAPE_SETS)}, got {shape_set!r}")
    if viseme_set is None:
        from viseme_editor.visemes import load_viseme_set

        viseme_set = load_viseme_set()
    names = list(viseme_set.labels(shape_set))
    if not names:
        raise ValueError(f"shapes: the viseme set {viseme_set.name!r} has no {shape_set} map")
    rest = viseme_set.rest_pose
    poses = np.empty((len(names), len(parameter_names)))
    for i, shape in enumerate(names):
        v = viseme_set.viseme_for(shape, shape_set)
        for j, p in enumerate(parameter_names):
            poses[i, j] = float(v.mean.get(p, rest.get(p, 0.0)))
    return names, poses


def frame_costs(data: ExportData, poses: np.ndarray) -> np.ndarray:
    """Squared weighted distance of every frame to every shape: n_frames x n_shapes."""
    w = np.array([VISIBILITY.get(p, 1.0) for p in data.parameter_names])
    diff = data.trajectory[:, None, :] - poses[None, :, :]
    return np.einsum("fsp,p->fs", diff * diff, w)


def nearest_shapes(data: ExportData, shape_set: str = "rhubarb", *, min_hold: int = 1,
                   on_twos: bool = False) -> list[Cue]:
    """The held drawings over all frames of ``data`` (contiguous, covering frame 0 .. n-1)."""
    min_hold = positive_int("min_hold", min_hold)
    names, poses = shape_poses(data.viseme_set, shape_set, data.parameter_names)
    cost = frame_costs(data, poses)
    n = data.n_frames
    if n == 0:
        return []
    if on_twos:
        # the drawing of an odd 0-based frame is the one chosen over the pair (k-1, k)
        pick = np.empty(n, dtype=int)
        for k in range(0, n, 2):
            pair = cost[k:k + 2].sum(axis=0)
            pick[k:k + 2] = int(np.argmin(pair))
    else:
        pick = np.argmin(cost, axis=1)
    runs: list[list[int]] = []  # [first, last, shape index]
    for k in range(n):
        if runs and runs[-1][2] == pick[k]:
            runs[-1][1] = k
        else:
            runs.append([k, k, int(pick[k])])
    hold = min_hold + (min_hold % 2 if on_twos and min_hold > 1 else 0)
    while len(runs) > 1:
        short = [i for i, r in enumerate(runs) if r[1] - r[0] + 1 < hold]
        if not short:
            break
        i = min(short, key=lambda j: (runs[j][1] - runs[j][0], j))
        first, last, _ = runs[i]
        cands = [j for j in (i - 1, i + 1) if 0 <= j < len(runs)]
        j = min(cands, key=lambda j: float(cost[first:last + 1, runs[j][2]].sum()))
        if j < i:
            runs[j][1] = last
        else:
            runs[j][0] = first
        del runs[i]
        # neighbours with the same drawing join
        merged: list[list[int]] = []
        for r in runs:
            if merged and merged[-1][2] == r[2]:
                merged[-1][1] = r[1]
            else:
                merged.append(r)
        runs = merged
    return [Cue(a, b, names[s]) for a, b, s in runs]
