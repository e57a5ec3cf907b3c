"""Praat TextGrid (long, short, chronological and binary), including Montreal Forced Aligner output.

Structure relied on (Praat's "ooTextFile" text serialisation, the same for the long and the short
format): after the two header strings ``"ooTextFile"`` and ``"TextGrid"`` come, in order, the
grid's xmin and xmax, the flag ``<exists>`` (or ``<absent>``), the number of tiers, and per tier
its class string (``"IntervalTier"`` or ``"TextTier"``), its name, xmin, xmax and number of items;
an IntervalTier item is ``xmin xmax "text"``, a TextTier item is ``time "mark"``. The long format
adds labels (``xmin =``, ``intervals [3]:``, ``item []:``) that Praat itself skips; the short format
leaves them out. Strings are in double quotes, a quote inside is doubled, and a string may span
lines. ``!`` starts a comment. So one tokenizer (strings, numbers, flags; labels and ``[n]``
indices skipped) reads both formats. The chronological text format and the binary format have
their own readers (:func:`_parse_chronological`, :func:`parse_binary`) that give the same tiers.

Montreal Forced Aligner (2.x, through praatio) writes the long format with one IntervalTier
``"words"`` and one ``"phones"`` per speaker; with several speakers the tiers are named
``"<speaker> - words"`` and ``"<speaker> - phones"``. Silence is an empty interval (older
versions wrote ``sil``/``sp``), unknown speech is ``spn``; the ARPA models write stress digits
(``AY1``), the IPA models write IPA symbols (read through :mod:`.ipa`). The speaker read is
the ``speaker`` argument (a name or 1-based index), else the one with the most speech; the
Alignment lists every speaker and names the one read.
"""

from __future__ import annotations

import bisect
import math
import re
import struct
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
    Speaker,
    choose_speaker,
    decode,
    read_bytes,
    resolve_labels,
    single_speaker,
    with_notes,
    with_speakers,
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


CHRONOLOGICAL_TAG = "Praat chronological TextGrid text file"
BINARY_MAGIC = b"ooBinaryFile"


def _parse(path: PathLike, text: str) -> list[_Tier]:
    head = text.lstrip()[:200]
    if head.startswith('"' + CHRONOLOGICAL_TAG + '"'):
        return _parse_chronological(path, text)
    if "ooBinaryFile" in head:
        raise InputError(path, "is a binary Praat file that could not be decoded as one")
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


def _parse_chronological(path: PathLike, text: str) -> list[_Tier]:
    """Praat's chronological text format (``TextGrid_writeToChronologicalTextFile``): the tag, the
    grid's xmin and xmax, the number of tiers, per tier ``"class" "name" xmin xmax``, then every
    interval and point of all tiers in time order, each as ``tier-number xmin xmax "text"`` (an
    interval) or ``tier-number time "mark"`` (a point). ``!`` comments name the tier."""
    tok = _Tokens(path, text)
    tok.string("the file tag")
    tok.number("the grid's xmin")
    tok.number("the grid's xmax")
    n_tiers = tok.count("the number of tiers")
    tiers: list[_Tier] = []
    for t in range(1, n_tiers + 1):
        cls, line = tok.string(f"the class of tier {t}")
        name, _ = tok.string(f"the name of tier {t}")
        if cls not in ("IntervalTier", "TextTier"):
            raise InputError(path, f"tier {t} ({name!r}) has the unknown class {cls[:40]!r} "
                                   "(expected IntervalTier or TextTier)", line=line)
        tok.number(f"the xmin of tier {t}")
        tok.number(f"the xmax of tier {t}")
        tiers.append(_Tier(cls, name, [], line))
    while tok.pos < len(tok.tokens):
        number, line = tok.number_at("the tier number of an entry")
        if number != int(number) or not 1 <= number <= n_tiers:
            raise InputError(path, f"an entry names tier {number:g}, but the file has {n_tiers} tier(s)", line=line)
        tier = tiers[int(number) - 1]
        ctx = f"entry {len(tier.items) + 1} of tier {tier.name!r}"
        if tier.cls == "IntervalTier":
            xmin = tok.number(f"the xmin of {ctx}")
            xmax = tok.number(f"the xmax of {ctx}")
            txt, _ = tok.string(f"the text of {ctx}")
            tier.items.append((xmin, xmax, txt, len(tier.items) + 1, line))
        else:
            time = tok.number(f"the time of {ctx}")
            mark, _ = tok.string(f"the mark of {ctx}")
            tier.items.append((time, mark, len(tier.items) + 1, line))
    for tier in tiers:  # written in time order across tiers; within a tier by start time
        if tier.cls == "IntervalTier":
            tier.items.sort(key=lambda item: (item[0], item[1]))
    return tiers


class _Binary:
    """Reads Praat's binary serialisation: big-endian numbers, strings with a length prefix."""

    def __init__(self, path: PathLike, data: bytes) -> None:
        self.path, self.data, self.pos = path, data, 0

    def take(self, size: int, what: str) -> bytes:
        if size < 0 or self.pos + size > len(self.data):
            raise InputError(self.path, f"binary TextGrid ends early while reading {what} (truncated file?)")
        chunk = self.data[self.pos:self.pos + size]
        self.pos += size
        return chunk

    def double(self, what: str) -> float:
        value = struct.unpack(">d", self.take(8, what))[0]
        if not math.isfinite(value):
            raise InputError(self.path, f"{what} is not a finite number")
        return value

    def int32(self, what: str) -> int:
        value = struct.unpack(">i", self.take(4, what))[0]
        if value < 0 or value > MAX_PHONES:
            raise InputError(self.path, f"{what} is {value}, which is not a sensible size")
        return value

    def short_string(self, what: str) -> str:
        """A class name: one length byte, then that many bytes (0xFF: a UTF-16 length follows)."""
        size = self.take(1, what)[0]
        if size == 0xFF:
            return self._utf16(struct.unpack(">H", self.take(2, what))[0], what)
        return self.take(size, what).decode("latin-1")

    def text(self, what: str) -> str:
        """A name or label: a 16-bit length, then 8-bit text; -1 means a 16-bit count of UTF-16 units."""
        size = struct.unpack(">h", self.take(2, what))[0]
        if size == -1:
            return self._utf16(struct.unpack(">H", self.take(2, what))[0], what)
        if size < 0:
            raise InputError(self.path, f"{what} has the length {size}, which is not a length")
        return self.take(size, what).decode("latin-1")

    def _utf16(self, units: int, what: str) -> str:
        try:
            return self.take(2 * units, what).decode("utf-16-be")
        except UnicodeDecodeError:
            raise InputError(self.path, f"{what} is not valid UTF-16 text") from None


def parse_binary(path: PathLike, data: bytes) -> list[_Tier]:
    """The tiers of a binary TextGrid (``Save as binary file`` in Praat): ``ooBinaryFile``, the class
    name, the grid's xmin and xmax, a tiers-exist byte, the number of tiers; per tier its class,
    name, xmin, xmax and item count, then ``xmin xmax text`` per interval or ``time mark`` per point."""
    r = _Binary(path, data)
    r.take(len(BINARY_MAGIC), "the header")
    obj = r.short_string("the object class")
    if obj != "TextGrid":
        raise InputError(path, f"is a binary Praat {obj[:40]!r} file, not a TextGrid")
    r.double("the grid's xmin")
    r.double("the grid's xmax")
    if r.take(1, "the tiers flag")[0] == 0:
        return []
    tiers = []
    for t in range(1, r.int32("the number of tiers") + 1):
        cls = r.short_string(f"the class of tier {t}")
        name = r.text(f"the name of tier {t}")
        r.double(f"the xmin of tier {t}")
        r.double(f"the xmax of tier {t}")
        count = r.int32(f"the number of items of tier {t}")
        items: list[tuple] = []
        if cls == "IntervalTier":
            for i in range(1, count + 1):
                ctx = f"interval {i} of tier {t} ({name!r})"
                xmin, xmax = r.double(f"the xmin of {ctx}"), r.double(f"the xmax of {ctx}")
                items.append((xmin, xmax, r.text(f"the text of {ctx}"), i, None))
        elif cls in ("TextTier", "PointTier"):
            for i in range(1, count + 1):
                ctx = f"point {i} of tier {t} ({name!r})"
                time = r.double(f"the time of {ctx}")
                items.append((time, r.text(f"the mark of {ctx}"), i, None))
            cls = "TextTier"
        else:
            raise InputError(path, f"tier {t} ({name!r}) has the unknown class {cls[:40]!r}")
        tiers.append(_Tier(cls, name, items, 0))
    return tiers


def _speaker_and_kind(name: str) -> tuple[str, str]:
    """("speaker", "phones") for "speaker - phones"; ("", "phones") for "phones"."""
    low = name.strip().lower()
    if " - " in low:
        speaker, kind = low.rsplit(" - ", 1)
        return speaker.strip(), kind.strip()
    return "", low


def _pick_phone_tier(path: PathLike, interval_tiers: list[_Tier], notes: list[str],
                     speaker: Speaker = None) -> tuple[_Tier, list[str]]:
    """The phone tier to read and the speakers of the file (their names, "" for none)."""
    named = [t for t in interval_tiers if _speaker_and_kind(t.name)[1] in PHONE_TIER_NAMES]
    if named:
        names = [_speaker_name(t) for t in named]
        # by default the tier with the most speech (empty tiers lose), the first of equals
        speech = [sum(1 for item in t.items if item[2].strip().lower() not in L.ARPABET_SILENCE) for t in named]
        default = speech.index(max(speech))
        best = named[choose_speaker(path, names, speaker, default)]
        if len(named) > 1:
            notes.append(f"the file has {len(named)} phone tiers; read {best.name!r} and skipped "
                         + ", ".join(repr(t.name) for t in named if t is not best))
        return best, names if len(named) > 1 or _speaker_and_kind(named[0].name)[0] else []
    single_speaker(path, speaker)
    others = [t for t in interval_tiers if _speaker_and_kind(t.name)[1] not in WORD_TIER_NAMES]
    if len(others) == 1:
        if len(interval_tiers) > 1:
            notes.append(f"no tier is named 'phones'; read the tier {others[0].name!r} as phones")
        return others[0], []
    names = ", ".join(repr(t.name) for t in interval_tiers) or "none"
    raise InputError(path, f"cannot tell which tier holds the phones (interval tiers: {names}); "
                           "name it 'phones'")


def _speaker_name(tier: _Tier) -> str:
    """MFA's "<speaker> - phones" gives the speaker; a tier without one is named for itself."""
    name = tier.name.strip()
    if " - " in name:
        return name.rsplit(" - ", 1)[0].strip()
    return name


def _word_tier(interval_tiers: list[_Tier], phone_tier: _Tier) -> _Tier | None:
    speaker = _speaker_and_kind(phone_tier.name)[0]
    for t in interval_tiers:
        s, kind = _speaker_and_kind(t.name)
        if kind in WORD_TIER_NAMES and s == speaker:
            return t
    return None


def read_textgrid_text(path: PathLike, text: str, speaker: Speaker = None) -> Alignment:
    return _alignment(path, _parse(path, text), speaker)


def _alignment(path: PathLike, tiers: list[_Tier], speaker: Speaker) -> Alignment:
    notes: list[str] = []
    for t in tiers:
        if t.cls == "TextTier":
            notes.append(f"skipped the point tier {t.name!r} (TextTiers hold no phones)")
    interval_tiers = [t for t in tiers if t.cls == "IntervalTier"]
    if not interval_tiers:
        raise InputError(path, "has no interval tier, so there are no phones to read")
    phone_tier, speakers = _pick_phone_tier(path, interval_tiers, notes, speaker)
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
    alignment = finish(path, raw, label_set=label_set, words=words, notes=notes)
    return with_speakers(alignment, _speaker_name(phone_tier) if speakers else "", speakers)


def read_textgrid(path: PathLike, speaker: Speaker = None) -> Alignment:
    """Read a Praat TextGrid: long, short or chronological text (UTF-8, UTF-16 with BOM, else
    Windows-1252), or binary. ``speaker`` picks one speaker's tiers (a name or a 1-based index)."""
    data = read_bytes(path)
    if data.startswith(BINARY_MAGIC):
        return read_textgrid_binary(path, data, speaker)
    notes: list[str] = []
    return with_notes(read_textgrid_text(path, decode(path, data, notes), speaker), notes)


def read_textgrid_binary(path: PathLike, data: bytes, speaker: Speaker = None) -> Alignment:
    return _alignment(path, parse_binary(path, data), speaker)
