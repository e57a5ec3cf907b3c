"""Measurements of the mouth at the edges of speech, shared by tests/test_speech_edges.py and
tests/benchmarks/edges_bench.py.

A run is a `viseme_editor.pipeline.PipelineResult`. What is measured:

* `boundary_misses`: missed visemes (or rest poses) within BOUNDARY_WINDOW of the clip's first or
  last frame: what a rest pose pinned where speech is already under way costs;
* `pause_reports`: every pause of at least MIN_PAUSE (an uncovered stretch or a silence phone between
  two speech phones, the silence before the first and after the last speech phone), per parameter:
  the extrema of the curve in the pause, its overshoot beyond the neighbouring targets' means, its
  own values at the pause's edges and rest, and for the stretch that should rest -
  from REST_WITHIN after the pause starts to LEAVE_LEAD before it ends (to the clip end after the
  last phone) - the largest distance from rest and the largest speed;
* `acceleration_excess`: frames whose |S''| exceeds the parameter's bound (beyond rounding);
* `realism`: the realism checks of tests/test_realism.py (every /p b m/ closes, /f v/ tuck,
  rounding at least 100 ms early).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from viseme_editor.core.track import alignment_from_track

from test_realism import BILABIAL, CLOSURE, LABIODENTAL, ROUNDING_LEAD, rounding_onsets

MIN_PAUSE = 0.150  # s
BOUNDARY_WINDOW = 0.300  # s from either end of the clip
REST_WITHIN = 0.400  # s after the pause starts the parameter is at rest
LEAVE_LEAD = 0.300  # s before the next phone starts it may leave rest again
OVERSHOOT = 0.03
AT_REST = 0.02  # |S - rest|
STILL = 0.05  # |S'| in units/s
EXTREMUM_SPEED = 0.02  # units/s: slower stretches count as flat when counting extrema
ACCEL_TOLERANCE = 1e-6  # relative


@dataclass(frozen=True)
class PauseReport:
    start: float
    end: float
    final: bool  # after the last speech phone
    parameter: str
    extrema: int
    overshoot: float
    rest_distance: float  # largest |S - rest| in the stretch that should rest (0 when there is none)
    rest_speed: float  # largest |S'| there

    @property
    def ok(self) -> bool:
        return (self.extrema <= 1 and self.overshoot <= OVERSHOOT and self.rest_distance <= AT_REST
                and self.rest_speed <= STILL)


def keyed(run) -> SimpleNamespace:
    """The run seen through its document's keys (one phone per key, the silence keys of gaps
    included), so that phone i is track entry i as tests/test_realism.py assumes."""
    state = run.state
    phones = alignment_from_track(state.track, state.label_set, state.words, run.audio_duration)
    return SimpleNamespace(result=run.result, track=run.track, viseme_set=run.viseme_set, alignment=phones,
                           problem=run.problem, missed=run.missed)


def is_silence(run, index: int) -> bool:
    return run.viseme_set.viseme_for(run.track[index].phoneme, run.state.label_set).is_silence


def speech_indices(run) -> list[int]:
    return [i for i in range(len(run.track)) if not is_silence(run, i)]


def clip_end(run) -> float:
    return float(run.result.times[-1])


def pauses(run) -> list[tuple[float, float, int | None, int | None]]:
    """(start, end, speech phone before, speech phone after) of every pause >= MIN_PAUSE."""
    speech = speech_indices(run)
    out = []
    if not speech:
        return out
    first, last = run.track[speech[0]], run.track[speech[-1]]
    if first.start >= MIN_PAUSE:
        out.append((0.0, first.start, None, speech[0]))
    for a, b in zip(speech, speech[1:]):
        gap_start, gap_end = run.track[a].end, run.track[b].start
        if gap_end - gap_start >= MIN_PAUSE:
            out.append((gap_start, gap_end, a, b))
    if clip_end(run) - last.end >= MIN_PAUSE:
        out.append((last.end, clip_end(run), speech[-1], None))
    return out


def _extrema(values: np.ndarray, fps: float) -> int:
    velocity = np.diff(values) * fps
    signs = np.sign(velocity[np.abs(velocity) > EXTREMUM_SPEED])
    return int(np.count_nonzero(signs[1:] != signs[:-1]))


def pause_reports(run) -> list[PauseReport]:
    r = run.result
    t, fps = r.times, r.fps
    rest = run.viseme_set.rest_pose
    out = []
    for start, end, before, after in pauses(run):
        window = (t >= start - 1e-9) & (t <= end + 1e-9)
        rest_lo = start + REST_WITHIN
        rest_hi = end if after is None else end - LEAVE_LEAD
        resting = (t >= rest_lo) & (t <= rest_hi)
        for j, name in enumerate(r.parameter_names):
            x = r.trajectory[:, j]
            par = run.problem.parameter(name)
            bounds = [rest[name], float(np.interp(start, t, x)), float(np.interp(end, t, x))]
            bounds += [par.targets[i].mean for i in (before, after) if i is not None]
            seg = x[window]
            if seg.size == 0:
                continue
            overshoot = max(0.0, float(seg.max()) - max(bounds), min(bounds) - float(seg.min()))
            if resting.sum() >= 2:
                rest_distance = float(np.abs(x[resting] - rest[name]).max())
                rest_speed = float(np.abs(np.diff(x[resting])).max() * fps)
            else:
                rest_distance = rest_speed = 0.0
            out.append(PauseReport(start, end, after is None, name, _extrema(seg, fps), overshoot,
                                   rest_distance, rest_speed))
    return out


def boundary_misses(run) -> list:
    """Missed visemes (pipeline.Missed) within BOUNDARY_WINDOW of the clip's ends."""
    end = clip_end(run)
    return [m for m in run.missed if m.time <= BOUNDARY_WINDOW or m.time >= end - BOUNDARY_WINDOW]


def acceleration_excess(run) -> tuple[int, float]:
    """(frames over the bound, worst |S''| / bound) over every parameter with an acceleration bound."""
    r = run.result
    count, worst = 0, 0.0
    for j, name in enumerate(r.parameter_names):
        limit = run.problem.parameter(name).accel_limit
        if limit is None or r.trajectory.shape[0] < 3:
            continue
        accel = np.abs(np.diff(r.trajectory[:, j], 2)) * r.fps ** 2
        ratio = accel / limit
        count += int(np.count_nonzero(ratio > 1 + ACCEL_TOLERANCE))
        worst = max(worst, float(ratio.max()))
    return count, worst


def realism(run) -> dict[str, list]:
    """Failures of the realism checks: open bilabials, untucked labiodentals, late rounding."""
    r = run.result
    out: dict[str, list] = {"bilabial": [], "labiodental": [], "rounding": []}
    counts = {"bilabial": 0, "labiodental": 0, "rounding": 0}
    for i, e in enumerate(run.track):
        if e.viseme in BILABIAL:
            counts["bilabial"] += 1
            value = float(np.interp(e.time, r.times, r.curve("lip_aperture")))
            if value > CLOSURE:
                out["bilabial"].append((e.word, e.phoneme, round(e.time, 3), round(value, 3)))
        if e.viseme in LABIODENTAL:
            counts["labiodental"] += 1
            v = run.viseme_set.viseme_for(e.phoneme, run.state.label_set)
            floor = v.mean["lower_lip_tuck"] - 3 * v.sigma["lower_lip_tuck"]
            value = float(np.interp(e.time, r.times, r.curve("lower_lip_tuck")))
            if value < floor - 1e-3:
                out["labiodental"].append((e.word, e.phoneme, round(e.time, 3), round(value, 3)))
    try:
        measured, _held = rounding_onsets(keyed(run))
    except (KeyError, ValueError):  # a set without these parameters or labels
        measured = []
    for word, ph, prev, start, onset, low, goal in measured:
        counts["rounding"] += 1
        if start - onset < ROUNDING_LEAD:
            out["rounding"].append((word, ph, prev, round(1000 * (start - onset))))
    out["counts"] = [counts]
    return out
