"""The 39 CMU (ARPAbet) phonemes, their classes, and helpers for stress digits.

Labels keep the dictionary's stress digit on vowels (AA1 primary, AA2 secondary, AA0 unstressed);
``base(label)`` strips it. ``"sil"`` is silence.
"""

from __future__ import annotations

SILENCE = "sil"

VOWELS = frozenset("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
DIPHTHONGS = frozenset("AW AY EY OW OY".split())
STOPS = frozenset("P B T D K G".split())
AFFRICATES = frozenset("CH JH".split())
FRICATIVES = frozenset("F V TH DH S Z SH ZH HH".split())
NASALS = frozenset("M N NG".split())
LIQUIDS = frozenset("L R".split())
GLIDES = frozenset("W Y".split())
CONSONANTS = STOPS | AFFRICATES | FRICATIVES | NASALS | LIQUIDS | GLIDES
PHONEMES = VOWELS | CONSONANTS  # the 39
assert len(PHONEMES) == 39


def base(label: str) -> str:
    """``"AA1" -> "AA"``; other labels unchanged (upper-cased)."""
    lab = label.strip().upper()
    if lab and lab[-1] in "012" and lab[:-1] in VOWELS:
        return lab[:-1]
    return lab


def stress(label: str) -> int | None:
    """The stress digit of a vowel label, or None."""
    lab = label.strip()
    if lab and lab[-1] in "012" and lab[:-1].upper() in VOWELS:
        return int(lab[-1])
    return None


def is_vowel(label: str) -> bool:
    return base(label) in VOWELS


def is_valid(label: str, *, require_stress: bool = False) -> bool:
    """True for a CMU phoneme (vowels with an optional, or with ``require_stress`` a required, digit)."""
    lab = label.strip()
    if lab == SILENCE:
        return False
    b = base(lab)
    if b not in PHONEMES or b != lab.upper()[: len(b)]:
        return False
    if b in VOWELS:
        return (lab != b) if require_stress else True
    return lab == b


def phone_class(label: str) -> str:
    """One of vowel, diphthong, stop, affricate, fricative, nasal, liquid, glide, silence, unknown."""
    if label.strip().lower() in (SILENCE, "sp", "sil", ""):
        return "silence"
    b = base(label)
    if b in DIPHTHONGS:
        return "diphthong"
    if b in VOWELS:
        return "vowel"
    for name, group in (("stop", STOPS), ("affricate", AFFRICATES), ("fricative", FRICATIVES),
                        ("nasal", NASALS), ("liquid", LIQUIDS), ("glide", GLIDES)):
        if b in group:
            return name
    return "unknown"


# Typical relative durations (a short vowel = 1.0), from the usual ordering in read English speech:
# diphthongs and tense vowels are longest, stops and flaps shortest. Used to spread phonemes over
# time when no acoustic alignment exists.
_CLASS_WEIGHT = {
    "diphthong": 1.35,
    "vowel": 1.0,
    "fricative": 0.85,
    "affricate": 0.9,
    "nasal": 0.7,
    "liquid": 0.65,
    "glide": 0.55,
    "stop": 0.6,
    "silence": 1.0,
    "unknown": 0.7,
}
_TENSE = frozenset("AA AO IY UW ER".split())
_SHORT = frozenset("AH IH UH".split())


def duration_weight(label: str) -> float:
    """Relative typical duration of a phone: vowels longer than stops; unstressed vowels shorter."""
    cls = phone_class(label)
    w = _CLASS_WEIGHT[cls]
    b = base(label)
    if cls == "vowel":
        if b in _TENSE:
            w = 1.2
        elif b in _SHORT:
            w = 0.8
    s = stress(label)
    if s == 0:
        w *= 0.7
    elif s == 1:
        w *= 1.1
    if b == "HH":
        w = 0.55
    return w
