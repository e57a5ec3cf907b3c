"""Alignment importers: timed phones (and words) from the files other tools write.

    from viseme_editor.io.alignment import read_alignment
    alignment = read_alignment("line.TextGrid")     # any supported format, detected

One reader per format, each ``read_<format>(path) -> Alignment``:

=====================  ==========================================  =====================
format                 reader                                      label set
=====================  ==========================================  =====================
Praat TextGrid         :func:`read_textgrid` (long/short/chrono/   arpabet (or as found)
                       binary, MFA)
HTK .lab / .mlf        :func:`read_htk`                            arpabet (or as found)
Rhubarb TSV/JSON/XML   :func:`read_rhubarb_tsv`, ``_json``, ``_xml``  rhubarb
Papagayo .pgo          :func:`read_pgo`                            preston_blair (or as found)
Papagayo-NG .pg2       :func:`read_pg2`                            from "phoneme_set"
pocketsphinx JSON      :func:`read_pocketsphinx_json`              arpabet
MFA JSON               :func:`read_mfa_json`                       arpabet (or IPA, as found)
CSV start,end,phoneme  :func:`read_csv` (also MFA's CSV)           arpabet (or as found)
=====================  ==========================================  =====================

Every bad input (missing, empty, binary, truncated, wrong encoding, negative or overlapping times,
unknown labels, absurd sizes) raises :class:`viseme_editor.core.errors.InputError`, whose message names
the file, the line or interval where that helps, and the problem. Nothing else escapes a reader.

What an Alignment from here guarantees (the note for whoever turns it into a track)
------------------------------------------------------------------------------------
- ``phones`` are in time order, each with ``end > start`` (zero-length phones are dropped with a
  note), and never overlap: overlaps under 1 ms (rounding in the file) are clipped, larger ones
  are errors. Times are seconds from the start of the recording, in [0, 24 h].
- Gaps: TextGrid, Rhubarb, pocketsphinx and Papagayo give gap-free phones from the first phone on
  (silence is a phone). HTK and CSV can leave gaps where the file has them; a track builder should
  treat a gap as silence (rest).
- Labels are canonical in ``label_set`` (see :mod:`.labels`): ARPAbet upper case with stress
  digits kept (``AY1``) and every silence marker as ``sil`` (TIMIT/Buckeye forms and IPA phones
  are read into it); Rhubarb ``A``-``H``/``X``; Preston
  Blair ``AI E O U etc FV L MBP WQ rest``; Oculus ``sil PP FF ... ou``. The viseme set's
  mapping for that label set gives the viseme; ``labels.SILENCE[label_set]`` is the rest label.
- ``Phone.word`` is the text of the word the phone belongs to ("" for silence and where the file
  has no words); ``words`` holds the word intervals when the file had them.
- Mouth-shape sets (rhubarb, preston_blair) describe *shapes held over an interval* rather than
  phones: a shape should be targeted for its whole interval or at its start (Rhubarb and
  Papagayo key the shape at the start), not only at its centre. For phone sets the centre is the
  natural target time, as the issue says.
- ``notes`` says what the importer had to decide (tier chosen, tiers or voices skipped, clipped
  overlaps, units guessed); show them to the user.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment

from ._common import _NUMBER_RE, PathLike, Speaker, decode, load_json, read_bytes, single_speaker, with_notes
from .mfa import is_mfa_json, read_mfa_json, read_mfa_json_text
from .htk import read_htk, read_htk_text, read_lab
from .papagayo import read_pg2, read_pg2_text, read_pgo, read_pgo_text
from .pocketsphinx import read_pocketsphinx, read_pocketsphinx_json, read_pocketsphinx_text
from .rhubarb import (
    read_rhubarb,
    read_rhubarb_json,
    read_rhubarb_json_text,
    read_rhubarb_tsv,
    read_rhubarb_tsv_text,
    read_rhubarb_xml,
    read_rhubarb_xml_text,
)
from .simple_csv import _NAMES, read_csv, read_csv_text
from .textgrid import BINARY_MAGIC, read_textgrid, read_textgrid_binary, read_textgrid_text

__all__ = [
    "FORMATS",
    "detect_format",
    "read_alignment",
    "read_csv",
    "read_htk",
    "read_lab",
    "read_mfa_json",
    "read_pg2",
    "read_pgo",
    "read_pocketsphinx",
    "read_pocketsphinx_json",
    "read_rhubarb",
    "read_rhubarb_json",
    "read_rhubarb_tsv",
    "read_rhubarb_xml",
    "read_textgrid",
]

_TEXT_READERS = {
    "textgrid": read_textgrid_text,
    "htk": read_htk_text,
    "rhubarb_tsv": read_rhubarb_tsv_text,
    "rhubarb_json": read_rhubarb_json_text,
    "rhubarb_xml": read_rhubarb_xml_text,
    "pgo": read_pgo_text,
    "pg2": read_pg2_text,
    "pocketsphinx": read_pocketsphinx_text,
    "csv": read_csv_text,
    "mfa_json": read_mfa_json_text,
}
FORMATS = tuple(_TEXT_READERS)
# readers of formats that can hold several speakers take the one to read
_SPEAKER_READERS = {k: _TEXT_READERS[k] for k in ("textgrid", "pgo", "pg2", "csv", "mfa_json")}

_BY_EXTENSION = {
    ".textgrid": "textgrid",
    ".lab": "htk",
    ".mlf": "htk",
    ".rec": "htk",
    ".htk": "htk",
    ".pgo": "pgo",
    ".pg2": "pg2",
    ".xml": "rhubarb_xml",
    ".tsv": "rhubarb_tsv",
    ".csv": "csv",
}
_HTK_EXTENSIONS = {".lab", ".mlf", ".rec", ".htk"}
_PRAAT_RE = re.compile(r'(?:File\s+type\s*=\s*)?"?oo(?:Text|Binary)File')


def _is_number(tok: str) -> bool:
    return bool(_NUMBER_RE.match(tok.strip()))


def _json_kind(obj: object) -> str | None:
    if isinstance(obj, list) and obj and isinstance(obj[0], dict) and "w" in obj[0]:
        return "pocketsphinx"
    if not isinstance(obj, dict):
        return None
    if "mouthCues" in obj:
        return "rhubarb_json"
    if "voices" in obj and "fps" in obj:
        return "pg2"
    if is_mfa_json(obj):
        return "mfa_json"
    if "w" in obj and ("b" in obj or "t" in obj):
        return "pocketsphinx"
    return None


def detect_format(path: PathLike, text: str) -> str | None:
    """The format name (a key of FORMATS) from the content, using the extension to break ties;
    None when neither tells."""
    ext = Path(os.fspath(path)).suffix.lower()
    s = text.lstrip()
    head = s[:300]
    if _PRAAT_RE.match(head):
        return "textgrid"
    if head.lower().startswith("lipsync version"):
        return "pgo"
    if head.startswith("#!MLF!#"):
        return "htk"
    if head.startswith("<"):
        return "rhubarb_xml"
    if head[:1] in "{[":
        parsed = False
        for candidate in (text, s.split("\n", 1)[0]):
            try:
                kind = _json_kind(load_json(path, candidate))
            except InputError:
                continue
            parsed = True
            if kind:
                return kind
        if parsed:  # valid JSON of an unknown shape: let the extension decide
            return _BY_EXTENSION.get(ext)
        # broken JSON: hand it to the reader its keys suggest, which reports what is wrong
        if "mouthCues" in text:
            return "rhubarb_json"
        if '"voices"' in text or ext == ".pg2":
            return "pg2"
        if '"w"' in text:
            return "pocketsphinx"
        return _BY_EXTENSION.get(ext)
    first = _first_content_line(s)
    if "\t" in first or "," in first:
        delim = "\t" if "\t" in first else ","
        fields = [f.strip() for f in first.split(delim)]
        if delim == "\t" and len([f for f in fields if f]) == 2 and _is_number(fields[0]):
            return "rhubarb_tsv"
        numeric = len(fields) >= 3 and _is_number(fields[0]) and _is_number(fields[1])
        if numeric and ext in _HTK_EXTENSIONS:
            return "htk"
        if numeric or _looks_like_csv_header(fields):
            return "csv"
        return _BY_EXTENSION.get(ext)
    fields = first.split()
    if len(fields) == 2 and _is_number(fields[0]) and not _is_number(fields[1]):
        return "rhubarb_tsv"
    if len(fields) >= 3 and _is_number(fields[0]) and _is_number(fields[1]):
        return "htk"
    return _BY_EXTENSION.get(ext)


def _first_content_line(text: str) -> str:
    """The first line that is not blank or a comment, stripped ("" for none), found without
    splitting the whole file."""
    pos = 0
    while pos <= len(text):
        stop = text.find("\n", pos)
        if stop < 0:
            stop = len(text)
        line = text[pos:stop].strip()
        if line and not line.startswith("#"):
            return line
        pos = stop + 1
    return ""


def _looks_like_csv_header(fields: list[str]) -> bool:
    names = {f.strip().strip('"').lower().lstrip("\ufeff") for f in fields}
    return bool(names & set(_NAMES["start"])) and bool(names & set(_NAMES["end"]))


def read_alignment(path: PathLike, speaker: Speaker = None) -> Alignment:
    """Read an alignment file of any supported format (content decides; the extension breaks ties).

    ``speaker`` picks one speaker (MFA tier pair or Papagayo voice) by name or 1-based index;
    None reads the default one and names the others in the notes (and ``Alignment.speakers``)."""
    data = read_bytes(path)
    if data.startswith(BINARY_MAGIC):
        return read_textgrid_binary(path, data, speaker)
    notes: list[str] = []
    text = decode(path, data, notes)
    kind = detect_format(path, text)
    if kind is None:
        raise InputError(path, "is not an alignment format this program reads (TextGrid, HTK .lab, "
                               "Rhubarb TSV/JSON/XML, Papagayo .pgo/.pg2, pocketsphinx JSON, MFA CSV/JSON, CSV)")
    if kind in _SPEAKER_READERS:
        alignment = _SPEAKER_READERS[kind](path, text, speaker)
    else:
        single_speaker(path, speaker)
        alignment = _TEXT_READERS[kind](path, text)
    return with_notes(alignment, notes)
