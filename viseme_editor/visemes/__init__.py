"""Mouth-parameter space, viseme sets (JSON data, validated on load) and the solver-problem builder."""

from .viseme_set import (
    ARPABET_PHONEMES,
    ARPABET_VOWELS,
    SCHEMA_VERSION,
    SILENCE,
    ParameterSpace,
    ParameterSpec,
    Viseme,
    VisemeSet,
    load_parameter_space,
    load_viseme_set,
    parse_viseme_set,
)

__all__ = [
    "ARPABET_PHONEMES", "ARPABET_VOWELS", "SCHEMA_VERSION", "SILENCE", "ParameterSpace", "ParameterSpec",
    "Viseme", "VisemeSet", "load_parameter_space", "load_viseme_set", "parse_viseme_set",
]
