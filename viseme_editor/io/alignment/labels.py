"""The label sets an imported phone may come from, and how labels are checked and normalised.

Every importer hands its raw labels to :func:`normalise` (when the file says which set it uses)
or :func:`classify` (when it does not). Both return canonical labels:

- ``arpabet``: the 39 CMU phonemes in upper case, a stress digit 0/1/2 kept on vowels (``AY1``),
  every silence marker (``""``, ``sil``, ``sp``, ``spn``, ``SIL``, ``<sil>``, ``pau`` ...) as ``sil``.
- ``rhubarb``: ``A``-``H`` and ``X`` (``X`` is the rest/silence shape).
- ``preston_blair``: ``AI E O U etc FV L MBP WQ rest``.
- ``oculus``: ``sil PP FF TH DD kk CH SS nn RR aa E ih oh ou`` (spelt as Oculus spells them).

Matching is case-insensitive; the canonical spelling is what the Alignment carries.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from viseme_editor.core.alignment import ARPABET, OCULUS, PRESTON_BLAIR, RHUBARB

ARPABET_VOWELS = ("AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW")
ARPABET_CONSONANTS = (
    "B", "CH", "D", "DH", "F", "G", "HH", "JH", "K", "L", "M", "N", "NG",
    "P", "R", "S", "SH", "T", "TH", "V", "W", "Y", "Z", "ZH",
)
ARPABET_PHONEMES = ARPABET_VOWELS + ARPABET_CONSONANTS  # 39
assert len(ARPABET_PHONEMES) == 39

# Markers aligners write for silence or non-speech (MFA: "", "sil", "sp", "spn"; HTK: "sil", "sp";
# pocketsphinx: "SIL"; TIMIT-style: "h#", "pau"). All become "sil".
ARPABET_SILENCE = frozenset({"", "sil", "sp", "spn", "<sil>", "pau", "h#", "#", "silence", "<eps>"})

RHUBARB_SHAPES = ("A", "B", "C", "D", "E", "F", "G", "H", "X")
PRESTON_BLAIR_SHAPES = ("AI", "E", "O", "U", "etc", "FV", "L", "MBP", "WQ", "rest")
OCULUS_VISEMES = ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")

SILENCE = {ARPABET: "sil", RHUBARB: "X", PRESTON_BLAIR: "rest", OCULUS: "sil"}

_ARPABET_RE = re.compile(r"^([A-Z]{1,2})([012]?)$")


def _table(names: Iterable[str]) -> dict[str, str]:
    return {n.lower(): n for n in names}


_RHUBARB = _table(RHUBARB_SHAPES)
_PRESTON = _table(PRESTON_BLAIR_SHAPES)
_OCULUS = _table(OCULUS_VISEMES)
_VOWELS = frozenset(ARPABET_VOWELS)
_PHONEMES = frozenset(ARPABET_PHONEMES)

DESCRIPTION = {
    ARPABET: "an ARPAbet (CMU) phoneme such as AA1, M or sil",
    RHUBARB: "a Rhubarb mouth shape A-H or X",
    PRESTON_BLAIR: "a Preston Blair shape (AI E O U etc FV L MBP WQ rest)",
    OCULUS: "an Oculus viseme (sil PP FF TH DD kk CH SS nn RR aa E ih oh ou)",
}


def canonical(label: str, label_set: str) -> str | None:
    """The canonical spelling of ``label`` in ``label_set``, or None if it does not belong there."""
    text = label.strip()
    low = text.lower()
    if label_set == ARPABET:
        if low in ARPABET_SILENCE:
            return "sil"
        m = _ARPABET_RE.match(text.upper())
        if not m:
            return None
        base, stress = m.groups()
        if base not in _PHONEMES:
            return None
        if stress and base not in _VOWELS:
            return None  # stress digits belong to vowels only
        return base + stress
    if label_set == RHUBARB:
        return "X" if low == "" else _RHUBARB.get(low)
    if label_set == PRESTON_BLAIR:
        return "rest" if low == "" else _PRESTON.get(low)
    if label_set == OCULUS:
        return "sil" if low == "" else _OCULUS.get(low)
    raise ValueError(f"unknown label set {label_set!r}")


# Order in which classify() tries the sets when the file does not say: phonetic files first.
CLASSIFY_ORDER = (ARPABET, OCULUS, PRESTON_BLAIR, RHUBARB)


def classify(labels: Iterable[str], order: tuple[str, ...] = CLASSIFY_ORDER) -> tuple[str | None, str | None]:
    """Pick the first label set (in ``order``) that holds every label.

    Returns ``(label_set, None)`` on success, or ``(None, first_bad_label)`` where the bad label is
    the first one that is not in the first set of ``order`` (the one the user most likely meant).
    """
    labels = list(labels)
    for label_set in order:
        if all(canonical(lab, label_set) is not None for lab in labels):
            return label_set, None
    first = order[0]
    for lab in labels:
        if canonical(lab, first) is None:
            return None, lab
    return None, labels[0] if labels else ""  # pragma: no cover - every label fits the first set
