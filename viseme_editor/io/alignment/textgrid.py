"""Praat TextGrid (text formats), including Montreal Forced Aligner output.

Structure relied on (Praat's "ooTextFile" text serialisation, the same for the long and the short
format): after the two header strings ``"ooTextFile"`` and ``"TextGrid"`` come, in order, the
grid's xmin and xmax, the flag ``<exists>`` (or ``<absent>``), the number of tiers, and per tier
its class string (``"IntervalTier"`` or ``"TextTier"``), its name, xmin, xmax and number of items;
an IntervalTier item is ``xmin xmax "text"``, a TextTier item is ``time "mark"``. The long format
adds labels (``xmin =``, ``intervals [3]:``, ``item []:``) that Praat itself skips; the short format
leaves them out. Strings are in double quotes, a quote inside is doubled, and a string may span
lines. ``!`` starts a comment. So one tokenizer (strings, numbers, flags; labels and ``[n]``
indices skipped) reads both formats.

Montreal Forced Aligner (2.x, through praatio) writes the long format with one IntervalTier
``"words"`` and one ``"phones"`` per speaker; with several speakers the tiers are named
``"<speaker> - words"`` and ``"<speaker> - phones"``. Silence is an empty interval (older
versions wrote ``sil``/``sp``), unknown speech is ``spn``; the ARPA models write stress digits
(``AY1``), the IPA models write IPA symbols (read through :mod:`.ipa`).
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment, Word

from . import labels as L
from ._common import (
    MAX_PHONES,
    PathLike,
    RawPhone,
    attach_words,
    finish,
    read_bytes,
    read_with,
    decode,
    resolve_labels,
)

_TOKEN_RE = re.compile(
    r'"(?P<str>(?:[^"]|"")*)"'
    r'|(?P<open>")'
    r"|(?P<flag><exists>|<absent>)"
    r"|(?P<index>\[[^\]\"\n]*\])"
    r"|(?P<comment>![^\n]*)"
    r"|(?P<num>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)"
    # written where a number belongs, these are a value (not a label to skip): read, then refused
    r"|(?P<nonfinite>[-+]?(?i:nan|inf(?:inity)?)(?![A-Za-z0-9_?]))"
    r"|(?P<word>[A-Za-z_][A-Za-z0-9_?]*)"
    r"|(?P<other>[^\s])",
)

PHONE_TIER_NAMES = ("phones", "phone", "phonemes", "phoneme", "segments")
WORD_TIER_NAMES = ("words", "word")


@dataclass
class _Tier:
    cls: str
    name: str
    items: list[tuple]  # (xmin, xmax, text, index) or (time, mark, index)
    line: int


class _Tokens:
    def __init__(self, path: PathLike, text: str) -> None:
        self.path = path
        self.text = text
        self.newlines = [m.start() for m in re.finditer("\n", text)]
        self.tokens: list[tuple[str, str, int]] = []
        for m in _TOKEN_RE.finditer(text):
            kind = m.lastgroup
            if kind in ("index", "comment", "word", "other"):
                continue
            if kind == "open":
                raise InputError(path, "a text string is opened with \" but never closed (truncated file?)",
                                 line=self.line_of(m.start()))
            value = m.group(kind) if kind != "str" else m.group("str").replace('""', '"')
            self.tokens.append((kind, value, m.start()))
            if len(self.tokens) > 4 * MAX_PHONES:
                raise InputError(path, "is too large to be a TextGrid alignment")
        self.pos = 0

    def line_of(self, offset: int) -> int:
        return bisect.bisect_left(self.newlines, offset) + 1

    def _next(self, kind: str, context: str) -> tuple[str, int]:
        if self.pos >= len(self.tokens):
            raise InputError(self.path, f"file ends early while reading {context} (truncated file?)")
        got_kind, value, offset = self.tokens[self.pos]
        self.pos += 1
        if got_kind == "nonfinite" and kind == "num":
            raise InputError(self.path, f"{context} is {value!r}, which is not a finite number",
                             line=self.line_of(offset))
        if got_kind != kind:
            want = {"str": "a quoted text", "num": "a number", "flag": "<exists> or <absent>"}[kind]
            shown = value if len(value) <= 30 else value[:27] + "..."
            raise InputError(self.path, f"expected {want} for {context}, found {shown!r}",
                             line=self.line_of(offset))
        return value, self.line_of(offset)

    def string(self, context: str) -> tuple[str, int]:
        return self._next("str", context)

    def number(self, context: str) -> float:
        return self.number_at(context)[0]

    def number_at(self, context: str) -> tuple[float, int]:
        value, line = self._next("num", context)
        number = float(value)
        if number != number or number in (float("inf"), float("-inf")):
            raise InputError(self.path, f"{context} is too large", line=line)
        return number, line

    def count(self, context: str) -> int:
        value, line = self._next("num", context)
        try:
            n = int(value)
        except ValueError:
            raise InputError(self.path, f"{context} should be a whole number, not {value!r}", line=line) from None
        if n < 0 or n > MAX_PHONES:
            raise InputError(self.path, f"{context} is {n}, which is not a sensible size", line=line)
        return n

    def flag(self, context: str) -> str:
        return self._next("flag", context)[0]


def _parse(path: PathLike, text: str) -> list[_Tier]:
    head = text.lstrip()[:200]
    if "ooBinaryFile" in head:
        raise InputError(path, "is a binary Praat file; save the TextGrid as a text file in Praat")
    if not re.match(r'\s*(?:File\s+type\s*=\s*)?"ooTextFile', text):
        raise InputError(path, 'is not a Praat TextGrid: it does not start with File type = "ooTextFile"')
    tok = _Tokens(path, text)
    file_type, line = tok.string("the file type")
    if file_type not in ("ooTextFile", "ooTextFile short"):
        raise InputError(path, f"file type is {file_type[:40]!r}, not a Praat \"ooTextFile\"", line=line)
    obj, line = tok.string("the object class")
    if obj != "TextGrid":
        raise InputError(path, f"is a Praat {obj[:40]!r} file, not a TextGrid", line=line)
    tok.number("the grid's xmin")
    tok.number("the grid's xmax")
    if tok.flag("the tiers flag") == "<absent>":
        return []
    n_tiers = tok.count("the number of tiers")
    tiers: list[_Tier] = []
    for t in range(1, n_tiers + 1):
        cls, line = tok.string(f"the class of tier {t}")
        name, _ = tok.string(f"the name of tier {t}")
        label = f"tier {t} ({name!r})"
        tok.number(f"the xmin of {label}")
        tok.number(f"the xmax of {label}")
        if cls == "IntervalTier":
            n = tok.count(f"the number of intervals of {label}")
            items = []
            for i in range(1, n + 1):
                ctx = f"interval {i} of {label}"
                xmin, iline = tok.number_at(f"the xmin of {ctx}")
                xmax = tok.number(f"the xmax of {ctx}")
                txt, _ = tok.string(f"the text of {ctx}")
                items.append((xmin, xmax, txt, i, iline))
        elif cls == "TextTier":
            n = tok.count(f"the number of points of {label}")
            items = []
            for i in range(1, n + 1):
                ctx = f"point {i} of {label}"
                time = tok.number(f"the time of {ctx}")
                mark, iline = tok.string(f"the mark of {ctx}")
                items.append((time, mark, i, iline))
        else:
            raise InputError(path, f"{label} has the unknown class {cls[:40]!r} "
                                   "(expected IntervalTier or TextTier)", line=line)
        tiers.append(_Tier(cls, name, items, line))
    return tiers


def _speaker_and_kind(name: str) -> tuple[str, str]:
    """("speaker", "phones") for "speaker - phones"; ("", "phones") for "phones"."""
    low = name.strip().lower()
    if " - " in low:
        speaker, kind = low.rsplit(" - ", 1)
        return speaker.strip(), kind.strip()
    return "", low


def _pick_phone_tier(path: PathLike, interval_tiers: list[_Tier], notes: list[str]) -> _Tier:
    named = [t for t in interval_tiers if _speaker_and_kind(t.name)[1] in PHONE_TIER_NAMES]
    if named:
        # several speakers: the first tier with the most speech (empty tiers lose)
        best = max(named, key=lambda t: sum(1 for item in t.items if item[2].strip().lower() not in L.ARPABET_SILENCE))
        if len(named) > 1:
            notes.append(f"the file has {len(named)} phone tiers; read {best.name!r} and skipped "
                         + ", ".join(repr(t.name) for t in named if t is not best))
        return best
    others = [t for t in interval_tiers if _speaker_and_kind(t.name)[1] not in WORD_TIER_NAMES]
    if len(others) == 1:
        if len(interval_tiers) > 1:
            notes.append(f"no tier is named 'phones'; read the tier {others[0].name!r} as phones")
        return others[0]
    names = ", ".join(repr(t.name) for t in interval_tiers) or "none"
    raise InputError(path, f"cannot tell which tier holds the phones (interval tiers: {names}); "
                           "name it 'phones'")


def _word_tier(interval_tiers: list[_Tier], phone_tier: _Tier) -> _Tier | None:
    speaker = _speaker_and_kind(phone_tier.name)[0]
    for t in interval_tiers:
        s, kind = _speaker_and_kind(t.name)
        if kind in WORD_TIER_NAMES and s == speaker:
            return t
    return None


def read_textgrid_text(path: PathLike, text: str) -> Alignment:
    tiers = _parse(path, text)
    notes: list[str] = []
    for t in tiers:
        if t.cls == "TextTier":
            notes.append(f"skipped the point tier {t.name!r} (TextTiers hold no phones)")
    interval_tiers = [t for t in tiers if t.cls == "IntervalTier"]
    if not interval_tiers:
        raise InputError(path, "has no interval tier, so there are no phones to read")
    phone_tier = _pick_phone_tier(path, interval_tiers, notes)
    raw = [
        RawPhone(xmin, xmax, txt.strip(), line=line, where=f"interval {i} of tier {phone_tier.name!r}")
        for xmin, xmax, txt, i, line in phone_tier.items
    ]
    if not raw:
        raise InputError(path, f"the phone tier {phone_tier.name!r} has no intervals")
    label_set, label_notes = resolve_labels(path, raw)
    notes += label_notes
    words: list[Word] = []
    word_tier = _word_tier(interval_tiers, phone_tier)
    if word_tier is not None:
        prev_end = None
        for xmin, xmax, txt, i, line in word_tier.items:
            word = txt.strip()
            where = f"interval {i} of tier {word_tier.name!r}"
            if xmax < xmin:
                raise InputError(path, f"{where} ends before it starts", line=line)
            if prev_end is not None and xmin < prev_end - 0.001:
                raise InputError(path, f"{where} overlaps the interval before it", line=line)
            prev_end = xmax
            if word.lower() in L.ARPABET_SILENCE:
                continue
            words.append(Word(xmin, xmax, word))
        attach_words(raw, words, L.SILENCE[label_set])
    return finish(path, raw, label_set=label_set, words=words, notes=notes)


def read_textgrid(path: PathLike) -> Alignment:
    """Read a Praat TextGrid (long or short text format; UTF-8 or UTF-16 with BOM)."""
    return read_with(path, read_textgrid_text)
