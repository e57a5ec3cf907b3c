"""From the document's state to a `solver.Problem` (pure: no Qt): the one builder of the editor and
`viseme-solve`.

Each key is one phone for the builder (`viseme_editor.visemes.build_problem`), targeted exactly at
the key's time (track.alignment_from_track: Phone.target), reaching over the key's span (where a
bilabial releases, where a pause lies); silences are keys of their own, so the builder adds no gap
rests. Target i of every parameter is key i. Then the per-key sigma scale is applied to those
targets.

`moved_keys_problem` derives the problem of a state whose keys only moved in time (a drag) from the
problem of the state before, instead of building all n_keys x n_parameters targets again (60 s x 12:
~12 ms -> ~2 ms): target i of a parameter gets the builder's new target time of key i (the builder's
`target_times`), everything else of it stays; the speech constraints (value bounds at the bilabial
closures, velocity constraints at their releases, which sit at the phones' ends) of the parameters
that have them are computed again from the moved phones by the builder's own `speech_constraints`
(constraints="map"), or those parameters are built again by the builder alone on a viseme set
restricted to them (constraints="rebuild", ~2 ms more at 60 s). Both are exact by construction. It
returns None whenever it cannot be sure (anything but key times and spans changed, the clip length
changed, a pause between phones opened or closed: the anticipated lip rounding follows the pauses; a
key moved so near a clip edge, or away from it, that the rest pose there is freed or held again):
build in full then. The editor uses it for drag previews only; the solve engine checks it against a
full build at the end of every gesture.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Mapping, Sequence

import numpy as np

from solver import Problem
from viseme_editor.core.track import DocumentState, alignment_from_track
from viseme_editor.visemes import VisemeSet


def dominance_overrides(state: DocumentState, viseme_set: VisemeSet) -> dict[int, float | Mapping[str, float]]:
    out: dict[int, float | Mapping[str, float]] = {}
    for i, key in enumerate(state.track):
        if key.overrides:
            base = viseme_set.viseme_for(key.label, state.label_set).dominance
            values = {p: min(1.0, max(0.0, base[p] * key.dominance)) for p in viseme_set.parameter_names}
            # an override of a parameter the set lacks is kept in the key (a set that has it uses
            # it again) and ignored here; the editor says so when it opens such a project
            values.update((p, v) for p, v in key.override_map.items() if p in values)
            out[i] = values
        elif key.dominance != 1.0:
            out[i] = key.dominance
    return out


def build_settings(state: DocumentState, overrides: Mapping | None = None, base=None):
    """The builder's settings for the state: `base` (default BuildSettings(); the command line's
    rest pose, limits, rounding ...) with the state's fps and constraint, the keys' dominance and no
    gap rests (silences are keys). The target time settings do not matter: keys fix their targets."""
    from viseme_editor.visemes import BuildSettings

    s = state.settings
    return replace(BuildSettings() if base is None else base, fps=s.fps, constraint=s.constraint, gap_rest=None,
                   dominance_overrides=overrides or {})


def build_document_problem(state: DocumentState, viseme_set: VisemeSet, audio_duration: float | None,
                           settings=None) -> Problem:
    """The solver problem of the state. `settings`: a BuildSettings whose other fields (rest pose,
    limits, closures, rounding, sigma scale ...) apply; the editor leaves it at the defaults.
    Raises InputError when a label cannot be resolved by the viseme set."""
    from viseme_editor.visemes import build_problem

    build = build_settings(state, dominance_overrides(state, viseme_set), settings)
    alignment = alignment_from_track(state.track, state.label_set, state.words, audio_duration)
    problem = build_problem(alignment, viseme_set, build, audio_duration=audio_duration)
    return _scale_sigmas(problem, state)


def _scale_sigmas(problem: Problem, state: DocumentState) -> Problem:
    scales = [k.sigma_scale for k in state.track]
    if any(x != 1.0 for x in scales):
        params = []
        for par in problem.parameters:
            targets = tuple(replace(t, sigma=t.sigma * scales[i]) if i < len(scales) and t.sigma is not None else t
                            for i, t in enumerate(par.targets))
            params.append(replace(par, targets=targets))
        problem = replace(problem, parameters=tuple(params))
    return problem


def _same_but_times(old: DocumentState, new: DocumentState) -> bool:
    if old is new:
        return True
    if (old.settings != new.settings or old.label_set != new.label_set or old.words != new.words
            or old.viseme_set_json != new.viseme_set_json or old.transcript != new.transcript
            or len(old.track) != len(new.track)):
        return False
    for a, b in zip(old.track, new.track):
        if a is not b and (a.label != b.label or a.dominance != b.dominance or a.overrides != b.overrides
                           or a.sigma_scale != b.sigma_scale or a.word != b.word):
            return False
    return True


def document_target_times(state: DocumentState, audio_duration: float | None, alignment=None,
                          settings=None) -> tuple[int, np.ndarray]:
    """The clip's frame count and the builder's target time of every key."""
    from viseme_editor.visemes import clip_frames, target_times

    settings = build_settings(state, base=settings)
    if alignment is None:
        alignment = alignment_from_track(state.track, state.label_set, state.words, audio_duration)
    return (clip_frames(alignment, settings, audio_duration),
            np.asarray(target_times(alignment, settings, audio_duration), float))


def _pause_silences(alignment, viseme_set: VisemeSet, n_frames: int, fps: float, build):
    """parameter -> its Silence terms for the phones of `alignment`, as the builder sets them (the
    pauses follow the phones' spans; the time to leave rest follows the next speech target's mean,
    which a move does not change)."""
    from viseme_editor.visemes.builder import edge_damping, pause_silences, pauses_between, resolve_track

    visemes = resolve_track(alignment, viseme_set)
    duration = (n_frames - 1) / fps
    spans = pauses_between(alignment.phones, visemes, duration, build.pause_min)
    speech = [i for i, v in enumerate(visemes) if not v.is_silence]

    def silences(par):
        return pause_silences(spans, [par.targets[i].mean for i in speech], viseme_set.parameter(par.name).rest,
                              par.accel_limit, par.rise_limit, par.fall_limit, build) + \
            edge_damping([par.targets[i].time for i in speech], duration, par.rest_start is not None,
                         par.rest_end is not None, build)
    return silences


def _same_rest_ends(problem: Problem, alignment, viseme_set: VisemeSet, times: np.ndarray, n_frames: int,
                    fps: float) -> bool:
    """Does every parameter keep its rest poses (held or free at each clip edge) with the speech
    targets at `times`? The builder frees an edge that a speech target is too near to."""
    from viseme_editor.visemes.builder import rest_ends, resolve_track

    speech = [i for i, v in enumerate(resolve_track(alignment, viseme_set)) if not v.is_silence]
    duration = (n_frames - 1) / fps
    for par in problem.parameters:
        rest = viseme_set.parameter(par.name).rest
        held = rest_ends([(float(times[i]), par.targets[i].mean) for i in speech], rest, duration,
                         par.accel_limit, par.rise_limit, par.fall_limit, fps)
        if held != (par.rest_start is not None, par.rest_end is not None):
            return False
    return True


def restricted_set(viseme_set: VisemeSet, names: Sequence[str]) -> VisemeSet:
    """The set with only the named parameters (same visemes, label maps, stress rule: each
    parameter of a viseme resolves on its own, so the kept ones resolve as in the whole set)."""
    space = viseme_set.space
    return replace(viseme_set, space=replace(space, parameters=tuple(p for p in space.parameters if p.name in names)),
                   stress_parameters=tuple(p for p in viseme_set.stress_parameters if p in names))


def moved_keys_problem(old_state: DocumentState, old_problem: Problem, new_state: DocumentState,
                       viseme_set: VisemeSet, audio_duration: float | None,
                       old_times: np.ndarray | None = None, restricted: dict | None = None,
                       constraints: str = "map", settings=None):
    """The problem of `new_state` derived from `old_problem` (the problem of `old_state`) when only key
    times differ; None when it cannot be derived (build in full). Returns (problem, target times,
    {parameter index: indices of the targets whose time changed} for the parameters derived by
    moving targets; the others were built again).

    `old_times` (the old state's target times) and `restricted` (a cache of restricted viseme sets)
    save work when given; `settings` is build_document_problem's."""
    from viseme_editor.visemes import build_problem
    from viseme_editor.visemes.builder import LIP_APERTURE, pauses, resolve_track, speech_constraints

    if not _same_but_times(old_state, new_state):
        return None
    n = len(new_state.track)
    if n == 0 or any(len(p.targets) != n for p in old_problem.parameters):
        return None  # gap targets, or a problem of something else
    if tuple(old_problem.parameter_names) != tuple(viseme_set.parameter_names):
        return None
    alignment = alignment_from_track(new_state.track, new_state.label_set, new_state.words, audio_duration)
    old_alignment = alignment_from_track(old_state.track, old_state.label_set, old_state.words, audio_duration)
    if pauses(alignment.phones) != pauses(old_alignment.phones):
        return None  # the anticipated rounding (target means) may differ
    n_frames, times = document_target_times(new_state, audio_duration, alignment, settings)
    if n_frames != old_problem.n_frames or old_problem.fps != float(new_state.settings.fps):
        return None
    if old_times is None:
        old_times = np.asarray(document_target_times(old_state, audio_duration, old_alignment, settings)[1], float)
    changed = np.flatnonzero(times != old_times)
    if (len(changed) and build_settings(new_state, base=settings).rest_pose
            and not _same_rest_ends(old_problem, alignment, viseme_set, times, n_frames, float(new_state.settings.fps))):
        return None
    constrained = [p.name for p in old_problem.parameters if p.velocity_constraints or p.value_bounds]
    rebuilt: dict[str, object] = {}
    if constraints == "map":
        if constrained:
            visemes = resolve_track(alignment, viseme_set)
            duration = (n_frames - 1) / float(new_state.settings.fps)
            bounds, velocities = speech_constraints(alignment.phones, visemes, [float(t) for t in times], duration,
                                                    build_settings(new_state, base=settings))
            if constrained != [LIP_APERTURE]:
                return None  # the builder constrains lip_aperture only: a problem of something else
            par = old_problem.parameter(LIP_APERTURE)
            rebuilt[LIP_APERTURE] = replace(par, velocity_constraints=velocities, value_bounds=bounds)
        constrained = []  # their targets move below like everyone's
    elif constraints != "rebuild":
        raise ValueError(f"constraints: expected 'map' or 'rebuild', got {constraints!r}")
    if constrained:
        key = (id(viseme_set), tuple(constrained))
        sub = None if restricted is None else restricted.get(key)
        if sub is None or sub[0] is not viseme_set:
            sub = (viseme_set, restricted_set(viseme_set, constrained))
            if restricted is not None:
                restricted[key] = sub
        sub_set = sub[1]
        overrides = {}
        for i, value in dominance_overrides(new_state, sub_set).items():
            overrides[i] = value if not isinstance(value, Mapping) else \
                {p: v for p, v in value.items() if p in constrained}
        part = _scale_sigmas(build_problem(alignment, sub_set, build_settings(new_state, overrides, settings),
                                           audio_duration=audio_duration), new_state)
        if part.n_frames != old_problem.n_frames or part.parameter_names != constrained:
            return None
        rebuilt = dict(zip(constrained, part.parameters))
    silences_of = _pause_silences(alignment, viseme_set, n_frames, float(new_state.settings.fps),
                                  build_settings(new_state, base=settings))
    params, moved = [], {}
    for j, par in enumerate(old_problem.parameters):
        if par.name in rebuilt and par.name in constrained:
            params.append(rebuilt[par.name])
            continue
        par = rebuilt.get(par.name, par)
        if len(changed):
            targets = list(par.targets)
            for i in changed:
                targets[i] = replace(targets[i], time=float(times[i]))
            par = replace(par, targets=tuple(targets))
        silences = silences_of(par)
        params.append(par if silences == par.silences else replace(par, silences=silences))
        moved[j] = changed
    problem = Problem(fps=old_problem.fps, n_frames=old_problem.n_frames, parameters=tuple(params),
                      smoothing=old_problem.smoothing)
    return problem, times, moved
