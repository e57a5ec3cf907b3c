"""HTK label files (.lab, .rec) and master label files (.mlf).

Structure relied on (the HTK Book, "Label files"): one label per line,
``[start [end]] name [score] {auxname [auxscore]}``, times are integers in units of 100 ns.
HVite's aligned output puts the word as the auxiliary name on the first phone of each word.
Alternative transcriptions are separated by a line ``///`` (we read the first). A master label file
starts with ``#!MLF!#``; each entry starts with a quoted file pattern (``"*/utt1.lab"``) and ends
with a line holding a single ``.`` (we read the first entry; entries that point to other files with
``->`` or ``=>`` are not followed).

A line with no times, or only one time, cannot be placed on the track and is an error. Files whose
times have a decimal point and stay below 10 000 are read as seconds (wavesurfer/Audacity-style
label files saved as .lab), with a note.

State-level output (HVite ``-f``) names HMM states: ``sil[2]``, ``sil-k+ih[3]``. The state suffix and
the triphone context (``left-centre+right``) are dropped to the centre phone, and consecutive states
of one phone become one phone. A new phone starts where the centre label changes or where a line
carries an auxiliary name (the model name HVite writes on a phone's first state, then the word).
"""

from __future__ import annotations

import re

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment, Word

from . import labels as L
from ._common import (
    PathLike,
    RawPhone,
    finish,
    parse_number,
    read_with,
    resolve_labels,
)

_NUM_RE = re.compile(r"^[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?$")
_STATE_RE = re.compile(r"^(?P<model>.+)\[(?P<state>\d+)\]$")
_WORD_SILENCE = {"sent-start", "sent-end", "<s>", "</s>", "!enter", "!exit", "sil", "sp", "<sil>", "silence", ""}


def _is_num(tok: str) -> bool:
    return bool(_NUM_RE.match(tok))


def _label_lines(path: PathLike, text: str, notes: list[str]) -> list[tuple[int, str]]:
    lines = text.split("\n")
    numbered = list(enumerate(lines, 1))
    first = next(((n, ln.strip()) for n, ln in numbered if ln.strip()), None)
    if first is None:
        raise InputError(path, "file is empty")
    if first[1] == "#!MLF!#":
        body: list[tuple[int, str]] = []
        entries = 0
        state = "pattern"
        for n, ln in numbered[first[0]:]:
            s = ln.strip()
            if not s:
                continue
            if state == "pattern":
                if not (s.startswith('"') and s.count('"') >= 2):
                    raise InputError(path, f"expected a quoted file pattern such as \"*/utt.lab\" in the "
                                           f"master label file, found {s[:40]!r}", line=n)
                if "->" in s or "=>" in s:
                    raise InputError(path, "the master label file points to other files ('->' or '=>'); "
                                           "only labels stored inside the MLF can be read", line=n)
                entries += 1
                state = "labels" if entries == 1 else "skip"
            elif s == ".":
                state = "pattern"
            elif state == "labels":
                body.append((n, s))
        if state != "pattern":
            raise InputError(path, "the last entry of the master label file does not end with a '.' line "
                                   "(truncated file?)")
        if entries == 0:
            raise InputError(path, "the master label file has no entries")
        if entries > 1:
            notes.append(f"the master label file has {entries} entries; read the first")
        lines_out = body
    else:
        lines_out = [(n, ln.strip()) for n, ln in numbered if ln.strip()]
    out: list[tuple[int, str]] = []
    for n, s in lines_out:
        if s == "///":
            notes.append("the file has alternative transcriptions; read the first")
            break
        out.append((n, s))
    return out


def read_htk_text(path: PathLike, text: str) -> Alignment:
    notes: list[str] = []
    rows = []
    for n, s in _label_lines(path, text, notes):
        fields = s.split()
        if len(fields) >= 2 and _is_num(fields[0]) and _is_num(fields[1]):
            if len(fields) < 3:
                raise InputError(path, f"label line {s[:40]!r} has times but no label", line=n)
            start_tok, end_tok, label = fields[0], fields[1], fields[2]
            rest = fields[3:]
        elif _is_num(fields[0]):
            raise InputError(path, f"label line {s[:40]!r} has only one time; HTK labels need start and end "
                                   "times (in 100 ns units)", line=n)
        else:
            raise InputError(path, f"label line {s[:40]!r} has no start and end times, so it cannot be "
                                   "placed in time", line=n)
        rows.append((n, start_tok, end_tok, label, rest))
    if not rows:
        raise InputError(path, "contains no labels")
    if any(_STATE_RE.match(r[3]) for r in rows):
        states = len(rows)
        rows = _merge_states(rows)
        notes.append(f"state-level labels: {states} HMM states read as {len(rows)} phones")
    else:
        rows = [(n, a, b, label, _phone_level_word(rest)) for n, a, b, label, rest in rows]
    fractional = any("." in r[1] or "." in r[2] or "e" in r[1].lower() or "e" in r[2].lower() for r in rows)
    values = [(parse_number(path, r[1], "start time", r[0]), parse_number(path, r[2], "end time", r[0])) for r in rows]
    seconds = fractional and max(max(v) for v in values) < 1e4
    divisor = 1.0 if seconds else 1e7
    if seconds:
        notes.append("times have decimals and are small, so they were read as seconds, not 100 ns units")
    raw = [
        RawPhone(a / divisor, b / divisor, label, line=n)
        for (n, _, _, label, _), (a, b) in zip(rows, values)
    ]
    label_set, label_notes = resolve_labels(path, raw)
    notes += label_notes
    silence = L.SILENCE[label_set]
    words: list[Word] = []
    current: list = []  # [text, start, end]
    for p, row in zip(raw, rows):
        word = row[4]
        if word is not None or p.label == silence:
            if current:
                words.append(Word(current[1], current[2], current[0]))
            current = []
            if word is not None and word.lower() not in _WORD_SILENCE and p.label != silence:
                current = [word, p.start, p.end]
        elif current:
            current[2] = p.end
        if current and p.label != silence:
            current[2] = p.end
            p.word = current[0]
    if current:
        words.append(Word(current[1], current[2], current[0]))
    return finish(path, raw, label_set=label_set, words=words, notes=notes)


def _centre_phone(model: str) -> str:
    """The centre phone of an HTK model name: ``sil-k+ih`` -> ``k`` (monophones stay as they are)."""
    centre = model.rsplit("-", 1)[-1] if "-" in model[1:] else model
    return centre.split("+", 1)[0] if "+" in centre[:-1] else centre


def _phone_level_word(rest: list[str]) -> str | None:
    """The auxiliary name after the label and its score: the word HVite puts on a word's first phone."""
    if rest and _is_num(rest[0]):
        rest = rest[1:]  # the score
    return rest[0] if rest and not _is_num(rest[0]) else None


def _merge_states(rows: list) -> list:
    """State-level rows ``(line, start, end, state label, fields after it)`` -> one row per phone with
    its word."""
    merged: list[list] = []
    for n, start_tok, end_tok, label, rest in rows:
        names = [tok for tok in rest if not _is_num(tok)]  # auxiliary names, without their scores
        match = _STATE_RE.match(label)
        model = match.group("model") if match else label
        phone = _centre_phone(model)
        word = None
        if names:
            # HVite writes the model name on a phone's first state and then the word; a lone name
            # that is not the model is the word
            is_model = _centre_phone(names[0]) == phone
            word = (names[1] if len(names) > 1 else None) if is_model else names[0]
        if merged and not names and merged[-1][3] == phone:
            merged[-1][2] = end_tok
            continue
        merged.append([n, start_tok, end_tok, phone, word])
    return [tuple(r) for r in merged]


def read_htk(path: PathLike) -> Alignment:
    """Read an HTK label file (.lab/.rec) or the first entry of a master label file (.mlf)."""
    return read_with(path, read_htk_text)


read_lab = read_htk
