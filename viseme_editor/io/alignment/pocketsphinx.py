"""pocketsphinx JSON: the output of ``pocketsphinx -phone_align yes align audio.wav "text"``.

Structure relied on (cmusphinx/pocketsphinx ``README.md`` and ``programs/pocketsphinx_main.c``,
``output_hyp`` / ``format_seg_align``; also ``pocketsphinx/to_textgrid.py`` shipped with the
Python package): one JSON object per line (``live`` mode writes one per utterance), each
``{"b": start, "d": duration, "p": probability, "t": text, "w": [segments]}``; times are seconds
(frame / frate, printed with 3 decimals), measured from the start of the stream. Each word
segment has the same ``b d p t`` fields and, with ``-phone_align yes``, its own ``"w"`` list of
phone segments (with ``-state_align``, phones hold a further ``"w"`` of states, ignored here).
Words can be ``<sil>``, ``<s>``, ``</s>``, fillers like ``[NOISE]`` and alternates like ``read(2)``;
phones are CMU phonemes without stress, ``SIL`` for silence and ``+NSN+``-style noise phones.
"""

from __future__ import annotations

import re

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import ARPABET, Alignment, Word

from ._common import (
    PathLike,
    RawPhone,
    canonical_labels,
    finish,
    json_number,
    json_str,
    load_json,
    read_with,
)

_ALT_RE = re.compile(r"\(\d+\)$")


def _is_filler_word(word: str) -> bool:
    w = word.strip()
    return w == "" or (w[0] in "<[+" and w[-1] in ">]+") or w.upper() == "(NULL)"


def _segment(path: PathLike, seg: object, what: str, line: int | None) -> tuple[float, float, str]:
    try:
        return _segment_fields(path, seg, what)
    except InputError as exc:
        raise InputError(path, exc.problem, line=line) from None


def _segment_fields(path: PathLike, seg: object, what: str) -> tuple[float, float, str]:
    if not isinstance(seg, dict):
        raise InputError(path, f"{what} should be an object with b, d and t")
    for key in ("b", "d", "t"):
        if key not in seg:
            raise InputError(path, f"{what} has no \"{key}\"")
    b = json_number(path, seg["b"], f"the start (b) of {what}")
    d = json_number(path, seg["d"], f"the duration (d) of {what}")
    if d < 0:
        raise InputError(path, f"the duration (d) of {what} is negative ({d:g} s)")
    t = json_str(path, seg["t"], f"the text (t) of {what}")
    return b, b + d, t


def _results(path: PathLike, text: str) -> list[tuple[int | None, object]]:
    """The result objects: one per line as pocketsphinx writes them, or one pretty-printed
    document (an object, or a list of objects) as ``jq .`` leaves them."""
    lines = [(n, line) for n, line in enumerate(text.split("\n"), 1) if line.strip()]
    if len(lines) > 1 and lines[0][1].strip() in ("{", "["):
        whole = load_json(path, text, "pocketsphinx JSON")
        return [(None, u) for u in whole] if isinstance(whole, list) else [(None, whole)]
    out = []
    for n, line in lines:
        try:
            out.append((n, load_json(path, line, "pocketsphinx JSON")))
        except InputError as exc:
            raise InputError(path, exc.problem, line=n) from None
    return out


def read_pocketsphinx_text(path: PathLike, text: str) -> Alignment:
    raw: list[RawPhone] = []
    words: list[Word] = []
    notes: list[str] = []
    noise = 0
    n_utts = 0
    for n, utt in _results(path, text):
        if not isinstance(utt, dict) or "w" not in utt:
            raise InputError(path, "expected one pocketsphinx result object {\"b\", \"d\", \"t\", \"w\"} "
                                   "per line", line=n)
        n_utts += 1
        segs = utt["w"]
        if not isinstance(segs, list):
            raise InputError(path, "\"w\" should be a list of word segments", line=n)
        for i, seg in enumerate(segs, 1):
            wstart, wend, wtext = _segment(path, seg, f"word {i}" + (f" of result {n_utts}" if n is None else ""), n)
            phones = seg.get("w")
            if phones is None:
                raise InputError(path, f"word {i} ({wtext!r}) has no phones: run pocketsphinx with "
                                       "'-phone_align yes'", line=n)
            if not isinstance(phones, list):
                raise InputError(path, f"the phones (w) of word {i} should be a list", line=n)
            filler = _is_filler_word(wtext)
            word = "" if filler else _ALT_RE.sub("", wtext.strip())
            if not filler:
                words.append(Word(wstart, wend, word))
            if not phones:
                raw.append(RawPhone(wstart, wend, "sil" if filler else wtext, line=n,
                                    where=f"word {i}"))
                continue
            for j, ph in enumerate(phones, 1):
                what = f"phone {j} of word {i} ({wtext!r})"
                pstart, pend, label = _segment(path, ph, what, n)
                label = label.strip()
                if len(label) > 2 and label[0] == "+" and label[-1] == "+":
                    label, noise = "sil", noise + 1
                raw.append(RawPhone(pstart, pend, label, word=word, line=n, where=what))
    if n_utts == 0:
        raise InputError(path, "contains no pocketsphinx results")
    if noise:
        notes.append(f"read {noise} noise phone(s) (+NSN+ etc.) as silence")
    canonical_labels(path, raw, ARPABET)
    for p in raw:
        if p.label == "sil":
            p.word = ""
    return finish(path, raw, label_set=ARPABET, words=words, notes=notes)


def read_pocketsphinx_json(path: PathLike) -> Alignment:
    """Read pocketsphinx's JSON lines with phone alignment (``-phone_align yes``)."""
    return read_with(path, read_pocketsphinx_text)


read_pocketsphinx = read_pocketsphinx_json
