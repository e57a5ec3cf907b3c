"""Mouth-parameter space, viseme sets (JSON data, validated on load) and the solver-problem builder.

    from viseme_editor.visemes import load_viseme_set, build_problem, BuildSettings
    vs = load_viseme_set()                      # bundled resources/visemes/default.json
    problem = build_problem(alignment, vs, BuildSettings(fps=30, constraint=1.0))

The builder (and with it `solver`) is imported on first use, so loading a set does not need the solver.
"""

from typing import Any

from .viseme_set import (
    ARPABET_PHONEMES,
    ARPABET_VOWELS,
    SCHEMA_VERSION,
    SILENCE,
    ParameterSpace,
    ParameterSpec,
    Viseme,
    VisemeSet,
    bundled_path,
    load_parameter_space,
    load_viseme_set,
    parse_viseme_set,
)

_BUILDER_NAMES = ("BuildSettings", "build_problem", "resolve_track", "target_time", "target_times", "gap_times",
                  "clip_frames")


def __getattr__(name: str) -> Any:
    if name in _BUILDER_NAMES:
        from . import builder

        return getattr(builder, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ARPABET_PHONEMES", "ARPABET_VOWELS", "SCHEMA_VERSION", "SILENCE", "ParameterSpace", "ParameterSpec",
    "Viseme", "VisemeSet", "bundled_path", "load_parameter_space", "load_viseme_set", "parse_viseme_set",
    *_BUILDER_NAMES,
]
