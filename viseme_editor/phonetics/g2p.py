"""Text to phonemes: tokenise a transcript, expand numbers, look words up in the CMU dictionary,
and guess the rest from spelling with a warning that names the word.

    >>> t = text_to_phonemes("My name is not Baldy.")
    >>> [(w.text, w.phonemes, w.source) for w in t.words][-1]
    ('baldy', ('B', 'AO1', 'L', 'D', 'IY0'), 'fallback')
    >>> t.warnings
    ('"baldy" is not in the pronunciation dictionary; guessed from its spelling as B AO1 L D IY0',)

Tokenisation
------------
* Unicode is normalised (NFKC); curly quotes become ``'``; accents are dropped for lookup (café ->
  cafe); dashes and ``, . ; : ! ?`` separate words and mark a likely pause after the word before.
* Words keep their apostrophes when the dictionary has them (don't, o'clock, 'cause); otherwise
  ``'s`` / ``s'`` (baldy's, dogs'), ``n't``, ``'ll``, ``'re``, ``'ve``, ``'d``, ``'m`` are added to
  the pronunciation of the stem by the regular rules (S after a voiceless sound, IH0 Z after a
  sibilant, Z otherwise).
* Hyphenated words stay whole when the dictionary has them (twenty-one), else split (well-meaning
  -> well meaning).
* Digits are expanded by :mod:`viseme_editor.phonetics.numbers` (integers, decimals, ordinals,
  years, currency, percent, clock times); ``&``, ``+``, ``=``, ``@`` and ``%`` on their own are read
  as words.
* Words the dictionary lacks: all-capital abbreviations of up to five letters (FBI is in the
  dictionary, XJT is not) and short words without vowel letters (mp, tv) are spelled out letter by
  letter; the rest go through :mod:`viseme_editor.phonetics.lts`. Both give a warning naming the word.

Every word records its ``source``: ``"dictionary"`` (possibly with a regular suffix),
``"fallback"`` (letter-to-sound rules or spelled out), or ``"user"`` (from ``overrides``).
"""

from __future__ import annotations

import logging
import re
import unicodedata
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

from viseme_editor.phonetics import cmu
from viseme_editor.phonetics.arpabet import base, is_valid
from viseme_editor.phonetics.lts import letters_to_phonemes
from viseme_editor.phonetics.numbers import expand_number, has_digit

__all__ = ["TranscribedWord", "Transcription", "text_to_phonemes", "pronounce_word", "DICTIONARY", "FALLBACK", "USER"]

log = logging.getLogger(__name__)

DICTIONARY = "dictionary"
FALLBACK = "fallback"
USER = "user"


@dataclass(frozen=True)
class TranscribedWord:
    """One spoken word: ``text`` is what is said (lower case), ``token`` where it came from in the text."""

    text: str
    phonemes: tuple[str, ...]
    source: str  # "dictionary", "fallback" or "user"
    token: str = ""  # the original token ("1984" for the word "nineteen", "Baldy's" for "baldy's")
    pause_after: bool = False  # punctuation follows: a likely pause
    alternatives: tuple[tuple[str, ...], ...] = ()  # further dictionary pronunciations

    @property
    def from_dictionary(self) -> bool:
        return self.source == DICTIONARY


@dataclass(frozen=True)
class Transcription:
    text: str
    words: tuple[TranscribedWord, ...]
    warnings: tuple[str, ...] = field(default=())

    @property
    def phonemes(self) -> tuple[str, ...]:
        return tuple(p for w in self.words for p in w.phonemes)

    @property
    def fallback_words(self) -> tuple[str, ...]:
        """Words whose pronunciation was guessed (not from the dictionary)."""
        return tuple(w.text for w in self.words if w.source == FALLBACK)

    def replace_word(self, index: int, phonemes: Sequence[str]) -> "Transcription":
        """A copy with word ``index`` given the user's pronunciation."""
        phon = _check_phonemes(phonemes, f"word {index}")
        words = list(self.words)
        w = words[index]
        words[index] = TranscribedWord(w.text, phon, USER, w.token, w.pause_after, w.alternatives)
        return Transcription(self.text, tuple(words), self.warnings)


_APOSTROPHES = dict.fromkeys(map(ord, "\u2019\u2018\u02bc\u0060\u00b4\u2032"), "'")
_DASHES = re.compile(r"[\u2010-\u2015\u2212]|--+")
_PAUSE_PUNCT = set(",.;:!?\u2026")
_SYMBOL_WORDS = {"&": ["and"], "+": ["plus"], "=": ["equals"], "@": ["at"], "%": ["percent"]}
# Letter names for spelling out abbreviations (our own transcriptions in ARPAbet).
_LETTER_NAMES = {
    "a": ("EY1",), "b": ("B", "IY1"), "c": ("S", "IY1"), "d": ("D", "IY1"), "e": ("IY1",),
    "f": ("EH1", "F"), "g": ("JH", "IY1"), "h": ("EY1", "CH"), "i": ("AY1",), "j": ("JH", "EY1"),
    "k": ("K", "EY1"), "l": ("EH1", "L"), "m": ("EH1", "M"), "n": ("EH1", "N"), "o": ("OW1",),
    "p": ("P", "IY1"), "q": ("K", "Y", "UW1"), "r": ("AA1", "R"), "s": ("EH1", "S"), "t": ("T", "IY1"),
    "u": ("Y", "UW1"), "v": ("V", "IY1"), "w": ("D", "AH1", "B", "AH0", "L", "Y", "UW0"), "x": ("EH1", "K", "S"),
    "y": ("W", "AY1"), "z": ("Z", "IY1"),
}
_VOICELESS_END = {"P", "T", "K", "F", "TH"}
_SIBILANT_END = {"S", "Z", "SH", "ZH", "CH", "JH"}
_CONTRACTIONS = (("n't", ("N", "T")), ("'ll", ("L",)), ("'re", ("ER0",)), ("'ve", ("V",)), ("'d", ("D",)), ("'m", ("M",)))


def _check_phonemes(phonemes: Sequence[str], what: str) -> tuple[str, ...]:
    phon = tuple(str(p).strip().upper() for p in phonemes)
    bad = [p for p in phon if not is_valid(p)]
    if bad or not phon:
        raise ValueError(f"{what}: not ARPAbet phonemes: {' '.join(bad) if bad else '(empty)'}")
    return phon


def _strip_accents(s: str) -> str:
    return "".join(c for c in unicodedata.normalize("NFKD", s) if not unicodedata.combining(c))


def _suffix_s(phonemes: tuple[str, ...]) -> tuple[str, ...]:
    last = base(phonemes[-1]) if phonemes else ""
    if last in _SIBILANT_END:
        return phonemes + ("IH0", "Z")
    if last in _VOICELESS_END:
        return phonemes + ("S",)
    return phonemes + ("Z",)


def _spell(letters: str) -> tuple[str, ...]:
    out: list[str] = []
    for c in letters.lower():
        out.extend(_LETTER_NAMES.get(c, ()))
    return tuple(out)


def pronounce_word(word: str, *, original: str | None = None) -> tuple[tuple[str, ...], str, tuple[tuple[str, ...], ...], str | None]:
    """(phonemes, source, alternatives, warning or None) for one lower-case word.

    ``original`` is the word as written (its capitals tell an abbreviation). Phonemes are () if the
    word has nothing pronounceable.
    """
    w = word.lower()
    prons = cmu.pronunciations(w)
    if prons:
        return prons[0], DICTIONARY, prons[1:], None
    # possessives and contractions of dictionary (or guessable) stems
    stem, extra = None, ()
    if w.endswith("'s") and len(w) > 2:
        stem, extra = w[:-2], "s"
    elif w.endswith("s'") and len(w) > 2:
        stem, extra = w[:-1], ""
    else:
        for suffix, ph in _CONTRACTIONS:
            if w.endswith(suffix) and len(w) > len(suffix):
                stem, extra = w[: -len(suffix)], ph
                break
    if stem is not None:
        sp, ssrc, _alts, swarn = pronounce_word(stem, original=(original or w)[: len(stem)])
        if sp:
            phon = _suffix_s(sp) if extra == "s" else sp + tuple(extra)
            if ssrc == DICTIONARY:
                return phon, DICTIONARY, (), None
            warn = (f'"{w}" is not in the pronunciation dictionary; guessed from its spelling as {" ".join(phon)}')
            return phon, FALLBACK, (), warn
    letters = re.sub(r"[^a-z]", "", w)
    if not letters:
        return (), FALLBACK, (), None
    orig_letters = re.sub(r"[^A-Za-z]", "", original or "")
    if (orig_letters.isupper() and 2 <= len(orig_letters) <= 5) or (not re.search("[aeiouy]", letters) and len(letters) <= 5):
        phon = _spell(letters)
        return phon, FALLBACK, (), f'"{w}" is not in the pronunciation dictionary; spelled out as letters: {" ".join(phon)}'
    phon = letters_to_phonemes(letters)
    return phon, FALLBACK, (), f'"{w}" is not in the pronunciation dictionary; guessed from its spelling as {" ".join(phon)}'


def _raw_tokens(text: str) -> Iterable[tuple[str, bool]]:
    """(token, pause_after) with surrounding punctuation removed."""
    text = unicodedata.normalize("NFKC", text).translate(_APOSTROPHES)
    text = _DASHES.sub(" , ", text)
    text = text.replace("\u2026", " , ")
    # Separate sentence punctuation from words but keep it inside number forms (3.14, 1,000, 10:30).
    for chunk in text.split():
        # brackets and quotes are never part of a word
        chunk = re.sub(r"[\"()\[\]{}<>\u00ab\u00bb\u201c\u201d\u201e*_~^|\\]", " ", chunk)
        for piece in chunk.split():
            pause = False
            # trailing punctuation (but a trailing '.' after a digit run with more digits is a decimal point)
            while piece and (piece[-1] in _PAUSE_PUNCT or piece[-1] in "'"):
                if piece[-1] == "'" and piece[:-1].lower().endswith("s") and len(piece) > 2:
                    break  # plural possessive: dogs'
                if piece[-1] in _PAUSE_PUNCT:
                    pause = True
                piece = piece[:-1]
            while piece and (piece[0] in _PAUSE_PUNCT or piece[0] == "'"):
                if piece[0] == "'" and cmu.pronunciations(piece.lower()):
                    break  # 'cause, 'em
                if piece[0] == "." and piece[1:2].isdigit():
                    break  # .5
                piece = piece[1:]
            if piece:
                # punctuation inside a token that is not a number form splits it: "yes,no" "end.Next"
                if not has_digit(piece) and re.search(r"[,;:!?.]", piece) and not cmu.pronunciations(piece.lower()):
                    parts = [p for p in re.split(r"[,;:!?.]+", piece) if p]
                    for k, p in enumerate(parts):
                        yield p, (k < len(parts) - 1) or pause
                    continue
                yield piece, pause
            elif pause:
                yield "", True  # lone punctuation: marks a pause after the previous word


def text_to_phonemes(text: str, *, overrides: Mapping[str, Sequence[str]] | None = None) -> Transcription:
    """Words of ``text`` with ARPAbet phonemes (stress digits kept) and where each came from.

    ``overrides`` maps lower-case words to pronunciations the user chose; they win over the dictionary.
    Warnings (one per distinct guessed word) are returned in ``Transcription.warnings`` and logged.
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")
    user = {k.lower(): _check_phonemes(v, f"override for {k!r}") for k, v in (overrides or {}).items()}
    words: list[TranscribedWord] = []
    warnings: list[str] = []
    seen_warn: set[str] = set()

    def add(spoken: str, token: str, pause: bool, original: str | None = None) -> None:
        spoken = spoken.lower()
        if spoken in user:
            words.append(TranscribedWord(spoken, user[spoken], USER, token, pause))
            return
        phon, src, alts, warn = pronounce_word(spoken, original=original)
        if not phon:
            msg = f'"{token}" has nothing pronounceable in it; skipped'
            if msg not in seen_warn:
                seen_warn.add(msg)
                warnings.append(msg)
            if pause and words:
                words[-1] = _with_pause(words[-1])
            return
        if warn and warn not in seen_warn:
            seen_warn.add(warn)
            warnings.append(warn)
        words.append(TranscribedWord(spoken, phon, src, token, pause, alts))

    for token, pause in _raw_tokens(text):
        if not token:
            if words:
                words[-1] = _with_pause(words[-1])
            continue
        if token in _SYMBOL_WORDS:
            for k, sw in enumerate(_SYMBOL_WORDS[token]):
                add(sw, token, pause and k == len(_SYMBOL_WORDS[token]) - 1)
            continue
        if has_digit(token):
            pieces = [p for p in re.split(r"(?<=.)-", token) if p]
            if len(pieces) > 1 and not all(re.fullmatch(r"[\d.,]+", p) for p in pieces):
                expanded = [x for p in pieces for x in (expand_number(p) or [p])]  # 21st-century
            else:
                expanded = expand_number(token) or []
            parts: list[tuple[str, str]] = []
            for piece in expanded:
                for sub in re.split(r"[-/\s]+", piece):
                    if sub:
                        parts.append((sub, sub))
        else:
            ascii_token = _strip_accents(token)
            lower = ascii_token.lower()
            if "-" in lower or "/" in lower:
                if cmu.pronunciations(lower):
                    parts = [(lower, ascii_token)]
                else:
                    parts = [(p, p) for p in re.split(r"[-/]+", ascii_token) if p]
            else:
                parts = [(lower, ascii_token)]
        for k, (spoken, original) in enumerate(parts):
            spoken = spoken.strip("'") if not cmu.pronunciations(spoken.lower()) and not spoken.lower().endswith("s'") else spoken
            if not spoken:
                continue
            add(spoken, token, pause and k == len(parts) - 1, original)
    for msg in warnings:
        log.warning("%s", msg)
    return Transcription(text, tuple(words), tuple(warnings))


def _with_pause(w: TranscribedWord) -> TranscribedWord:
    return TranscribedWord(w.text, w.phonemes, w.source, w.token, True, w.alternatives)
