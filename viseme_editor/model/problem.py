"""From the document's state to a `solver.Problem` (pure: no Qt).

The builder (`viseme_editor.visemes.build_problem`) is used with onset targeting and no gap rests on
phones made from consecutive keys (see track.alignment_from_track), so target i of every parameter
is key i at exactly its time. Then the per-key sigma scale is applied to those targets.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping

from solver import Problem
from viseme_editor.model.track import DocumentState, alignment_from_track
from viseme_editor.visemes import VisemeSet


def dominance_overrides(state: DocumentState, viseme_set: VisemeSet) -> dict[int, float | Mapping[str, float]]:
    out: dict[int, float | Mapping[str, float]] = {}
    for i, key in enumerate(state.track):
        if key.overrides:
            base = viseme_set.viseme_for(key.label, state.label_set).dominance
            values = {p: min(1.0, max(0.0, base[p] * key.dominance)) for p in viseme_set.parameter_names}
            values.update(key.override_map)
            out[i] = values
        elif key.dominance != 1.0:
            out[i] = key.dominance
    return out


def build_document_problem(state: DocumentState, viseme_set: VisemeSet, audio_duration: float | None) -> Problem:
    """Raises InputError when a label cannot be resolved by the viseme set."""
    from viseme_editor.visemes import BuildSettings, build_problem

    s = state.settings
    settings = BuildSettings(fps=s.fps, constraint=s.constraint, target_time="onset", shape_target_time="onset",
                             onset_offset=0.0, gap_rest=None,
                             dominance_overrides=dominance_overrides(state, viseme_set))
    alignment = alignment_from_track(state.track, state.label_set, state.words, audio_duration)
    problem = build_problem(alignment, viseme_set, settings, audio_duration=audio_duration)
    scales = [k.sigma_scale for k in state.track]
    if any(x != 1.0 for x in scales):
        params = []
        for par in problem.parameters:
            targets = tuple(replace(t, sigma=t.sigma * scales[i]) if i < len(scales) and t.sigma is not None else t
                            for i, t in enumerate(par.targets))
            params.append(replace(par, targets=targets))
        problem = replace(problem, parameters=tuple(params))
    return problem
