"""A simple table: ``start,end,phoneme`` in seconds, optionally a 4th column ``word``.

Comma- or tab-separated (told by the first line), quoting as in RFC 4180 (Python's csv module).
An optional header row is recognised when its first cell is not a number; with a header, the
columns may come in any order and are found by name (start/begin/xmin/tmin, end/stop/xmax/tmax,
phoneme/phone/label/viseme/shape/value, word/text). Lines starting with ``#`` are comments.
The label set is the first of ARPAbet, Oculus, Preston Blair, Rhubarb that holds every label.
Words are runs of consecutive phones with the same (non-empty) word cell.

A header with a ``Type`` column is Montreal Forced Aligner's table (``Begin,End,Label,Type,Speaker``):
see :mod:`.mfa`.
"""

from __future__ import annotations

import csv
import itertools
from typing import Iterator

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment, Word

from . import labels as L
from .mfa import PHONE_TYPES, WORD_TYPES, SpeakerTiers, alignment_from_speakers
from ._common import (
    PathLike,
    RawPhone,
    finish,
    parse_number,
    read_with,
    resolve_labels,
    single_speaker,
    Speaker,
)

_NAMES = {
    "start": ("start", "begin", "xmin", "tmin", "start_time", "onset", "from"),
    "end": ("end", "stop", "xmax", "tmax", "end_time", "offset", "to"),
    "label": ("phoneme", "phone", "label", "viseme", "shape", "value", "mark", "symbol"),
    "word": ("word", "text", "words"),
    "type": ("type", "tier"),  # Montreal Forced Aligner: words and phones in one table
    "speaker": ("speaker",),
}


def _is_number(tok: str) -> bool:
    try:
        parse_number("", tok, "")
        return True
    except InputError:
        return False


def _row(path: PathLike, line: str, delim: str) -> list[str]:
    try:
        return [c.strip() for c in _cells(line, delim)]
    except (csv.Error, StopIteration) as exc:
        raise InputError(path, f"is not a readable CSV table ({exc})") from None


def _cells(line: str, delim: str) -> list[str]:
    """The cells of one line: a plain split when nothing is quoted (what csv gives then, a few
    times faster on a million rows), else the csv module's RFC 4180 reading of the line alone."""
    if '"' not in line:
        return line.split(delim)
    return next(csv.reader([line], delimiter=delim))


def _content_lines(text: str) -> Iterator[tuple[int, str]]:
    """(line number, line) of every line that is not blank or a comment, one at a time (a million
    rows are not copied into a list of lines first)."""
    n, pos = 0, 0
    while pos <= len(text):
        stop = text.find("\n", pos)
        if stop < 0:
            stop = len(text)
        n += 1
        line = text[pos:stop]
        pos = stop + 1
        if line.strip() and not line.lstrip().startswith("#"):
            yield n, line


def read_csv_text(path: PathLike, text: str, speaker: Speaker = None) -> Alignment:
    lines = _content_lines(text)
    n0, first = next(lines, (0, ""))
    if not first:
        raise InputError(path, "file is empty")
    if "\t" in first:
        delim = "\t"
    elif "," in first:
        delim = ","
    else:
        raise InputError(path, "expected comma- or tab-separated columns start,end,phoneme", line=n0)
    cols = {"start": 0, "end": 1, "label": 2, "word": 3}
    head = _row(path, first, delim)
    data_rows: Iterator[tuple[int, str]] = lines
    if head and not _is_number(head[0]):
        names = [h.strip().lower().lstrip("\ufeff") for h in head]
        found = {}
        for key, options in _NAMES.items():
            for i, name in enumerate(names):
                if name in options and key not in found:
                    found[key] = i
        if {"start", "end", "label"} <= found.keys():
            cols = found
        elif len(head) not in (3, 4):
            raise InputError(path, f"the header {delim.join(head)[:60]!r} does not name start, end and "
                                   "phoneme columns", line=n0)
        second = next(lines, None)
        if second is None:
            raise InputError(path, "has a header row but no data rows")
        data_rows = itertools.chain([second], lines)
    else:
        data_rows = itertools.chain([(n0, first)], lines)
    if "type" in cols:
        return _read_typed_rows(path, data_rows, delim, cols, speaker)
    single_speaker(path, speaker)
    raw: list[RawPhone] = []
    positional = cols == {"start": 0, "end": 1, "label": 2, "word": 3}
    need = max(cols.values()) + 1 if not positional else 3
    for n, line in data_rows:
        row = _row(path, line, delim)
        if positional and len(row) not in (3, 4):
            raise InputError(path, f"expected 3 or 4 columns (start, end, phoneme[, word]), found {len(row)}",
                             line=n)
        if not positional and len(row) < need:
            raise InputError(path, f"expected at least {need} columns as the header says, found {len(row)}",
                             line=n)
        start = parse_number(path, row[cols["start"]], "start time", n)
        end = parse_number(path, row[cols["end"]], "end time", n)
        label = row[cols["label"]]
        wi = cols.get("word")
        word = row[wi] if wi is not None and wi < len(row) else ""
        raw.append(RawPhone(start, end, label, word=word, line=n))
    label_set, notes = resolve_labels(path, raw)
    silence = L.SILENCE[label_set]
    words: list[Word] = []
    run: list = []
    for p in raw:
        if p.label == silence:
            p.word = ""
        if run and p.word and p.word == run[0] and p.start <= run[2] + 1e-9 + 0.001:
            run[2] = p.end
            continue
        if run:
            words.append(Word(run[1], run[2], run[0]))
        run = [p.word, p.start, p.end] if p.word else []
    if run:
        words.append(Word(run[1], run[2], run[0]))
    return finish(path, raw, label_set=label_set, words=words, notes=notes)


def read_csv(path: PathLike, speaker: Speaker = None) -> Alignment:
    """Read a start,end,phoneme[,word] table (comma or tab, optional header), or MFA's
    Begin,End,Label,Type,Speaker table (``speaker``: a name or 1-based index)."""
    return read_with(path, lambda p, t: read_csv_text(p, t, speaker))


def _read_typed_rows(path: PathLike, rows: Iterator[tuple[int, str]], delim: str, cols: dict[str, int],
                     speaker: Speaker) -> Alignment:
    """MFA's CSV: rows of Type "phones" are the track, "words" the words, grouped by Speaker."""
    need = max(cols.values()) + 1
    by_name: dict[str, SpeakerTiers] = {}
    for n, line in rows:
        row = _row(path, line, delim)
        if len(row) < need:
            raise InputError(path, f"expected {need} columns as the header says, found {len(row)}", line=n)
        kind = row[cols["type"]].strip().lower()
        if kind not in PHONE_TYPES + WORD_TYPES:
            continue  # other annotation types MFA may add (e.g. speaker turns) hold no phones
        who = row[cols["speaker"]].strip() if "speaker" in cols else ""
        target = by_name.setdefault(who, SpeakerTiers(who))
        entry = (parse_number(path, row[cols["start"]], "begin time", n),
                 parse_number(path, row[cols["end"]], "end time", n), row[cols["label"]], n, "")
        (target.phones if kind in PHONE_TYPES else target.words).append(entry)
    return alignment_from_speakers(path, list(by_name.values()), speaker)
