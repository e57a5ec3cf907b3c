"""Papagayo .pgo (classic text format) and Papagayo-NG .pg2 (JSON).

Structure relied on for .pgo (the format Papagayo and Papagayo-NG write, as read by
``LipsyncDoc.open`` / ``LipSyncObject.open`` in morevnaproject-org/papagayo-ng, and its
``samples/example1.pgo``): line by line, leading tabs ignored,

    lipsync version 1
    <sound path>
    <fps>
    <sound duration in frames>
    <number of voices>
    per voice:   <name> / <text, line breaks written as |> / <number of phrases>
    per phrase:  <text> / <start frame> / <end frame> / <number of words>
    per word:    "<text> <start frame> <end frame> <number of phonemes>"
    per phoneme: "<frame> <label>"

Structure relied on for .pg2 (``LipsyncDoc.save2`` / ``copy_to_dict`` / ``open_json`` in the same
repository): a JSON object with ``version`` (2), ``sound_path``, ``fps``, ``sound_duration``
(frames), ``num_voices``, ``phoneme_set`` (newer versions; ``preston_blair`` when missing, else
``CMU_39``, ``rhubarb``, ``fleming_dobbs``) and ``voices``: each voice has ``name``, ``text``,
``phrases``; each phrase ``text``, ``start_frame``, ``end_frame``, ``words``; each word ``text``,
``start_frame``, ``end_frame``, ``phonemes``; each phoneme ``text`` and ``frame``. We read only
these fields (``id``, ``tags``, ``num_children``, ``used_phonemes`` are ignored).

Timing (Papagayo's model): a phoneme is a key at one frame and holds until the next phoneme; the
last phoneme of a word holds through the word's end frame (inclusive) but never past the next
word's first phoneme. Frames without a phoneme are "rest" (Papagayo shows rest there), so gaps
between words become the set's rest/silence phone. Seconds = frame / fps; the Alignment keeps the
fps (a document made from it is timed at the project's frame rate) and the recording the project
names when it is found beside the project (:func:`sound_beside`).
"""

from __future__ import annotations

import ntpath
import os
from dataclasses import dataclass, field, replace

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import ARPABET, PRESTON_BLAIR, RHUBARB, Alignment, Word

from . import labels as L
from ._common import (
    MAX_PHONES,
    PathLike,
    RawPhone,
    canonical_labels,
    finish,
    json_number,
    json_str,
    load_json,
    read_with,
    Speaker,
    choose_speaker,
    with_speakers,
)

MAX_FPS = 1000.0
MAX_FRAME = 10**9

# Papagayo-NG phoneme set names -> our label sets.
PG2_SETS = {"preston_blair": PRESTON_BLAIR, "cmu_39": ARPABET, "rhubarb": RHUBARB}


@dataclass
class _Phoneme:
    frame: int
    label: str
    line: int | None
    where: str


@dataclass
class _Word:
    text: str
    start: int
    end: int
    phonemes: list[_Phoneme] = field(default_factory=list)
    line: int | None = None


@dataclass
class _Voice:
    name: str
    words: list[_Word] = field(default_factory=list)


def _frame(path: PathLike, value: float, what: str, line: int | None) -> int:
    if value != int(value):
        raise InputError(path, f"{what} {value:g} is not a whole frame number", line=line)
    frame = int(value)
    if frame < 0:
        raise InputError(path, f"{what} is negative ({frame})", line=line)
    if frame > MAX_FRAME:
        raise InputError(path, f"{what} {frame} is absurdly large", line=line)
    return frame


def _fps(path: PathLike, value: float, line: int | None) -> float:
    if not (0 < value <= MAX_FPS):
        raise InputError(path, f"frame rate {value:g} fps is not a usable frame rate", line=line)
    return float(value)


def _to_alignment(path: PathLike, voices: list[_Voice], fps: float, label_set: str | None,
                  notes: list[str], speaker: Speaker = None, sound_path: str = "") -> Alignment:
    default = next((i for i, v in enumerate(voices) if any(w.phonemes for w in v.words)), None)
    if default is None:
        raise InputError(path, "has no phonemes in any voice")
    names = [v.name for v in voices]
    voice = voices[choose_speaker(path, names, speaker, default, kind="voice")]
    if not any(w.phonemes for w in voice.words):
        raise InputError(path, f"the voice {voice.name!r} has no phonemes")
    others = [v.name for v in voices if v is not voice]
    if others:
        notes.append(f"the file has {len(voices)} voices; read {voice.name!r} and skipped "
                     + ", ".join(repr(n) for n in others))
    all_labels = [p.label for w in voice.words for p in w.phonemes]
    if label_set is None:  # .pgo: Preston Blair unless the labels say otherwise
        for candidate in (PRESTON_BLAIR, ARPABET, RHUBARB):
            if all(_papagayo_label(lab, candidate) is not None for lab in all_labels):
                label_set = candidate
                break
        else:
            bad = next(p for w in voice.words for p in w.phonemes
                       if _papagayo_label(p.label, PRESTON_BLAIR) is None)
            raise InputError(path, f"unknown phoneme {bad.label!r} ({bad.where}): expected "
                                   f"{L.DESCRIPTION[PRESTON_BLAIR]}", line=bad.line)
    rest = L.SILENCE[label_set]
    seq = [(p, w) for w in voice.words for p in w.phonemes]
    if len(seq) > MAX_PHONES:
        raise InputError(path, "has too many phonemes to be a speech alignment")
    for (p, _), (q, _) in zip(seq, seq[1:]):
        if q.frame < p.frame:
            raise InputError(path, f"phoneme {q.label!r} at frame {q.frame} ({q.where}) comes before the "
                                   f"phoneme {p.label!r} at frame {p.frame}: phonemes are out of order", line=q.line)
        if q.frame == p.frame:
            raise InputError(path, f"phonemes {p.label!r} and {q.label!r} are both at frame {p.frame} "
                                   f"({q.where}); Papagayo allows one phoneme per frame", line=q.line)
    raw: list[RawPhone] = []
    cursor = 0
    for i, (p, w) in enumerate(seq):
        nxt = seq[i + 1][0].frame if i + 1 < len(seq) else None
        last_in_word = i + 1 >= len(seq) or seq[i + 1][1] is not w
        end = max(p.frame + 1, w.end + 1) if last_in_word else nxt
        if nxt is not None:
            end = min(end, nxt)
        if p.frame > cursor:
            raw.append(RawPhone(cursor / fps, p.frame / fps, rest, where="(rest between words)"))
        label = _papagayo_label(p.label, label_set)
        if label is None:
            raise InputError(path, f"unknown phoneme {p.label!r} ({p.where}): expected "
                                   f"{L.DESCRIPTION[label_set]}", line=p.line)
        raw.append(RawPhone(p.frame / fps, end / fps, label, word="" if label == rest else w.text,
                            line=p.line, where=p.where))
        cursor = end
    canonical_labels(path, raw, label_set)
    words = [Word(w.start / fps, (w.end + 1) / fps, w.text) for w in voice.words]
    # Papagayo lets a word end on the frame the next one starts; keep words from overlapping.
    words = [Word(w.start, min(w.end, words[i + 1].start) if i + 1 < len(words) else w.end, w.text)
             for i, w in enumerate(words)]
    alignment = finish(path, raw, label_set=label_set, words=words, notes=notes)
    alignment = with_speakers(alignment, voice.name, names)
    return replace(alignment, fps=fps, audio_path=sound_beside(path, sound_path))


def sound_beside(path: PathLike, sound_path: str) -> str:
    """The recording a project names, where it is: as written (absolute, or relative to the
    project's folder), else a file of that name in the project's folder (the project was moved,
    or saved on another system); "" when neither exists."""
    name = sound_path.strip()
    if not name:
        return ""
    folder = os.path.dirname(os.path.abspath(os.fspath(path)))
    candidates = [name if os.path.isabs(name) else os.path.join(folder, name),
                  os.path.join(folder, ntpath.basename(name))]
    for candidate in candidates:
        if os.path.isfile(candidate):
            return os.path.normpath(candidate)
    return ""


def _papagayo_label(label: str, label_set: str) -> str | None:
    """Papagayo writes "rest" for silence in every set (CMU_39 and rhubarb too)."""
    if label.strip().lower() == "rest":
        return L.SILENCE[label_set]
    return L.canonical(label, label_set)


# ---------------------------------------------------------------- .pgo


class _Lines:
    def __init__(self, path: PathLike, text: str) -> None:
        self.path = path
        self.lines = text.split("\n")
        while self.lines and not self.lines[-1].strip():
            self.lines.pop()  # trailing blank lines are not content
        self.i = 0

    def next(self, what: str) -> tuple[str, int]:
        if self.i >= len(self.lines):
            raise InputError(self.path, f"file ends early while reading {what} (truncated file?)")
        self.i += 1
        return self.lines[self.i - 1].strip(), self.i

    def int(self, what: str, lo: int = 0, hi: int = MAX_PHONES) -> tuple[int, int]:
        s, n = self.next(what)
        try:
            value = int(s)
        except ValueError:
            raise InputError(self.path, f"expected {what} (a whole number), found {s[:40]!r}", line=n) from None
        if not lo <= value <= hi:
            raise InputError(self.path, f"{what} is {value}, which is not sensible", line=n)
        return value, n


def _split_int(path: PathLike, tok: str, what: str, line: int) -> int:
    try:
        value = int(tok)
    except ValueError:
        raise InputError(path, f"{what} {tok[:40]!r} is not a whole number", line=line) from None
    return _frame(path, value, what, line)


def read_pgo_text(path: PathLike, text: str, speaker: Speaker = None) -> Alignment:
    r = _Lines(path, text)
    header, n = r.next("the header")
    if not header.lower().startswith("lipsync version"):
        raise InputError(path, f"is not a Papagayo file: the first line is {header[:40]!r}, "
                               "not 'lipsync version 1'", line=n)
    sound_path, _ = r.next("the sound file path")
    fps_value, n = r.int("the frame rate", 1, int(MAX_FPS))
    fps = _fps(path, fps_value, n)
    r.int("the sound duration in frames", 0, MAX_FRAME)
    n_voices, _ = r.int("the number of voices", 0, 10_000)
    voices = []
    for v in range(1, n_voices + 1):
        name, _ = r.next(f"the name of voice {v}")
        r.next(f"the text of voice {v}")
        voice = _Voice(name or f"voice {v}")
        n_phrases, _ = r.int(f"the number of phrases of voice {v}")
        for ph in range(1, n_phrases + 1):
            r.next(f"the text of phrase {ph}")
            r.int(f"the start frame of phrase {ph}", 0, MAX_FRAME)
            r.int(f"the end frame of phrase {ph}", 0, MAX_FRAME)
            n_words, _ = r.int(f"the number of words of phrase {ph}")
            for wi in range(1, n_words + 1):
                s, ln = r.next(f"word {wi} of phrase {ph}")
                fields = s.rsplit(None, 3)
                if len(fields) != 4:
                    raise InputError(path, f"expected '<word> <start frame> <end frame> <number of phonemes>', "
                                           f"found {s[:40]!r}", line=ln)
                word = _Word(fields[0], _split_int(path, fields[1], "word start frame", ln),
                             _split_int(path, fields[2], "word end frame", ln), line=ln)
                if word.end < word.start:
                    raise InputError(path, f"word {word.text!r} ends (frame {word.end}) before it starts "
                                           f"(frame {word.start})", line=ln)
                n_ph = _split_int(path, fields[3], "number of phonemes", ln)
                if n_ph > MAX_PHONES:
                    raise InputError(path, f"word {word.text!r} claims {n_ph} phonemes", line=ln)
                for _ in range(n_ph):
                    s2, ln2 = r.next(f"a phoneme of the word {word.text!r}")
                    parts = s2.split()
                    if len(parts) != 2:
                        raise InputError(path, f"expected '<frame> <phoneme>', found {s2[:40]!r}", line=ln2)
                    word.phonemes.append(_Phoneme(_split_int(path, parts[0], "phoneme frame", ln2), parts[1],
                                                  ln2, f"in the word {word.text!r}"))
                voice.words.append(word)
        voices.append(voice)
    return _to_alignment(path, voices, fps, None, [], speaker, sound_path)


def read_pgo(path: PathLike, speaker: Speaker = None) -> Alignment:
    """Read a Papagayo .pgo file ("lipsync version 1"); frames become seconds with its fps.
    ``speaker`` picks a voice (a name or a 1-based index)."""
    return read_with(path, lambda p, t: read_pgo_text(p, t, speaker))


# ---------------------------------------------------------------- .pg2


def _get(path: PathLike, obj: dict, key: str, what: str) -> object:
    if key not in obj:
        raise InputError(path, f"{what} has no \"{key}\"")
    return obj[key]


def _list(path: PathLike, value: object, what: str) -> list:
    if not isinstance(value, list):
        raise InputError(path, f"{what} should be a list")
    return value


def _obj(path: PathLike, value: object, what: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(path, f"{what} should be an object")
    return value


def read_pg2_text(path: PathLike, text: str, speaker: Speaker = None) -> Alignment:
    data = _obj(path, load_json(path, text, "Papagayo-NG JSON"), "the file")
    if "voices" not in data or "fps" not in data:
        raise InputError(path, "is not a Papagayo-NG .pg2 file: \"voices\" or \"fps\" is missing")
    fps = _fps(path, json_number(path, data["fps"], "\"fps\""), None)
    notes: list[str] = []
    set_name = data.get("phoneme_set", "preston_blair")
    set_name = json_str(path, set_name, "\"phoneme_set\"")
    label_set = PG2_SETS.get(set_name.strip().lower())
    if label_set is None:
        raise InputError(path, f"uses the phoneme set {set_name[:40]!r}; supported are "
                               "preston_blair, CMU_39 and rhubarb")
    voices = []
    for v, vdata in enumerate(_list(path, data["voices"], "\"voices\""), 1):
        vwhat = f"voice {v}"
        vdata = _obj(path, vdata, vwhat)
        name = vdata.get("name", f"voice {v}")
        voice = _Voice(name if isinstance(name, str) and name else f"voice {v}")
        for ph, pdata in enumerate(_list(path, _get(path, vdata, "phrases", vwhat), f"the phrases of {vwhat}"), 1):
            pwhat = f"phrase {ph} of {vwhat}"
            pdata = _obj(path, pdata, pwhat)
            for wi, wdata in enumerate(_list(path, _get(path, pdata, "words", pwhat), f"the words of {pwhat}"), 1):
                wwhat = f"word {wi} of {pwhat}"
                wdata = _obj(path, wdata, wwhat)
                text_ = json_str(path, _get(path, wdata, "text", wwhat), f"the text of {wwhat}")
                start = _frame(path, json_number(path, _get(path, wdata, "start_frame", wwhat),
                                                 f"the start_frame of {wwhat}"), f"the start_frame of {wwhat}", None)
                end = _frame(path, json_number(path, _get(path, wdata, "end_frame", wwhat),
                                               f"the end_frame of {wwhat}"), f"the end_frame of {wwhat}", None)
                if end < start:
                    raise InputError(path, f"{wwhat} ({text_!r}) ends (frame {end}) before it starts (frame {start})")
                word = _Word(text_, start, end)
                for pi, phdata in enumerate(_list(path, _get(path, wdata, "phonemes", wwhat),
                                                  f"the phonemes of {wwhat}"), 1):
                    phwhat = f"phoneme {pi} of {wwhat} ({text_!r})"
                    phdata = _obj(path, phdata, phwhat)
                    label = json_str(path, _get(path, phdata, "text", phwhat), f"the text of {phwhat}")
                    frame = _frame(path, json_number(path, _get(path, phdata, "frame", phwhat),
                                                     f"the frame of {phwhat}"), f"the frame of {phwhat}", None)
                    word.phonemes.append(_Phoneme(frame, label, None, phwhat))
                voice.words.append(word)
        voices.append(voice)
    if not voices:
        raise InputError(path, "has no voices")
    sound_path = data.get("sound_path", "")
    return _to_alignment(path, voices, fps, label_set, notes, speaker,
                         sound_path if isinstance(sound_path, str) else "")


def read_pg2(path: PathLike, speaker: Speaker = None) -> Alignment:
    """Read a Papagayo-NG .pg2 project (JSON); the label set comes from its "phoneme_set".
    ``speaker`` picks a voice (a name or a 1-based index)."""
    return read_with(path, lambda p, t: read_pg2_text(p, t, speaker))
