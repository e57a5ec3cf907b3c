"""A simple table: ``start,end,phoneme`` in seconds, optionally a 4th column ``word``.

Comma- or tab-separated (told by the first line), quoting as in RFC 4180 (Python's csv module).
An optional header row is recognised when its first cell is not a number; with a header, the
columns may come in any order and are found by name (start/begin/xmin/tmin, end/stop/xmax/tmax,
phoneme/phone/label/viseme/shape/value, word/text). Lines starting with ``#`` are comments.
The label set is the first of ARPAbet, Oculus, Preston Blair, Rhubarb that holds every label.
Words are runs of consecutive phones with the same (non-empty) word cell.
"""

from __future__ import annotations

import csv

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment, Word

from . import labels as L
from ._common import (
    PathLike,
    RawPhone,
    canonical_labels,
    decode,
    finish,
    label_set_for,
    parse_number,
    read_bytes,
)

_NAMES = {
    "start": ("start", "begin", "xmin", "tmin", "start_time", "onset", "from"),
    "end": ("end", "stop", "xmax", "tmax", "end_time", "offset", "to"),
    "label": ("phoneme", "phone", "label", "viseme", "shape", "value", "mark", "symbol"),
    "word": ("word", "text", "words"),
}


def _is_number(tok: str) -> bool:
    try:
        parse_number("", tok, "")
        return True
    except InputError:
        return False


def read_csv_text(path: PathLike, text: str) -> Alignment:
    lines = [(n, ln) for n, ln in enumerate(text.split("\n"), 1) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(path, "file is empty")
    first = lines[0][1]
    if "\t" in first:
        delim = "\t"
    elif "," in first:
        delim = ","
    else:
        raise InputError(path, "expected comma- or tab-separated columns start,end,phoneme",
                         line=lines[0][0])
    try:
        rows = [(n, [c.strip() for c in next(csv.reader([ln], delimiter=delim))]) for n, ln in lines]
    except (csv.Error, StopIteration) as exc:
        raise InputError(path, f"is not a readable CSV table ({exc})") from None
    cols = {"start": 0, "end": 1, "label": 2, "word": 3}
    n0, head = rows[0]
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
        rows = rows[1:]
        if not rows:
            raise InputError(path, "has a header row but no data rows")
    raw: list[RawPhone] = []
    positional = cols == {"start": 0, "end": 1, "label": 2, "word": 3}
    need = max(cols.values()) + 1 if not positional else 3
    for n, row in rows:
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
    label_set = label_set_for(path, raw)
    canonical_labels(path, raw, label_set)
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
    return finish(path, raw, label_set=label_set, words=words)


def read_csv(path: PathLike) -> Alignment:
    """Read a start,end,phoneme[,word] table (comma or tab, optional header)."""
    return read_csv_text(path, decode(path, read_bytes(path)))
