"""Speech regions by energy, and phonemes spread over them by typical durations.

``detect_voiced_regions(audio)`` finds where someone is speaking: frames (25 ms windows every 10 ms)
whose level is above a threshold set from the recording itself (35 dB under its loud frames, 10 dB
over its noise floor, and never under -60 dBFS), with short gaps (stop closures, < 120 ms) bridged
and blips (< 40 ms) dropped. The name says "voiced" as the issue does; quiet unvoiced sounds at the
edges of words (a final /s/, an /h/) can fall outside, so each region is padded by 20 ms.

``distribute_phonemes(audio, transcription)`` is the no-acoustics timing: words go to regions in
order, in proportion to their typical length, whole words only (a word never straddles a pause);
when the transcript has as many phrases (split at , . ; : ! ?) as the audio has regions, phrase i
goes to region i. Inside a region each phone gets time in proportion to its class weight
(:func:`viseme_editor.phonetics.arpabet.duration_weight`: diphthongs and tense vowels longest, stops
shortest). Gaps are "sil". Silence-only audio is an :class:`InputError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from viseme_editor.core.errors import InputError
from viseme_editor.core.audio import Audio
from viseme_editor.io.audio import load_audio
from viseme_editor.core.alignment import ARPABET, Alignment, Phone, Word
from viseme_editor.phonetics.arpabet import SILENCE, duration_weight
from viseme_editor.phonetics.g2p import Transcription, TranscribedWord, text_to_phonemes

__all__ = ["Region", "frame_levels_db", "detect_voiced_regions", "distribute_phonemes", "no_speech_error"]

HOP = 0.010
WINDOW = 0.025


@dataclass(frozen=True)
class Region:
    start: float
    end: float

    @property
    def duration(self) -> float:
        return self.end - self.start


_LEVEL_BLOCK = 30000  # frames computed at a time: bounded scratch memory on long recordings


def frame_levels_db(audio: Audio, *, hop: float = HOP, window: float = WINDOW) -> np.ndarray:
    """RMS level (about the frame's mean) in dBFS of each frame; frame k covers [k*hop, k*hop + window).
    Digital silence is -120."""
    x = audio.mono().samples[:, 0]
    sr = audio.sample_rate
    h = max(1, int(round(hop * sr)))
    w = max(h, int(round(window * sr)))
    n = max(0, int(np.ceil(len(x) / h)))
    out = np.zeros(n)
    for k0 in range(0, n, _LEVEL_BLOCK):
        k1 = min(n, k0 + _LEVEL_BLOCK)
        out[k0:k1] = _levels_db(x[k0 * h:(k1 - 1) * h + w].astype(np.float64), k1 - k0, h, w)
    return out


def _levels_db(x: np.ndarray, n: int, h: int, w: int) -> np.ndarray:
    """Levels of the n frames starting at x[0], x[h], ... (zeros past the end of x)."""
    pad = np.concatenate([x, np.zeros(w + h)])
    c2 = np.concatenate([[0.0], np.cumsum(pad * pad)])
    c1 = np.concatenate([[0.0], np.cumsum(pad)])
    starts = np.arange(n) * h
    mean = (c1[starts + w] - c1[starts]) / w
    energy = (c2[starts + w] - c2[starts]) / w - mean * mean  # per-frame variance: DC offset is not speech
    return 10.0 * np.log10(np.maximum(energy, 1e-12))


def detect_voiced_regions(
    audio: Audio,
    *,
    min_gap: float = 0.12,
    min_region: float = 0.04,
    pad: float = 0.02,
    threshold_db: float | None = None,
) -> tuple[Region, ...]:
    """Speech regions (seconds, in order, non-overlapping, within the audio); () if there is none."""
    levels = frame_levels_db(audio)
    if levels.size == 0:
        return ()
    if threshold_db is None:
        loud = float(np.percentile(levels, 98))
        floor = float(np.percentile(levels, 10))
        if loud < -60.0:  # nothing above -60 dBFS: silence (or a recording too quiet to use)
            return ()
        threshold_db = max(loud - 35.0, floor + 10.0, -60.0)
        if threshold_db >= loud:  # flat noise, no contrast between speech and pauses
            return ()
    active = levels > threshold_db
    # frames to (start, end) runs
    edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(np.int8), [0]])))
    # a run of active frames k0..k1-1 spans their window centres, +-half a hop
    centre = 0.5 * WINDOW
    runs = [(edges[i] * HOP + centre - 0.5 * HOP, (edges[i + 1] - 1) * HOP + centre + 0.5 * HOP)
            for i in range(0, len(edges), 2)]
    merged: list[list[float]] = []
    for s, e in runs:
        if merged and s - merged[-1][1] < min_gap:
            merged[-1][1] = e
        else:
            merged.append([s, e])
    dur = audio.duration
    out: list[Region] = []
    for s, e in merged:
        if e - s < min_region:
            continue
        s, e = float(max(0.0, s - pad)), float(min(dur, e + pad))
        if out and s <= out[-1].end:
            out[-1] = Region(out[-1].start, e)
        else:
            out.append(Region(s, e))
    return tuple(out)


def no_speech_error(audio: Audio) -> InputError:
    peak = float(np.max(np.abs(audio.samples))) if audio.n_frames else 0.0
    level = "it is silent" if peak == 0.0 else f"the loudest sample is {20 * np.log10(peak):.0f} dBFS"
    return InputError(audio.path, f"no speech was found in the audio ({level}; {audio.duration:.2f} s)")


def _phrases(words: Sequence[TranscribedWord]) -> list[list[int]]:
    out: list[list[int]] = [[]]
    for i, w in enumerate(words):
        out[-1].append(i)
        if w.pause_after and i < len(words) - 1:
            out.append([])
    return [p for p in out if p]


def spread_words(
    words: Sequence[TranscribedWord], regions: Sequence[Region], *, use_phrases: bool = True
) -> tuple[list[Phone], list[Word]]:
    """Phones and words of ``words`` spread over ``regions`` (no silences added)."""
    if not words:
        return [], []
    regions = [r for r in regions if r.duration > 0]
    if not regions:
        raise ValueError("no time to place the words in")
    weights = [sum(duration_weight(p) for p in w.phonemes) or 1.0 for w in words]
    groups: list[list[int]] = [[] for _ in regions]
    phrases = _phrases(words)
    if use_phrases and len(phrases) == len(regions) and len(regions) > 1:
        groups = phrases
    else:
        total_w = float(sum(weights))
        total_d = float(sum(r.duration for r in regions))
        bounds = np.cumsum([r.duration for r in regions]) / total_d
        acc = 0.0
        for i, w in enumerate(weights):
            mid = (acc + 0.5 * w) / total_w
            acc += w
            r = int(np.searchsorted(bounds, mid, side="left"))
            groups[min(r, len(regions) - 1)].append(i)
    phones: list[Phone] = []
    out_words: list[Word] = []
    for region, idx in zip(regions, groups):
        if not idx:
            continue
        labels: list[tuple[str, str, float]] = []
        for i in idx:
            for p in words[i].phonemes:
                labels.append((p, words[i].text, duration_weight(p)))
        total = sum(wt for _, _, wt in labels)
        t = region.start
        starts: dict[int, float] = {}
        k = 0
        for i in idx:
            starts[i] = t
            for _ in words[i].phonemes:
                lab, word, wt = labels[k]
                end = region.end if k == len(labels) - 1 else t + region.duration * wt / total
                phones.append(Phone(t, end, lab, word))
                t = end
                k += 1
            out_words.append(Word(starts[i], t, words[i].text))
    return phones, out_words


def fill_silence(phones: Sequence[Phone], start: float, end: float, *, min_gap: float = 1e-6) -> list[Phone]:
    """``phones`` with "sil" phones filling every gap between ``start`` and ``end``."""
    out: list[Phone] = []
    t = start
    for p in sorted(phones, key=lambda q: q.start):
        if p.start - t > min_gap:
            out.append(Phone(t, p.start, SILENCE))
        out.append(p)
        t = max(t, p.end)
    if end - t > min_gap:
        out.append(Phone(t, end, SILENCE))
    return out


def distribute_phonemes(
    audio: Audio | str,
    transcription: Transcription | str,
    *,
    regions: Sequence[Region] | None = None,
) -> Alignment:
    """Phones of the transcript spread over the speech regions of ``audio`` (no acoustic model).

    ``audio`` may be a path; ``transcription`` may be plain text. Raises :class:`InputError` if the
    audio holds no speech or the transcript no words.
    """
    if not isinstance(audio, Audio):
        audio = load_audio(audio)
    if isinstance(transcription, str):
        transcription = text_to_phonemes(transcription)
    if not transcription.words:
        raise InputError(None, "the transcript has no words to place")
    if regions is None:
        regions = detect_voiced_regions(audio)
    if not regions:
        raise no_speech_error(audio)
    phones, words = spread_words(transcription.words, regions)
    notes = [
        f"timing estimated without an acoustic model: {len(transcription.phonemes)} phonemes spread over "
        f"{len(regions)} speech region{'s' if len(regions) != 1 else ''} by typical phoneme durations"
    ]
    notes += list(transcription.warnings)
    return Alignment(
        phones=tuple(fill_silence(phones, 0.0, audio.duration)),
        words=tuple(words),
        label_set=ARPABET,
        source="distribute",
        notes=tuple(notes),
    )
