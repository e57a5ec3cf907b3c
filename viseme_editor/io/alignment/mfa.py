"""Montreal Forced Aligner's CSV and JSON outputs (``--output_format csv|json``).

Structure relied on (MFA's ``export_textgrid`` in ``montreal_forced_aligner/textgrid.py``):

- CSV: the header ``Begin,End,Label,Type,Speaker``, then one row per interval, grouped by speaker
  and by ``Type`` (``words`` or ``phones``). Silence has no row (the gaps are silence).
- JSON: ``{"start": 0, "end": duration, "tiers": {name: {"type": "interval", "entries":
  [[begin, end, label], ...]}}}``; a tier is named ``words``/``phones``, or with several speakers
  ``"<speaker> - words"`` / ``"<speaker> - phones"``.

Phones become the track (the label set as the labels say: ARPAbet or IPA), words are kept. With
several speakers one is read (the ``speaker`` argument, else the one with the most phones), and a
note names the others.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment, Word

from . import labels as L
from ._common import (
    PathLike,
    RawPhone,
    Speaker,
    attach_words,
    choose_speaker,
    finish,
    json_number,
    json_str,
    load_json,
    read_with,
    resolve_labels,
    with_speakers,
)

PHONE_TYPES = ("phones", "phone")
WORD_TYPES = ("words", "word")


@dataclass
class SpeakerTiers:
    """One speaker's intervals as (begin, end, label, line, where)."""

    name: str
    phones: list[tuple[float, float, str, int | None, str]] = field(default_factory=list)
    words: list[tuple[float, float, str, int | None, str]] = field(default_factory=list)


def alignment_from_speakers(path: PathLike, speakers: list[SpeakerTiers], speaker: Speaker) -> Alignment:
    """The chosen speaker's phones and words (see the module docstring)."""
    if not speakers or not any(s.phones for s in speakers):
        raise InputError(path, "has no phone intervals (MFA writes them with Type 'phones')")
    names = [s.name for s in speakers]
    counts = [len(s.phones) for s in speakers]
    chosen = speakers[choose_speaker(path, names, speaker, counts.index(max(counts)))]
    notes = []
    if len(speakers) > 1:
        notes.append(f"the file has {len(speakers)} speakers; read {chosen.name!r} and skipped "
                     + ", ".join(repr(n) for n in names if n != chosen.name))
    phones = sorted(chosen.phones, key=lambda p: (p[0], p[1]))
    raw = [RawPhone(b, e, label.strip(), line=line, where=where) for b, e, label, line, where in phones]
    if not raw:
        raise InputError(path, f"the speaker {chosen.name!r} has no phone intervals")
    label_set, label_notes = resolve_labels(path, raw)
    words = [Word(b, e, text.strip()) for b, e, text, _, _ in sorted(chosen.words, key=lambda w: (w[0], w[1]))
             if text.strip().lower() not in L.ARPABET_SILENCE]
    attach_words(raw, words, L.SILENCE[label_set])
    alignment = finish(path, raw, label_set=label_set, words=words, notes=notes + label_notes)
    return with_speakers(alignment, chosen.name, names if len(names) > 1 or chosen.name else [])


def _speaker_of(tier_name: str) -> tuple[str, str]:
    name = tier_name.strip()
    if " - " in name:
        speaker, kind = name.rsplit(" - ", 1)
        return speaker.strip(), kind.strip().lower()
    return "", name.lower()


def read_mfa_json_text(path: PathLike, text: str, speaker: Speaker = None) -> Alignment:
    data = load_json(path, text, "MFA JSON")
    if not isinstance(data, dict) or not isinstance(data.get("tiers"), dict):
        raise InputError(path, "is not MFA JSON: there is no \"tiers\" object")
    by_name: dict[str, SpeakerTiers] = {}
    for tier_name, tier in data["tiers"].items():
        who, kind = _speaker_of(tier_name)
        if kind not in PHONE_TYPES + WORD_TYPES:
            continue
        if not isinstance(tier, dict) or not isinstance(tier.get("entries"), list):
            raise InputError(path, f"the tier {tier_name!r} should be an object with an \"entries\" list")
        target = by_name.setdefault(who, SpeakerTiers(who))
        rows = target.phones if kind in PHONE_TYPES else target.words
        for i, entry in enumerate(tier["entries"], 1):
            where = f"entry {i} of tier {tier_name!r}"
            if not isinstance(entry, list) or len(entry) != 3:
                raise InputError(path, f"{where} should be [begin, end, label]")
            rows.append((json_number(path, entry[0], f"the begin of {where}"),
                         json_number(path, entry[1], f"the end of {where}"),
                         json_str(path, entry[2], f"the label of {where}"), None, where))
    return alignment_from_speakers(path, list(by_name.values()), speaker)


def read_mfa_json(path: PathLike, speaker: Speaker = None) -> Alignment:
    """Read MFA's JSON output ({"tiers": {"phones": {"entries": [[b, e, label], ...]}, ...}})."""
    return read_with(path, lambda p, t: read_mfa_json_text(p, t, speaker))


def is_mfa_json(obj: object) -> bool:
    if not isinstance(obj, dict) or not isinstance(obj.get("tiers"), dict):
        return False
    return any(isinstance(t, dict) and "entries" in t for t in obj["tiers"].values())
