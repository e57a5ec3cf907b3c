"""Text to phonemes and automatic timing.

- :func:`text_to_phonemes` (g2p): CMU dictionary, numbers, punctuation, letter-to-sound fallback.
- :func:`force_align` (forced_align): pocketsphinx forced alignment with checks and fallbacks, in chunks when long.
- :func:`distribute_phonemes` / :func:`detect_voiced_regions` (voiced): timing without an acoustic model.
- :mod:`espeak`: synthetic test speech with the synthesizer's phoneme timings (tests, benchmarks, demo).

Nothing heavy is loaded on import: the dictionary and the decoder load on first use.
"""

from viseme_editor.phonetics.forced_align import AlignReport, force_align, force_align_report, get_decoder
from viseme_editor.phonetics.g2p import TranscribedWord, Transcription, text_to_phonemes
from viseme_editor.phonetics.voiced import Region, detect_voiced_regions, distribute_phonemes

__all__ = [
    "AlignReport",
    "Region",
    "TranscribedWord",
    "Transcription",
    "detect_voiced_regions",
    "distribute_phonemes",
    "force_align",
    "force_align_report",
    "get_decoder",
    "text_to_phonemes",
]
