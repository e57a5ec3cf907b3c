"""IPA phone labels read as ARPAbet, so that every viseme set's ARPAbet visemes apply.

Two steps, both deterministic:

1. **The table** (:data:`ENGLISH`): English's IPA inventory as Montreal Forced Aligner's
   ``english_mfa`` model and praatio's examples write it, each symbol with the CMU phoneme a
   dictionary would give (``ɹ`` R, ``ə`` AH0, ``ɐ`` AH0, ``tʃ`` CH, ``ɾ`` D as ARPAbet's flap ``DX``,
   ``ʔ`` HH as ARPAbet's ``Q``, ``ɚ`` ER0, ``aj`` AY ...). Before the look-up a label loses what does
   not change the mouth's shape in English: stress marks ``ˈ ˌ`` (kept as the stress digit 1/2),
   length ``ː ˑ``, tie bars ``͡ ͜``, aspiration ``ʰ``, palatalisation ``ʲ``, labialisation ``ʷ``,
   velarisation ``ˠ``, the syllabic, dental, non-syllabic, voiceless and unreleased marks.
2. **Features** for every other IPA symbol (other languages): a consonant's place, manner and
   voicing, a vowel's height, backness and rounding, matched to the nearest ARPAbet phoneme with
   the same weighting a viewer would use (the lips first: place and rounding weigh most). Other
   diacritics (nasalisation, creak ...) are dropped there. A symbol sequence the table does not
   know (``ts``, ``ai``) is read by its parts: a vowel sequence by its first vowel (the nucleus),
   stop + fricative by the fricative; other clusters are not one phone and not read. What was read this way is reported by :func:`approximation`
   so the importer can name it in a note.

A label that holds anything that is not IPA (a digit, Latin capitals, punctuation) is not IPA.
"""

from __future__ import annotations

import unicodedata

# Stress marks: primary and secondary (the apostrophe and comma some tools type for them).
_PRIMARY = ("ˈ", "'")
_SECONDARY = ("ˌ",)
# Marks removed before the table look-up: they do not change which English viseme a phone takes.
_SILENT_MODIFIERS = "ːˑ͜͡ʰʲʷˠˤʼ˞"
_SILENT_COMBINING = "\u0329\u030d\u032a\u032f\u0311\u0325\u030a\u031a\u033a\u033b\u0361\u035c"

# The table: IPA (without the marks above) -> CMU phoneme. Vowels without a digit take the
# file's stress mark, or none; reduced vowels are AH0/ER0/IH0 as the CMU dictionary writes them.
ENGLISH: dict[str, str] = {
    # monophthongs
    "i": "IY", "ɪ": "IH", "e": "EY", "ɛ": "EH", "æ": "AE", "a": "AA", "ɑ": "AA", "ɒ": "AA",
    "ɔ": "AO", "o": "OW", "ʊ": "UH", "u": "UW", "ʉ": "UW", "ʌ": "AH", "ə": "AH0", "ɐ": "AH0",
    "ɜ": "ER", "ɝ": "ER", "ɚ": "ER0", "ɨ": "IH0", "ᵻ": "IH0", "ɵ": "OW",
    # diphthongs (MFA writes the off-glide as j/w, praatio's and dictionary IPA as ɪ/ʊ)
    "ej": "EY", "eɪ": "EY", "aj": "AY", "aɪ": "AY", "ɑɪ": "AY", "aw": "AW", "aʊ": "AW",
    "ɔj": "OY", "ɔɪ": "OY", "ow": "OW", "oʊ": "OW", "əw": "OW", "əʊ": "OW",
    "ɪə": "IH", "eə": "EH", "ɛə": "EH", "ʊə": "UH",
    # consonants
    "p": "P", "b": "B", "t": "T", "d": "D", "k": "K", "c": "K", "ɡ": "G", "g": "G", "ɟ": "G",
    "ʔ": "HH", "tʃ": "CH", "dʒ": "JH", "f": "F", "v": "V", "θ": "TH", "ð": "DH", "s": "S", "z": "Z",
    "ʃ": "SH", "ʒ": "ZH", "h": "HH", "ç": "HH", "m": "M", "ɱ": "F", "n": "N", "ɲ": "N", "ŋ": "NG",
    "l": "L", "ɫ": "L", "ʎ": "L", "ɹ": "R", "r": "R", "ɾ": "D", "ɾ̃": "N", "j": "Y", "w": "W", "ʍ": "W",
}

# --- features for the rest of the IPA chart -------------------------------------------------

_PLACES = {  # front of the mouth first: the distance between places is what a viewer sees
    "bilabial": 0, "labiodental": 1, "dental": 2, "alveolar": 3, "postalveolar": 4, "retroflex": 3.5,
    "palatal": 5, "velar": 6, "uvular": 7, "pharyngeal": 8, "glottal": 9,
}
_STRICTURE = {"stop": 0, "flap": 0.5, "affricate": 1, "fricative": 2, "trill": 2.5, "approximant": 3}

# symbol: (place, manner, voiced, nasal, lateral, rounded)
_CONSONANTS: dict[str, tuple[str, str, bool, bool, bool, bool]] = {}


def _c(symbols: str, place: str, manner: str, nasal: bool = False, lateral: bool = False,
       rounded: bool = False) -> None:
    """Register voiceless/voiced pairs: ``symbols`` alternates voiceless, voiced ("-" for none)."""
    for i, sym in enumerate(symbols.split()):
        if sym != "-":
            _CONSONANTS[sym] = (place, manner, i % 2 == 1, nasal, lateral, rounded)


_c("p b", "bilabial", "stop"); _c("t d", "alveolar", "stop"); _c("ʈ ɖ", "retroflex", "stop")
_c("c ɟ", "palatal", "stop"); _c("k ɡ", "velar", "stop"); _c("q ɢ", "uvular", "stop")
_c("ʔ -", "glottal", "stop"); _c("- ɓ", "bilabial", "stop"); _c("- ɗ", "alveolar", "stop")
_c("- ʄ", "palatal", "stop"); _c("- ɠ", "velar", "stop"); _c("- ʛ", "uvular", "stop")
_c("ʘ -", "bilabial", "stop"); _c("ǀ -", "dental", "stop"); _c("ǃ -", "postalveolar", "stop")
_c("ǂ -", "palatal", "stop"); _c("ǁ -", "alveolar", "stop", lateral=True)
_c("- m", "bilabial", "stop", nasal=True); _c("- ɱ", "labiodental", "stop", nasal=True)
_c("- n", "alveolar", "stop", nasal=True); _c("- ɳ", "retroflex", "stop", nasal=True)
_c("- ɲ", "palatal", "stop", nasal=True); _c("- ŋ", "velar", "stop", nasal=True)
_c("- ɴ", "uvular", "stop", nasal=True)
_c("- ʙ", "bilabial", "trill"); _c("- r", "alveolar", "trill"); _c("- ʀ", "uvular", "trill")
_c("- ⱱ", "labiodental", "flap"); _c("- ɾ", "alveolar", "flap"); _c("- ɽ", "retroflex", "flap")
_c("- ɺ", "alveolar", "flap", lateral=True)
_c("ɸ β", "bilabial", "fricative"); _c("f v", "labiodental", "fricative"); _c("θ ð", "dental", "fricative")
_c("s z", "alveolar", "fricative"); _c("ʃ ʒ", "postalveolar", "fricative"); _c("ʂ ʐ", "retroflex", "fricative")
_c("ɕ ʑ", "postalveolar", "fricative"); _c("ç ʝ", "palatal", "fricative"); _c("x ɣ", "velar", "fricative")
_c("χ ʁ", "uvular", "fricative"); _c("ħ ʕ", "pharyngeal", "fricative"); _c("h ɦ", "glottal", "fricative")
_c("ɬ ɮ", "alveolar", "fricative", lateral=True); _c("ɧ -", "velar", "fricative")
_c("ʍ w", "velar", "approximant", rounded=True); _c("- ɥ", "palatal", "approximant", rounded=True)
_c("- ʋ", "labiodental", "approximant"); _c("- ɹ", "alveolar", "approximant")
_c("- ɻ", "retroflex", "approximant"); _c("- j", "palatal", "approximant"); _c("- ɰ", "velar", "approximant")
_c("- l", "alveolar", "approximant", lateral=True); _c("- ɫ", "velar", "approximant", lateral=True)
_c("- ɭ", "retroflex", "approximant", lateral=True); _c("- ʎ", "palatal", "approximant", lateral=True)
_c("- ʟ", "velar", "approximant", lateral=True)
_c("tʃ dʒ", "postalveolar", "affricate"); _c("ts dz", "alveolar", "affricate")
_c("tɕ dʑ", "postalveolar", "affricate"); _c("pf -", "labiodental", "affricate")

# symbol: (height 0 close .. 6 open, backness 0 front .. 2 back, rounded)
_VOWELS: dict[str, tuple[float, float, bool]] = {
    "i": (0, 0, False), "y": (0, 0, True), "ɨ": (0, 1, False), "ʉ": (0, 1, True), "ɯ": (0, 2, False),
    "u": (0, 2, True), "ɪ": (1, 0.3, False), "ʏ": (1, 0.3, True), "ʊ": (1, 1.7, True),
    "e": (2, 0, False), "ø": (2, 0, True), "ɘ": (2, 1, False), "ɵ": (2, 1, True), "ɤ": (2, 2, False),
    "o": (2, 2, True), "ə": (3, 1, False), "ɛ": (4, 0, False), "œ": (4, 0, True), "ɜ": (4, 1, False),
    "ɞ": (4, 1, True), "ʌ": (4, 2, False), "ɔ": (4, 2, True), "æ": (5, 0, False), "ɐ": (5, 1, False),
    "a": (6, 0, False), "ɶ": (6, 0, True), "ɑ": (6, 2, False), "ɒ": (6, 2, True),
}

_ARPABET_CONSONANTS = {
    "P": ("bilabial", "stop", False, False, False, False), "B": ("bilabial", "stop", True, False, False, False),
    "M": ("bilabial", "stop", True, True, False, False), "F": ("labiodental", "fricative", False, False, False, False),
    "V": ("labiodental", "fricative", True, False, False, False), "TH": ("dental", "fricative", False, False, False, False),
    "DH": ("dental", "fricative", True, False, False, False), "T": ("alveolar", "stop", False, False, False, False),
    "D": ("alveolar", "stop", True, False, False, False), "N": ("alveolar", "stop", True, True, False, False),
    "S": ("alveolar", "fricative", False, False, False, False), "Z": ("alveolar", "fricative", True, False, False, False),
    "L": ("alveolar", "approximant", True, False, True, False), "R": ("alveolar", "approximant", True, False, False, False),
    "SH": ("postalveolar", "fricative", False, False, False, True), "ZH": ("postalveolar", "fricative", True, False, False, True),
    "CH": ("postalveolar", "affricate", False, False, False, True), "JH": ("postalveolar", "affricate", True, False, False, True),
    "Y": ("palatal", "approximant", True, False, False, False), "K": ("velar", "stop", False, False, False, False),
    "G": ("velar", "stop", True, False, False, False), "NG": ("velar", "stop", True, True, False, False),
    "W": ("velar", "approximant", True, False, False, True), "HH": ("glottal", "fricative", False, False, False, False),
}
_ARPABET_VOWELS = {
    "IY": (0, 0, False), "IH": (1, 0.3, False), "EY": (2, 0, False), "EH": (4, 0, False), "AE": (5, 0, False),
    "AA": (6, 2, False), "AO": (4, 2, True), "OW": (2, 2, True), "UH": (1, 1.7, True), "UW": (0, 2, True),
    "AH": (4, 1.5, False), "ER": (3, 1, True),
}


def _consonant_distance(a: tuple, b: tuple) -> float:
    place_a, manner_a, voiced_a, nasal_a, lateral_a, round_a = a
    place_b, manner_b, voiced_b, nasal_b, lateral_b, round_b = b
    return (2.0 * abs(_PLACES[place_a] - _PLACES[place_b])
            + 2.0 * abs(_STRICTURE[manner_a] - _STRICTURE[manner_b])
            + 2.0 * (nasal_a != nasal_b) + 1.0 * (lateral_a != lateral_b)
            + 3.0 * (round_a != round_b) + 0.25 * (voiced_a != voiced_b))


def _vowel_distance(a: tuple, b: tuple) -> float:
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) + 2.5 * (a[2] != b[2])


def _nearest_consonant(features: tuple) -> str:
    return min(_ARPABET_CONSONANTS, key=lambda p: (_consonant_distance(features, _ARPABET_CONSONANTS[p]), p))


def _nearest_vowel(features: tuple) -> str:
    return min(_ARPABET_VOWELS, key=lambda p: (_vowel_distance(features, _ARPABET_VOWELS[p]), p))


# --- reading a label ------------------------------------------------------------------------


def _split_stress(text: str) -> tuple[str, str]:
    digit = ""
    out = []
    for ch in text:
        if ch in _PRIMARY:
            digit = "1"
        elif ch in _SECONDARY:
            digit = digit or "2"
        else:
            out.append(ch)
    return "".join(out), digit


def _strip(text: str, marks: str) -> str:
    return "".join(ch for ch in text if ch not in marks)


def _is_ipa_char(ch: str) -> bool:
    if ch in _PRIMARY or ch in _SECONDARY or ch in _SILENT_MODIFIERS:
        return True
    if "a" <= ch <= "z":
        return True
    if ord(ch) < 0x80:
        return False
    category = unicodedata.category(ch)
    return category in ("Ll", "Lm", "Lo", "Mn") or ch in "ǀǁǂǃ"


def _with_stress(phoneme: str, digit: str) -> str:
    if phoneme[-1:] in "012" or phoneme not in _ARPABET_VOWELS and phoneme not in ("AY", "AW", "OY"):
        return phoneme
    return phoneme + digit


def _segments(text: str) -> list[str] | None:
    """Split into known symbols, longest first (affricates and table diphthongs stay whole)."""
    out: list[str] = []
    i = 0
    while i < len(text):
        for size in (2, 1):
            piece = text[i:i + size]
            if len(piece) == size and (piece in ENGLISH or piece in _CONSONANTS or piece in _VOWELS):
                out.append(piece)
                i += size
                break
        else:
            return None
    return out


def _feature_phoneme(symbol: str) -> str | None:
    if symbol in _VOWELS:
        return _nearest_vowel(_VOWELS[symbol])
    if symbol in _CONSONANTS:
        return _nearest_consonant(_CONSONANTS[symbol])
    return None


def read_ipa(label: str) -> tuple[str, bool] | None:
    """``(ARPAbet label, approximated)`` for an IPA phone, or None when the label is not IPA.

    ``approximated`` is True when the table did not hold the phone and its features chose."""
    text = unicodedata.normalize("NFC", label.strip())
    if not text or not all(_is_ipa_char(ch) for ch in text):
        return None
    text, digit = _split_stress(text)
    text = _strip(text, _SILENT_MODIFIERS)
    if text in ENGLISH:
        return _with_stress(ENGLISH[text], digit), False
    plain = unicodedata.normalize("NFC", _strip(unicodedata.normalize("NFD", text), _SILENT_COMBINING))
    if plain in ENGLISH and plain != text and _only_silent_marks(text):
        return _with_stress(ENGLISH[plain], digit), False
    bare = "".join(ch for ch in unicodedata.normalize("NFD", text) if not unicodedata.combining(ch))
    bare = unicodedata.normalize("NFC", bare)
    for candidate in dict.fromkeys((plain, bare, text)):
        phoneme = _by_features(candidate)
        if phoneme is not None:
            return _with_stress(phoneme, digit), True
    return None


def _only_silent_marks(text: str) -> bool:
    return all(not unicodedata.combining(ch) or ch in _SILENT_COMBINING for ch in unicodedata.normalize("NFD", text))


def _by_features(text: str) -> str | None:
    if not text:
        return None
    if text in ENGLISH:
        return ENGLISH[text]
    single = _feature_phoneme(text)
    if single is not None:
        return single
    parts = _segments(text)
    if not parts:
        return None
    if len(parts) <= 3 and all(p in _VOWELS for p in parts):
        return _feature_phoneme(parts[0])  # a diphthong or a long vowel written twice: the nucleus
    if len(parts) == 2 and parts[0] in _CONSONANTS and _CONSONANTS[parts[0]][1] == "stop" \
            and parts[1] in _CONSONANTS and _CONSONANTS[parts[1]][1] == "fricative":
        return _feature_phoneme(parts[1])  # an affricate: the fricative shapes the mouth longer
    return None  # a cluster is not one phone: a typing slip, not a label to guess at


def approximation(label: str, phoneme: str) -> str:
    """How a note names one approximation: ``'x' as HH``."""
    return f"{label!r} as {phoneme}"
