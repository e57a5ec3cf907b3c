"""The label sets an imported phone may come from, and how labels are checked and normalised.

Every importer hands its raw labels to :func:`normalise` (when the file says which set it uses)
or :func:`classify` (when it does not). Both return canonical labels:

- ``arpabet``: the 39 CMU phonemes in upper case, a stress digit 0/1/2 kept on vowels (``AY1``),
  every silence marker (``""``, ``sil``, ``sp``, ``SIL``, ``<sil>``, ``pau``, ``h#`` ...) as ``sil``.
  TIMIT/Buckeye forms (``ax``, ``dx``, ``bcl`` ...: :data:`TIMIT_FORMS`) become the CMU phoneme
  they are read as, and MFA's ``spn`` (unknown speech) the neutral vowel ``AH0``.
- ``ipa``: IPA phones (Montreal Forced Aligner's IPA models, praatio's examples); they become
  ARPAbet labels through the table in :mod:`.ipa`, so an Alignment never carries ``ipa``.
- ``xsampa``: X-SAMPA phones, read through their IPA (:mod:`.xsampa`), only for files that hold
  one of X-SAMPA's own marks.
- ``rhubarb``: ``A``-``H`` and ``X`` (``X`` is the rest/silence shape).
- ``preston_blair``: ``AI E O U etc FV L MBP WQ rest``.
- ``oculus``: ``sil PP FF TH DD kk CH SS nn RR aa E ih oh ou`` (spelt as Oculus spells them).

Matching is case-insensitive; the canonical spelling is what the Alignment carries.
"""

from __future__ import annotations

from collections.abc import Iterable

from viseme_editor.core.alignment import ARPABET, OCULUS, PRESTON_BLAIR, RHUBARB

from .ipa import read_ipa
from .xsampa import looks_like_xsampa, read_xsampa

ARPABET_VOWELS = ("AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW")
ARPABET_CONSONANTS = (
    "B", "CH", "D", "DH", "F", "G", "HH", "JH", "K", "L", "M", "N", "NG",
    "P", "R", "S", "SH", "T", "TH", "V", "W", "Y", "Z", "ZH",
)
ARPABET_PHONEMES = ARPABET_VOWELS + ARPABET_CONSONANTS  # 39
assert len(ARPABET_PHONEMES) == 39

# Markers aligners write for silence or non-speech (MFA: "", "sil", "sp"; HTK: "sil", "sp";
# pocketsphinx: "SIL"; TIMIT: "h#", "pau", "epi"; Buckeye: "{B_TRANS}", noise and laughter). All
# become "sil".
ARPABET_SILENCE = frozenset({
    "", "sil", "sp", "<sil>", "pau", "h#", "#", "epi", "silence", "<eps>", "{b_trans}", "{e_trans}",
    "noise", "vocnoise", "laugh", "iver", "<noise>", "<vocnoise>", "<laugh>", "<iver>",
})

# MFA's "spn" is a spoken word the aligner could not transcribe: the person talks, so the mouth
# moves as in a neutral vowel rather than closing to rest.
SPOKEN_NOISE = "spn"
SPOKEN_NOISE_PHONE = "AH0"

# ARPAbet as written outside the CMU dictionary (TIMIT, Buckeye, HTK recipes), lower case, and the
# CMU phoneme each is read as. Closures (bcl ...) are the silent hold of their stop, with the
# stop's articulation (lips closed for bcl/pcl); reduced vowels carry stress 0.
TIMIT_FORMS = {
    "ax": "AH0", "ix": "IH0", "axr": "ER0", "ax-h": "AH0", "ux": "UW",
    "el": "L", "em": "M", "en": "N", "eng": "NG", "nx": "N", "dx": "D", "tq": "T",
    "hv": "HH", "q": "HH",
    "bcl": "B", "dcl": "D", "gcl": "G", "pcl": "P", "tcl": "T", "kcl": "K",
    # Buckeye's nasalised vowels: the vowel with an n
    **{v.lower() + "n": v for v in ("AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY",
                                    "OW", "OY", "UH", "UW")},
}

RHUBARB_SHAPES = ("A", "B", "C", "D", "E", "F", "G", "H", "X")
PRESTON_BLAIR_SHAPES = ("AI", "E", "O", "U", "etc", "FV", "L", "MBP", "WQ", "rest")
OCULUS_VISEMES = ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")

IPA = "ipa"  # read into ARPAbet labels (see .ipa); an Alignment never carries this set
XSAMPA = "xsampa"  # likewise, through IPA (see .xsampa)

SILENCE = {ARPABET: "sil", RHUBARB: "X", PRESTON_BLAIR: "rest", OCULUS: "sil"}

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
    IPA: "an IPA phone such as ɹ, ə or tʃ",
    XSAMPA: "an X-SAMPA phone such as r\\, @ or tS",
}

# Named when a file's labels fit none of the sets well (another language's phone set, say).
SUPPORTED_SETS = "ARPAbet, IPA, X-SAMPA, Rhubarb, Preston Blair, Oculus"

# A file is "of" its likely set when at most one distinct label, or at most a quarter of them, fall
# outside it (a typo or two); more than that is another phone set, such as pinyin with tone digits.
MAX_STRAY_LABELS = 1
MAX_STRAY_SHARE = 0.25


def canonical(label: str, label_set: str) -> str | None:
    """The canonical spelling of ``label`` in ``label_set``, or None if it does not belong there."""
    text = label.strip()
    low = text.lower()
    if label_set == ARPABET:
        return _arpabet(text)
    if label_set == RHUBARB:
        return "X" if low == "" else _RHUBARB.get(low)
    if label_set == PRESTON_BLAIR:
        return "rest" if low == "" else _PRESTON.get(low)
    if label_set == OCULUS:
        return "sil" if low == "" else _OCULUS.get(low)
    if label_set == IPA:
        if low in ARPABET_SILENCE or low == SPOKEN_NOISE:
            return _arpabet(low)
        read = read_ipa(text)
        return None if read is None else read[0]
    if label_set == XSAMPA:
        if low in ARPABET_SILENCE or low == SPOKEN_NOISE:
            return _arpabet(low)
        read = read_xsampa(text)
        return None if read is None else read[0]
    raise ValueError(f"unknown label set {label_set!r}")


def _arpabet(text: str) -> str | None:
    low = text.lower()
    if low in ARPABET_SILENCE:
        return "sil"
    if low == SPOKEN_NOISE:
        return SPOKEN_NOISE_PHONE
    base, stress = (low[:-1], low[-1]) if low[-1:] in ("0", "1", "2") else (low, "")
    upper = base.upper()
    if upper in _PHONEMES:
        if stress and upper not in _VOWELS:
            return None  # stress digits belong to vowels only
        return upper + stress
    mapped = TIMIT_FORMS.get(base)
    if mapped is None:
        return None
    phoneme = mapped.rstrip("012")
    if phoneme not in _VOWELS:
        return None if stress else phoneme
    return phoneme + stress if stress else mapped


# Order in which classify() tries the sets when the file does not say: phonetic files first, IPA
# last (its lower-case letters would also take in some files of the other sets).
CLASSIFY_ORDER = (ARPABET, OCULUS, PRESTON_BLAIR, RHUBARB, IPA, XSAMPA)


def label_set_of(label_set: str) -> str:
    """The label set an Alignment carries for labels read as ``label_set`` (IPA becomes ARPAbet)."""
    return ARPABET if label_set in (IPA, XSAMPA) else label_set


def _candidates(labels: list[str], order: tuple[str, ...]) -> tuple[str, ...]:
    """X-SAMPA only for files that hold one of its own marks (its capitals overlap ARPAbet's)."""
    return tuple(s for s in order if s != XSAMPA or looks_like_xsampa(labels))


def classify(labels: Iterable[str], order: tuple[str, ...] = CLASSIFY_ORDER) -> tuple[str | None, str | None]:
    """Pick the first label set (in ``order``) that holds every label.

    Returns ``(label_set, None)`` on success, or ``(None, first_bad_label)`` where the bad label is
    the first one (in the order given) outside :func:`likely_set`, the set the user most likely meant.
    """
    labels = list(labels)
    order = _candidates(labels, order)
    for label_set in order:
        if all(canonical(lab, label_set) is not None for lab in labels):
            return label_set, None
    meant = likely_set(labels, order)
    for lab in labels:
        if canonical(lab, meant) is None:
            return None, lab
    return None, labels[0] if labels else ""  # pragma: no cover - every label fits the set


def fits_a_set(labels: Iterable[str], order: tuple[str, ...] = CLASSIFY_ORDER) -> bool:
    """Whether :func:`likely_set` holds ``labels`` well enough to name it when some are unknown."""
    labels = list(dict.fromkeys(labels))
    meant = likely_set(labels, order)
    spoken = [lab for lab in labels if lab.strip().lower() not in ARPABET_SILENCE]
    stray = sum(canonical(lab, meant) is None for lab in spoken)
    return stray <= MAX_STRAY_LABELS or stray <= MAX_STRAY_SHARE * len(spoken)


def likely_set(labels: Iterable[str], order: tuple[str, ...] = CLASSIFY_ORDER) -> str:
    """The set of ``order`` that holds the most of ``labels`` (the earlier one on a tie)."""
    labels = list(labels)
    order = _candidates(labels, order)
    return max(order, key=lambda s: (sum(canonical(lab, s) is not None for lab in labels), -order.index(s)))
