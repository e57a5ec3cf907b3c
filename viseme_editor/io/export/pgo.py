"""``pgo``: the track as a Papagayo project (``lipsync version 1``), which Papagayo and Papagayo-NG open.

Layout, as Papagayo-NG's reader (``LipsyncDoc.open`` and ``LipSyncObject.open``) takes it, one
value per line (leading tabs are for people; its reader strips them): the header, the sound path,
the frame rate (a whole number), the sound duration in frames, the number of voices; per voice its
name, its text (line breaks as ``|``) and the number of phrases; per phrase its text, start frame,
end frame and number of words; per word ``<text> <start frame> <end frame> <number of phonemes>``
(the text is one token: the reader splits the line on white space); per phoneme ``<frame> <label>``.

Papagayo's model: a phoneme is a key at one frame, one phoneme per frame, held to the next one; the
last phoneme of a word holds to the word's end frame (inclusive); frames outside words are rest.
So the phones of the track become keys at their first frame (round(start * fps)), pushed one frame
on where two would share a frame; silence inside a word is written ``rest``, silence between words
is left out. Words are the track's words (frame-rounded); a phone belongs to the word it overlaps
most, and a spoken phone that overlaps none gets a word ``_`` of its own. One voice, one phrase.

Labels are Papagayo's Preston Blair set (what its mouths and Moho's switch layers show): a label
that already is one is kept; any other goes through the viseme set to the drawing of its viseme, or
to the drawing the curves' shape choice gives that viseme's pose (closure -> MBP, lip tuck -> FV,
else the nearest). A frame rate that is not whole is rounded (Papagayo stores whole frame rates).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from viseme_editor.mouth.shapes import choose_shapes

from ._common import ExportData, Interval
from .shapes import REST, shape_set

NAME = "pgo"
EXTENSION = ".pgo"
DESCRIPTION = "Papagayo / Papagayo-NG project (lipsync version 1): words and Preston Blair phonemes"
LABEL_SET = "preston_blair"
ORPHAN_WORD = "_"


@dataclass
class _Word:
    text: str
    start: int
    end: int
    phonemes: list[tuple[int, str]] = field(default_factory=list)


def _viseme(viseme_set, label: str, label_set: str = "arpabet"):
    """The viseme of `label` read in the track's own label set first (a Rhubarb B is an open mouth,
    an ARPAbet B a closure), then in the others."""
    from viseme_editor.core.errors import InputError

    for label_set in dict.fromkeys((label_set, "arpabet", LABEL_SET, "rhubarb")):
        try:
            return viseme_set.viseme_for(label, label_set)
        except (InputError, KeyError, ValueError):
            continue
    return None


class _Converter:
    """Track label -> Preston Blair drawing (cached per label)."""

    def __init__(self, data: ExportData) -> None:
        from viseme_editor.visemes import load_viseme_set

        self.viseme_set = data.viseme_set if data.viseme_set is not None else load_viseme_set()
        self.shapes = shape_set(self.viseme_set, LABEL_SET, data.parameter_names)
        self.names = set(self.shapes.names)
        self.by_viseme = {self.viseme_set.viseme_for(s, LABEL_SET).name: s for s in self.shapes.names}
        self.silence = self.viseme_set.viseme_for(REST[LABEL_SET], LABEL_SET).name
        self.parameter_names = data.parameter_names
        self.label_set = data.label_set
        self.cache: dict[str, str | None] = {}

    def __call__(self, label: str) -> str | None:
        """The drawing, or None for silence."""
        if label not in self.cache:
            self.cache[label] = self._convert(label)
        return self.cache[label]

    def _convert(self, label: str) -> str | None:
        if self.label_set == LABEL_SET and label in self.names:
            return None if label == REST[LABEL_SET] else label
        viseme = _viseme(self.viseme_set, label, self.label_set)
        if viseme is None:
            return "etc"
        if viseme.name == self.silence:
            return None
        if viseme.name in self.by_viseme:
            return self.by_viseme[viseme.name]
        rest = self.viseme_set.rest_pose
        pose = np.array([[float(viseme.mean.get(p, rest.get(p, 0.0))) for p in self.parameter_names]])
        return choose_shapes(pose, self.shapes, speech=[True])[0].shape


def _token(text: str) -> str:
    token = "_".join(text.split())
    return token or ORPHAN_WORD


def _words(data: ExportData, fps: int, convert: _Converter) -> list[_Word]:
    words = [_Word(_token(w.text), round(w.start * fps), max(round(w.start * fps), round(w.end * fps) - 1))
             for w in sorted(data.words, key=lambda w: w.start)]
    out: list[_Word] = []
    last_frame = -1
    first_word = 0  # phones go to words in order: never to a word before the previous phone's
    for phone in sorted(data.phones, key=lambda p: p.start):
        label = convert(phone.text)
        word, first_word = _word_of(phone, words, first_word, fps)
        if word is None:
            if label is None:
                continue
            word = _orphan(out, phone, fps)
        frame = max(round(phone.start * fps), last_frame + 1)
        if label is None and not word.phonemes:
            continue  # silence before the word's first phoneme is rest anyway
        word.phonemes.append((frame, label or REST[LABEL_SET]))
        last_frame = frame
        if word not in out:
            out.append(word)
    for w in out:
        while w.phonemes and w.phonemes[-1][1] == REST[LABEL_SET]:
            w.phonemes.pop()  # trailing silence of a word: the rest after it
        w.start = min(w.start, w.phonemes[0][0]) if w.phonemes else w.start
        w.end = max(w.end, w.phonemes[-1][0]) if w.phonemes else w.end
    out = [w for w in out if w.phonemes]
    for a, b in zip(out, out[1:]):
        a.end = min(a.end, max(a.phonemes[-1][0], b.phonemes[0][0] - 1))
        b.start = max(b.start, a.phonemes[-1][0] + 1)
        b.start = min(b.start, b.phonemes[0][0])
    return out


def _word_of(phone: Interval, words: list[_Word], first: int, fps: int) -> tuple[_Word | None, int]:
    """The word (from index ``first`` on) the phone overlaps most, or None; and the next ``first``."""
    best, best_overlap = None, 1e-9
    for i in range(first, len(words)):
        w = words[i]
        lo, hi = w.start / fps, (w.end + 1) / fps
        if lo >= phone.end:
            break
        overlap = min(hi, phone.end) - max(lo, phone.start)
        if overlap > best_overlap:
            best, best_overlap = i, overlap
    return (None, first) if best is None else (words[best], best)


def _orphan(out: list[_Word], phone: Interval, fps: int) -> _Word:
    """The word ``_`` that holds a spoken phone no word covers (the previous one when adjacent)."""
    start = round(phone.start * fps)
    end = max(start, round(phone.end * fps) - 1)
    if out and out[-1].text == ORPHAN_WORD and out[-1].end + 1 >= start:
        out[-1].end = max(out[-1].end, end)
        return out[-1]
    return _Word(ORPHAN_WORD, start, end)


def render(data: ExportData, *, output: str | os.PathLike[str] | None = None, **_ignored) -> str:
    fps = max(1, int(round(data.fps)))
    words = _words(data, fps, _Converter(data))
    text = " ".join(w.text for w in words)
    source = _source_project(data.source)
    kept = source is not None and source.fps == fps and _keep_source_frames(words, source)
    phrase = source.phrase if kept else (words[0].start, words[-1].end) if words else (0, 0)
    covered = max([w.end + 1 for w in words], default=0)
    if kept and source.duration >= covered:
        duration = source.duration  # the recording's length as Papagayo counted it
    else:
        duration = max(int(math.ceil(data.duration * fps - 1e-9)) + 1, covered)
    lines = ["lipsync version 1", _sound_line(data.sound_file, output), str(fps), str(duration), "1",
             "\tVoice 1", f"\t{text}", "\t1" if words else "\t0"]
    if words:
        lines += [f"\t\t{text}", f"\t\t{phrase[0]}", f"\t\t{phrase[1]}", f"\t\t{len(words)}"]
        for w in words:
            lines.append(f"\t\t\t{w.text} {w.start} {w.end} {len(w.phonemes)}")
            lines += [f"\t\t\t\t{frame} {label}" for frame, label in w.phonemes]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- what the source project had


def _sound_line(sound_file: str, output: str | os.PathLike[str] | None) -> str:
    """The recording's path as Papagayo writes it: the bare name beside the project, else relative
    to the project's folder (Papagayo-NG reads it so), else absolute; "" when there is none."""
    if not sound_file:
        return ""
    if output is None:
        return sound_file
    sound = os.path.abspath(sound_file)
    folder = os.path.dirname(os.path.abspath(os.fspath(output)))
    if os.path.dirname(sound) == folder:
        return os.path.basename(sound)
    try:
        return os.path.relpath(sound, folder)
    except ValueError:  # another drive (Windows)
        return sound


@dataclass
class _Source:
    """The frames of a Papagayo project the track was read from."""

    fps: int
    duration: int
    phrase: tuple[int, int]  # the first phrase's start, the last one's end
    words: list[tuple[str, int, int]]


def _source_project(source: str) -> _Source | None:
    """The frames of ``source`` when it is a readable Papagayo project (first voice), else None."""
    if not source.lower().endswith(".pgo") or not os.path.isfile(source):
        return None
    try:
        with open(source, encoding="utf-8", errors="replace") as fh:
            lines = [ln.strip() for ln in fh.read().splitlines()]
        fps, duration, n_voices = int(lines[2]), int(lines[3]), int(lines[4])
        if n_voices < 1:
            return None
        i, phrases, words = 8, [], []
        for _ in range(int(lines[7])):
            phrases.append((int(lines[i + 1]), int(lines[i + 2])))
            n_words, i = int(lines[i + 3]), i + 4
            for _ in range(n_words):
                word, start, end, n_phonemes = lines[i].rsplit(None, 3)
                words.append((word, int(start), int(end)))
                i += 1 + int(n_phonemes)
    except (OSError, ValueError, IndexError):
        return None
    if not phrases:
        return None
    return _Source(fps, duration, (phrases[0][0], phrases[-1][1]), words)


def _keep_source_frames(words: list[_Word], source: _Source) -> bool:
    """Give the words the end frames the source had when they are its words unchanged, and say
    whether all are (then the phrase and the sound duration are the source's too).

    Reading a project keeps words from overlapping, so a word that ended on the frame the next one
    starts (Papagayo allows it) comes back one frame shorter: any end from there to the source's
    own end is the source's word."""
    if len(words) != len(source.words):
        return False
    ends = []
    for i, (w, (text, start, end)) in enumerate(zip(words, source.words)):
        next_start = source.words[i + 1][1] if i + 1 < len(source.words) else end + 1
        if w.text != _token(text) or w.start != start or not min(end, next_start - 1) <= w.end <= end:
            return False
        ends.append(end)
    for w, end in zip(words, ends):
        w.end = end
    first, last = source.phrase
    return first <= words[0].start and last >= words[-1].end
