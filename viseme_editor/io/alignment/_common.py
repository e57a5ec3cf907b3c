"""What every importer shares: reading and decoding the file, numbers, and the final checks.

Everything here raises :class:`~viseme_editor.core.errors.InputError` and nothing else for bad input.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment, Phone, Word

from . import ipa as _ipa
from . import labels as _labels
from . import xsampa as _xsampa

MAX_BYTES = 64 * 1024 * 1024  # no alignment file is this large; refuse before reading it
MAX_TIME = 24 * 3600.0  # seconds; a time beyond a day is a unit mistake or garbage
MAX_PHONES = 1_000_000
OVERLAP_TOLERANCE = 0.001  # seconds; smaller overlaps come from rounding and are clipped
FLOAT_NOISE = 1e-6  # seconds; overlaps this small come from float arithmetic and are clipped silently

PathLike = str | os.PathLike[str]

_CONTROL_RE = re.compile("[\\x00-\\x08\\x0e-\\x1f\\x7f\\ufffe\\uffff]")
_NUMBER_RE = re.compile(r"^[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?$")


def read_bytes(path: PathLike) -> bytes:
    """The file's bytes; missing, unreadable, empty or absurdly large files are InputErrors."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise InputError(path, "file not found") from None
    except (OSError, ValueError) as exc:
        raise InputError(path, f"cannot open the file ({_oserror(exc)})") from None
    if p.is_dir():
        raise InputError(path, "is a folder, not an alignment file")
    if not p.is_file():
        raise InputError(path, "is not a regular file (a device or a pipe?)")
    if size > MAX_BYTES:
        raise InputError(path, f"file is {size / 1e6:.0f} MB; alignment files larger than "
                               f"{MAX_BYTES // (1024 * 1024)} MB are not supported")
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except (OSError, ValueError) as exc:
        raise InputError(path, f"cannot read the file ({_oserror(exc)})") from None
    if len(data) > MAX_BYTES:
        raise InputError(path, "file is too large for an alignment file")
    if not data.strip():
        raise InputError(path, "file is empty")
    return data


def _oserror(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or exc.__class__.__name__


_BOMS = (
    (b"\xef\xbb\xbf", "utf-8"),
    (b"\xff\xfe", "utf-16-le"),
    (b"\xfe\xff", "utf-16-be"),
)


LEGACY_ENCODING_NOTE = ("the file is not UTF-8 text; it was read as Windows-1252 (Latin-1), the encoding "
                        "older Windows tools such as the original Papagayo save in")


def decode(path: PathLike, data: bytes, notes: list[str] | None = None) -> str:
    """Text from bytes: UTF-8 (with or without BOM) or UTF-16 LE/BE with BOM; other bytes that are
    not valid UTF-8 are read as Windows-1252 (Latin-1 where cp1252 leaves a byte undefined), with
    :data:`LEGACY_ENCODING_NOTE` appended to ``notes``.

    Binary data (NUL bytes, control characters) and broken UTF-16 are InputErrors that say so.
    """
    encoding = "utf-8"
    body = data
    for bom, enc in _BOMS:
        if data.startswith(bom):
            encoding, body = enc, data[len(bom):]
            break
    if encoding == "utf-8" and b"\x00" in body:
        raise InputError(path, "contains NUL bytes: this is a binary file (or UTF-16 without a byte "
                               "order mark), not a text alignment")
    try:
        text = body.decode(encoding)
    except UnicodeDecodeError as exc:
        if encoding != "utf-8" or data.startswith(_BOMS[0][0]):
            bad = body[exc.start:exc.start + 1]
            raise InputError(path, f"is not valid {encoding.upper()} text (byte 0x{bad.hex()} at offset "
                                   f"{exc.start + len(data) - len(body)}); save it as UTF-8") from None
        text = _legacy_decode(body)
        if notes is not None:
            notes.append(LEGACY_ENCODING_NOTE)
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    bad_char = _CONTROL_RE.search(text)
    if bad_char:
        ch = bad_char.group()
        raise InputError(path, f"contains the control character U+{ord(ch):04X}: "
                               "this is not a text alignment file", line=text.count("\n", 0, bad_char.start()) + 1)
    if text.startswith("\ufeff"):
        text = text[1:]
    if not text.strip():
        raise InputError(path, "file is empty")
    return text


# Latin-1 and Windows-1252 differ only in 0x80-0x9F, where cp1252 has printable characters
# (except five bytes it leaves undefined, kept as Latin-1).
_CP1252_OVER_LATIN1 = {i: bytes([i]).decode("cp1252") for i in range(0x80, 0xA0)
                       if i not in (0x81, 0x8D, 0x8F, 0x90, 0x9D)}


def _legacy_decode(body: bytes) -> str:
    return body.decode("latin-1").translate(_CP1252_OVER_LATIN1)


def read_text(path: PathLike, notes: list[str] | None = None) -> str:
    return decode(path, read_bytes(path), notes)


def with_notes(alignment: Alignment, notes: list[str]) -> Alignment:
    """``alignment`` with ``notes`` (about the file as a whole, such as its encoding) first."""
    if not notes:
        return alignment
    return replace(alignment, notes=tuple(notes) + alignment.notes)


def read_with(path: PathLike, text_reader: Callable[[PathLike, str], Alignment]) -> Alignment:
    """Read and decode ``path`` and hand the text to ``text_reader``, keeping the decoding's notes."""
    notes: list[str] = []
    text = read_text(path, notes)
    return with_notes(text_reader(path, text), notes)


def parse_number(path: PathLike, token: str, what: str, line: int | None = None) -> float:
    """A finite decimal number from text (no nan/inf, no underscores, no hex)."""
    tok = token.strip()
    if not _NUMBER_RE.match(tok):
        raise InputError(path, f"{what} {tok[:40]!r} is not a number", line=line)
    value = float(tok)
    if not math.isfinite(value):
        raise InputError(path, f"{what} {tok[:40]!r} is too large", line=line)
    return value


def json_number(path: PathLike, value: object, what: str) -> float:
    """A finite number from parsed JSON; a decimal number written as a string ("0.35", as some
    exporters write times) is read too. Bools and other strings are not numbers."""
    if isinstance(value, str) and _NUMBER_RE.match(value.strip()):
        value = float(value.strip())
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(path, f"{what} should be a number, not {_json_repr(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise InputError(path, f"{what} is too large") from None
    if not math.isfinite(number):
        raise InputError(path, f"{what} is not a finite number")
    return number


def json_str(path: PathLike, value: object, what: str) -> str:
    if not isinstance(value, str):
        raise InputError(path, f"{what} should be a text string, not {_json_repr(value)}")
    return value


def _json_repr(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (dict, list)):
        return "an object" if isinstance(value, dict) else "a list"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed")


def load_json(path: PathLike, text: str, what: str = "JSON") -> object:
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise InputError(path, f"is not valid {what} ({exc.msg}, column {exc.colno})", line=exc.lineno) from None
    except RecursionError:
        raise InputError(path, f"{what} is nested too deeply") from None
    except ValueError as exc:  # NaN/Infinity, or integers with too many digits
        raise InputError(path, f"is not valid {what} ({exc})") from None


@dataclass(slots=True)  # a million of them for a long file: no per-object dict
class RawPhone:
    """A phone as an importer read it, with where it came from (for messages)."""

    start: float
    end: float
    label: str
    word: str = ""
    line: int | None = None
    where: str = ""  # e.g. "interval 4 of tier 'phones'"; empty when the line says enough

    def describe(self) -> str:
        span = f"{self.start:g} to {self.end:g} s"
        return f"{self.where} ({self.label!r}, {span})" if self.where else f"phone {self.label!r} ({span})"

    def place(self) -> str:
        """Where the phone is, without its label: the interval/cue name, else its times."""
        return self.where or f"{self.start:g} to {self.end:g} s"


def label_set_for(
    path: PathLike, raw: list[RawPhone], order: tuple[str, ...] = _labels.CLASSIFY_ORDER, hint: str = ""
) -> str:
    """Choose the label set that holds every label, or raise naming the first unknown label."""
    in_file_order = list(dict.fromkeys(p.label for p in raw))  # a set's order varies with the hash seed
    label_set, bad = _labels.classify(in_file_order, order)
    if label_set is not None:
        return label_set
    first = next(p for p in raw if p.label == bad)
    meant = _labels.likely_set(in_file_order, order)
    shown = bad if len(bad) <= 40 else bad[:37] + "..."
    if _labels.fits_a_set(in_file_order, order):
        expected = f"expected {_labels.DESCRIPTION[meant]}"
    else:
        expected = f"the file's labels are not a supported phone set ({_labels.SUPPORTED_SETS})"
    raise InputError(path, f"unknown phone label {shown!r} ({first.place()}): {expected}{hint}",
                     line=first.line)


def resolve_labels(path: PathLike, raw: list[RawPhone], order: tuple[str, ...] = _labels.CLASSIFY_ORDER,
                   hint: str = "") -> tuple[str, list[str]]:
    """Choose the label set (see :func:`label_set_for`), make every label canonical in it, and return
    the set the Alignment carries with the notes on what was approximated (IPA read by features)."""
    label_set = label_set_for(path, raw, order, hint)
    notes: list[str] = []
    if label_set in (_labels.IPA, _labels.XSAMPA):
        reader = _ipa.read_ipa if label_set == _labels.IPA else _xsampa.read_xsampa
        approximated: dict[str, str] = {}
        for p in raw:
            read = reader(p.label)
            if read is not None and read[1]:
                approximated.setdefault(p.label.strip(), read[0])
        if approximated:
            shown = ", ".join(_ipa.approximation(k, v) for k, v in approximated.items())
            alphabet = "IPA" if label_set == _labels.IPA else "X-SAMPA"
            notes.append(f"{alphabet} phones outside the English table were read by their features: {shown}")
    canonical_labels(path, raw, label_set)
    return _labels.label_set_of(label_set), notes


def canonical_labels(path: PathLike, raw: list[RawPhone], label_set: str) -> None:
    """Replace every label by its canonical spelling in ``label_set`` (in place) or raise."""
    for p in raw:
        canon = _labels.canonical(p.label, label_set)
        if canon is None:
            raise InputError(path, f"unknown label {p.label!r} ({p.place()}): expected "
                                   f"{_labels.DESCRIPTION[label_set]}", line=p.line)
        p.label = canon


def check_time(path: PathLike, value: float, what: str, line: int | None = None) -> float:
    if not math.isfinite(value):
        raise InputError(path, f"{what} is not a finite number", line=line)
    if value < 0:
        raise InputError(path, f"{what} is negative ({value:g} s)", line=line)
    if value > MAX_TIME:
        raise InputError(path, f"{what} is {value:g} s, more than 24 hours: wrong units or a damaged file",
                         line=line)
    return value


def finish(
    path: PathLike,
    raw: list[RawPhone],
    *,
    label_set: str,
    words: list[Word] | None = None,
    notes: list[str] | None = None,
) -> Alignment:
    """Check times and order, clip rounding overlaps, drop empty phones, build the Alignment.

    ``raw`` labels must already be canonical in ``label_set``.
    """
    notes = list(notes or [])
    if len(raw) > MAX_PHONES:
        raise InputError(path, f"has {len(raw)} phones; more than {MAX_PHONES} is not a speech alignment")
    for p in raw:
        if not (0.0 <= p.start <= MAX_TIME and 0.0 <= p.end <= MAX_TIME):  # the message only when it is needed
            check_time(path, p.start, f"start time of {p.describe()}", p.line)
            check_time(path, p.end, f"end time of {p.describe()}", p.line)
        if p.end < p.start:
            raise InputError(path, f"{p.describe()} ends before it starts", line=p.line)
    phones: list[Phone] = []
    prev: RawPhone | None = None
    clipped = dropped = 0
    for p in raw:
        start, end = p.start, p.end
        if phones and prev is not None:
            last = phones[-1]
            if start < last.end:
                if last.end - start < OVERLAP_TOLERANCE and start >= last.start:
                    phones[-1] = Phone(last.start, start, last.label, last.word)
                    if last.end - start > FLOAT_NOISE:
                        clipped += 1
                    if phones[-1].end <= phones[-1].start:
                        phones.pop()
                        dropped += 1
                elif start < last.start:
                    raise InputError(path, f"{p.describe()} starts before {prev.describe()}, which comes "
                                           "before it: phones are out of time order", line=p.line)
                else:
                    raise InputError(path, f"{p.describe()} overlaps {prev.describe()} before it "
                                           f"by {1000 * (last.end - start):.0f} ms",
                                     line=p.line)
        prev = p
        if end <= start:
            dropped += 1
            continue
        phones.append(Phone(start, end, p.label, p.word))
    if not phones:
        raise InputError(path, "contains no timed phones")
    if clipped:
        notes.append(f"clipped {clipped} overlap(s) shorter than 1 ms (rounding in the file)")
    if dropped:
        notes.append(f"skipped {dropped} phone(s) of zero length")
    checked_words: list[Word] = []
    for w in words or []:
        check_time(path, w.start, f"start time of word {w.text!r}")
        check_time(path, w.end, f"end time of word {w.text!r}")
        if w.end < w.start:
            raise InputError(path, f"word {w.text!r} ({w.start:g}-{w.end:g} s) ends before it starts")
        if checked_words and w.start < checked_words[-1].end - OVERLAP_TOLERANCE:
            raise InputError(path, f"word {w.text!r} ({w.start:g}-{w.end:g} s) overlaps the word "
                                   f"{checked_words[-1].text!r} before it")
        checked_words.append(w)
    return Alignment(
        phones=tuple(phones),
        words=tuple(checked_words),
        label_set=label_set,
        source=os.fspath(path),
        notes=tuple(notes),
    )


def attach_words(raw: list[RawPhone], words: list[Word], silence: str) -> None:
    """Give each non-silent phone the text of the word whose interval holds the phone's centre."""
    if not words:
        return
    j = 0
    for p in raw:
        if p.label == silence:
            continue
        centre = 0.5 * (p.start + p.end)
        while j < len(words) and words[j].end <= centre:
            j += 1
        if j < len(words) and words[j].start <= centre < words[j].end:
            p.word = words[j].text


# ----------------------------------------------------------------------------- speakers

Speaker = str | int | None  # a name, a 1-based index (also as digits), or None for the default


def choose_speaker(path: PathLike, names: list[str], speaker: Speaker, default: int,
                   kind: str = "speaker") -> int:
    """The index (0-based) into ``names`` that ``speaker`` asks for, or ``default`` for None.

    A name matches exactly, then case-insensitively, then as the only name it begins; a number is
    the 1-based position. No match, or a prefix of several names, is an InputError that lists them."""
    if speaker is None:
        return default
    listed = "; ".join(f"{i}: {n!r}" for i, n in enumerate(names, 1)) or "none"
    text = str(speaker).strip()
    if text in names:
        return names.index(text)
    folded = [i for i, n in enumerate(names) if n.lower() == text.lower()]
    if len(folded) == 1:
        return folded[0]
    if text.isdigit():
        index = int(text)
        if 1 <= index <= len(names):
            return index - 1
        raise InputError(path, f"has no {kind} {index}: its {kind}s are {listed}")
    begins = [i for i, n in enumerate(names) if n.lower().startswith(text.lower())] if text else []
    if len(begins) == 1:
        return begins[0]
    if len(begins) > 1 or len(folded) > 1:
        raise InputError(path, f"the {kind} {text!r} is ambiguous: its {kind}s are {listed}")
    raise InputError(path, f"has no {kind} {text!r}: its {kind}s are {listed}")


def with_speakers(alignment: Alignment, speaker: str, speakers: list[str]) -> Alignment:
    return replace(alignment, speaker=speaker, speakers=tuple(speakers))


def single_speaker(path: PathLike, speaker: Speaker) -> None:
    """Formats without speakers accept only None (or the first speaker, 1)."""
    if speaker is not None and str(speaker).strip() not in ("1", ""):
        raise InputError(path, f"names no speakers, so the speaker {str(speaker)!r} cannot be chosen")
