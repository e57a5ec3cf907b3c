"""The mouth drawing of a set (Preston Blair or Rhubarb A-X) on each *solved* frame, for every exporter.

Each drawing of a set maps to a viseme of the viseme set (resources/visemes/rhubarb.json,
preston_blair.json); its pose is that viseme's mean. The choice itself (closure first, then the lip
tuck, then the nearest pose; hold and twos that never drop a closure) is
:func:`viseme_editor.mouth.shapes.choose_shapes`; this module supplies the poses and, from the
track, which frames are speech (a closure there is MBP / A, in silence the rest drawing may show).
So a bilabial that the solver could not close fully (fast speech) comes out as a slightly open
drawing: the drawing follows the curve, not the label.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from viseme_editor.mouth.shapes import VISIBILITY, Cue, ShapeSet, allowed_shapes, choose_shapes, cues_to_frames

from ._common import ExportData, Interval, positive_int

__all__ = ["REST", "SHAPE_SETS", "VISIBILITY", "Cue", "cues_to_frames", "frame_allowed", "frame_shapes", "nearest_shapes",
           "shape_poses", "shape_set", "speech_frames"]

SHAPE_SETS = ("rhubarb", "preston_blair")
# Rest drawing of each set (the pose of silence).
REST = {"rhubarb": "X", "preston_blair": "rest"}
_OTHER_LABEL_SETS = ("preston_blair", "rhubarb")


def _viseme_set(viseme_set):
    if viseme_set is None:
        from viseme_editor.visemes import load_viseme_set

        viseme_set = load_viseme_set()
    return viseme_set


def shape_poses(viseme_set, shape_set_name: str, parameter_names) -> tuple[list[str], np.ndarray]:
    """The drawing names of ``shape_set_name`` and their poses (n_shapes x n_params, the visemes' means)."""
    if shape_set_name not in SHAPE_SETS:
        raise ValueError(f"shapes: expected one of {', '.join(SHAPE_SETS)}, got {shape_set_name!r}")
    viseme_set = _viseme_set(viseme_set)
    names = list(viseme_set.labels(shape_set_name))
    if not names:
        raise ValueError(f"shapes: the viseme set {viseme_set.name!r} has no {shape_set_name} map")
    rest = viseme_set.rest_pose
    poses = np.empty((len(names), len(parameter_names)))
    for i, shape in enumerate(names):
        v = viseme_set.viseme_for(shape, shape_set_name)
        for j, p in enumerate(parameter_names):
            poses[i, j] = float(v.mean.get(p, rest.get(p, 0.0)))
    return names, poses


def shape_set(viseme_set, shape_set_name: str, parameter_names: Sequence[str]) -> ShapeSet:
    names, poses = shape_poses(viseme_set, shape_set_name, tuple(parameter_names))
    return ShapeSet(tuple(names), poses, tuple(parameter_names), REST[shape_set_name])


def _is_silence(viseme_set, label: str, silence: str) -> bool:
    from viseme_editor.core.errors import InputError

    for label_set in ("arpabet",) + _OTHER_LABEL_SETS:
        try:
            return viseme_set.viseme_for(label, label_set).name == silence
        except (InputError, KeyError, ValueError):
            continue
    return False


def speech_frames(phones: Sequence[Interval], n_frames: int, fps: float, viseme_set=None) -> np.ndarray | None:
    """Per frame (at k / fps): True inside a phone that is not silence; None without phones."""
    if not phones:
        return None
    viseme_set = _viseme_set(viseme_set)
    silence = viseme_set.viseme_for(REST["preston_blair"], "preston_blair").name
    times = np.arange(n_frames) / fps
    speech = np.zeros(n_frames, dtype=bool)
    spoken: dict[str, bool] = {}
    for p in phones:
        if p.text not in spoken:
            spoken[p.text] = not _is_silence(viseme_set, p.text, silence)
        if spoken[p.text]:
            speech |= (times >= p.start - 1e-9) & (times < p.end - 1e-9)
    return speech


def _inputs(data: ExportData, shape_set_name: str) -> tuple[ShapeSet, np.ndarray | None]:
    shapes = shape_set(data.viseme_set, shape_set_name, data.parameter_names)
    return shapes, speech_frames(data.phones, data.n_frames, data.fps, data.viseme_set)


def frame_allowed(data: ExportData, shape_set_name: str = "rhubarb") -> tuple[tuple[str, ...], np.ndarray]:
    """The drawing names and, per frame, which of them the priorities allow (see choose_shapes)."""
    shapes, speech = _inputs(data, shape_set_name)
    return shapes.names, allowed_shapes(data.trajectory, shapes, speech)


def nearest_shapes(data: ExportData, shape_set_name: str = "rhubarb", *, min_hold: int = 1,
                   on_twos: bool = False) -> list[Cue]:
    """The held drawings over all frames of ``data`` (contiguous, covering frame 0 .. n-1)."""
    min_hold = positive_int("min_hold", min_hold)
    shapes, speech = _inputs(data, shape_set_name)
    if data.n_frames == 0:
        return []
    return choose_shapes(data.trajectory, shapes, speech=speech, min_hold=min_hold, on_twos=on_twos)


def frame_shapes(data: ExportData, shape_set_name: str = "rhubarb", *, min_hold: int = 1,
                 on_twos: bool = False) -> list[str]:
    """The drawing of every frame (what a preview of a mouth folder shows), from :func:`nearest_shapes`.

        frames = FolderFrames(folder, frame_shapes(ExportData.from_document(doc, result), folder.shape_set), fps)
    """
    return cues_to_frames(nearest_shapes(data, shape_set_name, min_hold=min_hold, on_twos=on_twos))
