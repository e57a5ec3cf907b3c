"""Rhubarb Lip Sync output: TSV, JSON and XML (label set "rhubarb": A-H and X).

Structure relied on (Rhubarb Lip Sync README, "Output formats"):

- TSV: one cue per line, ``<time in seconds><TAB><shape>``; each shape holds until the next cue's
  time. The first cue is at 0.00. The last line is special: its time is the end of the recording
  and its shape is a closed mouth (X, or A without extended shapes); it marks the end, not a cue.
- JSON: ``{"metadata": {"soundFile": ..., "duration": ...},
  "mouthCues": [{"start": s, "end": e, "value": "X"}, ...]}``.
- XML: ``<rhubarbResult><metadata><soundFile/><duration/></metadata><mouthCues>
  <mouthCue start="0.00" end="0.05">X</mouthCue>...</mouthCues></rhubarbResult>``.

The XML is parsed with xml.etree only after a check that the document declares no DOCTYPE and no
ENTITY: with no DTD there are no external entities and no entity expansion (billion laughs).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import RHUBARB, Alignment

from ._common import (
    PathLike,
    RawPhone,
    canonical_labels,
    finish,
    json_number,
    json_str,
    load_json,
    parse_number,
    read_with,
)

_DTD_RE = re.compile(r"<!\s*(DOCTYPE|ENTITY|ELEMENT|ATTLIST|NOTATION)", re.IGNORECASE)
_XML_DECL_RE = re.compile(r"^\s*<\?xml[^>]*\?>", re.IGNORECASE)


def _finish(path: PathLike, raw: list[RawPhone], notes: list[str]) -> Alignment:
    canonical_labels(path, raw, RHUBARB)
    return finish(path, raw, label_set=RHUBARB, notes=notes)


def read_rhubarb_tsv_text(path: PathLike, text: str) -> Alignment:
    cues: list[tuple[int, float, str]] = []
    for n, line in enumerate(text.split("\n"), 1):
        s = line.strip()
        if not s:
            continue
        fields = s.split("\t") if "\t" in s else s.split()
        fields = [f.strip() for f in fields if f.strip()]
        if len(fields) != 2:
            raise InputError(path, f"expected '<time><TAB><shape>', found {s[:40]!r}", line=n)
        time = parse_number(path, fields[0], "cue time", n)
        cues.append((n, time, fields[1]))
    if len(cues) < 2:
        raise InputError(path, "has only one cue; Rhubarb TSV needs at least one cue and the final "
                               "line that marks the end")
    raw = [RawPhone(t, cues[i + 1][1], shape, line=n) for i, (n, t, shape) in enumerate(cues[:-1])]
    for i, (n, t, _shape) in enumerate(cues[1:], 1):
        if t < cues[i - 1][1]:
            raise InputError(path, f"cue time {t:g} s is earlier than the cue before it "
                                   f"({cues[i - 1][1]:g} s): cues must be in time order", line=n)
    notes = []
    last_shape = cues[-1][2].strip().upper()
    if last_shape not in ("X", "A"):
        notes.append(f"the last line (the end marker) has shape {cues[-1][2]!r}, not X or A")
    return _finish(path, raw, notes)


def _cues_from_dicts(path: PathLike, cues: object) -> list[RawPhone]:
    if not isinstance(cues, list):
        raise InputError(path, "\"mouthCues\" should be a list of cues")
    raw = []
    for i, cue in enumerate(cues, 1):
        what = f"mouth cue {i}"
        if not isinstance(cue, dict):
            raise InputError(path, f"{what} should be an object with start, end and value")
        for key in ("start", "end", "value"):
            if key not in cue:
                raise InputError(path, f"{what} has no \"{key}\"")
        raw.append(RawPhone(
            json_number(path, cue["start"], f"the start of {what}"),
            json_number(path, cue["end"], f"the end of {what}"),
            json_str(path, cue["value"], f"the value of {what}"),
            where=what,
        ))
    return raw


def read_rhubarb_json_text(path: PathLike, text: str) -> Alignment:
    data = load_json(path, text, "Rhubarb JSON")
    if not isinstance(data, dict) or "mouthCues" not in data:
        raise InputError(path, "is not Rhubarb JSON: there is no \"mouthCues\" list")
    raw = _cues_from_dicts(path, data["mouthCues"])
    if not raw:
        raise InputError(path, "\"mouthCues\" is empty")
    return _finish(path, raw, [])


def parse_xml_safely(path: PathLike, text: str) -> ET.Element:
    """Parse XML with xml.etree after refusing any DTD (DOCTYPE/ENTITY): no XXE, no billion laughs."""
    m = _DTD_RE.search(text)
    if m:
        line = text.count("\n", 0, m.start()) + 1
        raise InputError(path, f"XML declares a {m.group(1).upper()}; DTDs and entities are refused "
                               "(they can read other files or expand without bound)", line=line)
    body = _XML_DECL_RE.sub("", text, count=1)  # the text is decoded already; drop its encoding claim
    try:
        return ET.fromstring(body)
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else None
        raise InputError(path, f"is not well-formed XML ({exc})", line=line) from None
    except (ValueError, RecursionError) as exc:
        raise InputError(path, f"is not well-formed XML ({exc.__class__.__name__})") from None


def read_rhubarb_xml_text(path: PathLike, text: str) -> Alignment:
    root = parse_xml_safely(path, text)
    if root.tag != "rhubarbResult":
        raise InputError(path, f"XML root element is <{root.tag[:40]}>, not <rhubarbResult>")
    cues_el = root.find("mouthCues")
    if cues_el is None:
        raise InputError(path, "has no <mouthCues> element")
    raw = []
    for i, cue in enumerate(cues_el.findall("mouthCue"), 1):
        what = f"<mouthCue> {i}"
        start, end = cue.get("start"), cue.get("end")
        if start is None or end is None:
            raise InputError(path, f"{what} lacks the start or end attribute")
        raw.append(RawPhone(
            parse_number(path, start, f"start of {what}"),
            parse_number(path, end, f"end of {what}"),
            (cue.text or "").strip(),
            where=what,
        ))
    if not raw:
        raise InputError(path, "<mouthCues> holds no <mouthCue> elements")
    for i, cue in enumerate(raw, 1):
        if not cue.label:
            raise InputError(path, f"<mouthCue> {i} has no mouth shape")
    return _finish(path, raw, [])


def read_rhubarb_tsv(path: PathLike) -> Alignment:
    """Read Rhubarb's TSV output (time<TAB>shape; the last line marks the end)."""
    return read_with(path, read_rhubarb_tsv_text)


def read_rhubarb_json(path: PathLike) -> Alignment:
    """Read Rhubarb's JSON output ({"metadata": ..., "mouthCues": [...]})."""
    return read_with(path, read_rhubarb_json_text)


def read_rhubarb_xml(path: PathLike) -> Alignment:
    """Read Rhubarb's XML output (<rhubarbResult>), refusing any DTD."""
    return read_with(path, read_rhubarb_xml_text)


def read_rhubarb(path: PathLike) -> Alignment:
    """Read any of Rhubarb's three outputs, told apart by their first character."""
    return read_with(path, _read_any_rhubarb_text)


def _read_any_rhubarb_text(path: PathLike, text: str) -> Alignment:
    head = text.lstrip()[:1]
    if head == "{":
        return read_rhubarb_json_text(path, text)
    if head == "<":
        return read_rhubarb_xml_text(path, text)
    return read_rhubarb_tsv_text(path, text)
