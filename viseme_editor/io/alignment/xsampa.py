"""X-SAMPA phone labels, read by turning them into IPA (then :mod:`.ipa` reads them).

X-SAMPA writes IPA in ASCII: ``@`` ə, ``{`` æ, ``r\\`` ɹ, ``tS`` tʃ, ``:`` length, ``"`` primary
stress, ``_h`` aspiration and so on (the table below). Its capitals mean other sounds than
ARPAbet's (``S`` is ʃ, ``T`` θ, ``D`` ð, ``N`` ŋ), so a file is only read as X-SAMPA when ARPAbet
does not hold its labels and one of them has a mark that only X-SAMPA writes (``@ { } \\ ` : "`` ...):
a typing slip in an ARPAbet file is reported, not silently read as another alphabet.
"""

from __future__ import annotations

from .ipa import read_ipa

# Longest symbols first where they share a beginning (r\` before r\ before r).
_SYMBOLS: dict[str, str] = {
    # vowels
    "i": "i", "y": "y", "1": "ɨ", "}": "ʉ", "M": "ɯ", "u": "u", "I": "ɪ", "Y": "ʏ", "U": "ʊ", "e": "e",
    "2": "ø", "@\\": "ɘ", "8": "ɵ", "7": "ɤ", "o": "o", "@`": "ɚ", "@": "ə", "E": "ɛ", "9": "œ", "3`": "ɝ",
    "3\\": "ɞ", "3": "ɜ", "V": "ʌ", "O": "ɔ", "{": "æ", "6": "ɐ", "a": "a", "&": "ɶ", "A": "ɑ", "Q": "ɒ",
    "I\\": "ᵻ",
    # consonants
    "p": "p", "b": "b", "t`": "ʈ", "t": "t", "d`": "ɖ", "d": "d", "c": "c", "J\\": "ɟ", "k": "k", "g": "ɡ",
    "q": "q", "G\\": "ɢ", "?\\": "ʕ", "?": "ʔ", "m": "m", "F": "ɱ", "n`": "ɳ", "n": "n", "J": "ɲ", "N\\": "ɴ",
    "N": "ŋ", "B\\": "ʙ", "r\\`": "ɻ", "r\\": "ɹ", "r`": "ɽ", "r": "r", "R\\": "ʀ", "4": "ɾ", "p\\": "ɸ",
    "B": "β", "f": "f", "v\\": "ʋ", "P": "ʋ", "v": "v", "T": "θ", "D": "ð", "s`": "ʂ", "s\\": "ɕ", "s": "s",
    "z`": "ʐ", "z\\": "ʑ", "z": "z", "S": "ʃ", "Z": "ʒ", "C": "ç", "j\\": "ʝ", "x\\": "ɧ", "x": "x",
    "G": "ɣ", "X\\": "ħ", "X": "χ", "R": "ʁ", "h\\": "ɦ", "h": "h", "K\\": "ɮ", "K": "ɬ", "j": "j",
    "M\\": "ɰ", "l`": "ɭ", "L\\": "ʟ", "l": "l", "L": "ʎ", "5": "ɫ", "w": "w", "W": "ʍ", "H": "ɥ",
    # marks
    ":": "ː", '"': "ˈ", "%": "ˌ", "_h": "ʰ", "_j": "ʲ", "'": "ʲ", "_w": "ʷ", "=": "\u0329", "_=": "\u0329",
    "~": "\u0303", "_~": "\u0303", "_d": "\u032a", "_0": "\u0325", "_^": "\u032f", "`": "˞", "_G": "ˠ",
    "_?\\": "ˤ", "_>": "ʼ", "_}": "\u031a", "-": "",
}
_LONGEST = max(len(k) for k in _SYMBOLS)
# marks only X-SAMPA writes (an ARPAbet or Preston Blair file never holds them)
SIGNS = frozenset('@{}\\`:"%=~&?_3456789')


def to_ipa(label: str) -> str | None:
    """The IPA spelling of an X-SAMPA label, or None when a character is not X-SAMPA."""
    out, i = [], 0
    text = label.strip()
    while i < len(text):
        for size in range(min(_LONGEST, len(text) - i), 0, -1):
            piece = text[i:i + size]
            if piece in _SYMBOLS:
                out.append(_SYMBOLS[piece])
                i += size
                break
        else:
            return None
    return "".join(out) or None


def read_xsampa(label: str) -> tuple[str, bool] | None:
    """``(ARPAbet label, approximated)`` as :func:`.ipa.read_ipa` gives for the label's IPA."""
    ipa = to_ipa(label)
    return None if ipa is None else read_ipa(ipa)


def looks_like_xsampa(labels: list[str]) -> bool:
    return any(ch in SIGNS for label in labels for ch in label)
