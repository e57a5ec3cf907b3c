"""Automatic timing: forced alignment of a transcript to a recording with pocketsphinx 5.

    alignment = force_align(load_audio("line.wav"), "my name is not baldy")

How
---
The audio is mixed to mono, resampled to 16 kHz at the exact ratio and converted to int16, as the
pocketsphinx US English model wants. One decoder (``lm=None``, very wide beams: ``bestpath=False,
beam=1e-200, pbeam=1e-200, wbeam=1e-150``) is loaded on first use and kept; a lock serialises its
use. The default beams fail on synthetic speech; the 1e-100/1e-80 beams of ENVIRONMENT.md still
failed on about one espeak-ng line in five and on every line longer than about 15 s (measured), the
wider ones on none of those, at about 15% more time. The cepstral mean is reset before each pass so
a result does not depend on what the decoder aligned before. Words it does not know (and words whose pronunciation
the user chose) are added with ``add_word`` under an alias, so the aligner always says what the
transcript says. Pass 1 (``set_align_text``) finds the words with optional silences, pass 2
(``set_alignment``) the phones in 10 ms frames.

Phone labels are mapped back to the CMU dictionary's stressed labels: pocketsphinx may choose a
dictionary variant (the(2) = DH IY), the variant whose phonemes match supplies the stress digits.
Silence is "sil"; the alignment covers the audio from 0 to its end without gaps.

What is checked, and what happens when it fails
-----------------------------------------------
pocketsphinx can fail outright ("Final result does not match the grammar"), and it can silently
push the end of the transcript into silence (fast speech, or words that were never spoken). So the
aligned words must equal the transcript, and each of the last aligned words must lie on speech (the
energy detector of :mod:`viseme_editor.phonetics.voiced`). pocketsphinx also hides a transcript
word that was not spoken by putting a long pause on speech and squeezing the words beside it to its
minimum of 3 frames per phone: such words are spread over that stretch by typical durations instead,
with a note. The words up to the first failure are kept; then, in this order:

1. the rest of the transcript is aligned again, alone, on the rest of the audio (pocketsphinx often
   recovers when it starts fresh after the point where it lost track) - at most a few rounds;
2. if nothing could be aligned at all and the audio has as many pauses as the transcript has
   phrases (punctuation), each phrase is aligned to its stretch of audio separately;
3. what is still left is spread over the speech regions after the last aligned word by typical
   phoneme durations (:func:`viseme_editor.phonetics.voiced.spread_words`); if there is no speech
   left (words not spoken, or the recording cut short) they are squeezed into the time that is left,
   shortening the last aligned word if there is none.

Every step taken is said in ``Alignment.notes`` (source "pocketsphinx", or "pocketsphinx+fallback").

Stops refined on the waveform
-----------------------------
pocketsphinx's 10 ms frames and blurred models can start a stop's closure on the vowel before it
(the P of "up" on the vowel's loudest part). By default (``refine=True``) each stop's start is then
moved to the onset of its closure gap and its end to just after its release burst where the signal
shows them clearly (:mod:`viseme_editor.phonetics.refine`); ``AlignReport.boundaries_moved`` counts
the moves (not a note: ``Alignment.notes`` is shown to the user as a message).

Long recordings
---------------
pocketsphinx's time and memory grow faster than the length of what it aligns (an hour passed 8 GB),
and it finds no alignment at all for many espeak-ng recordings of two minutes (measured). A recording
longer than ``max_chunk_seconds`` (60 s) is therefore aligned chunk by chunk with the one decoder.
A chunk's audio runs from the end of the last word kept to a pause at most that far on; it is given
the words expected there (phone weight per second of speech, measured on what was aligned so far),
rather too few than too many: given more words than the audio holds pocketsphinx finds no alignment,
then the chunk is tried again with fewer. Only the words that end by the longest pause in the middle
part of the chunk (its core) are kept; the next chunk starts after them. A chunk that cannot be aligned
is tried again at half the length (down to 8 s), then has the words expected in its core spread over
its speech, with a note naming its time range. The
audio is resampled and measured block by block, so memory is linear in length with a bounded peak
for the aligner. :func:`force_align_report` also says which chunks were used.
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import threading
import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

import numpy as np

from viseme_editor.core.errors import InputError
from viseme_editor.core.audio import FFT_RESAMPLE_MAX, Audio
from viseme_editor.io.audio import load_audio
from viseme_editor.core.alignment import ARPABET, Alignment, Phone, Word
from viseme_editor.phonetics import cmu
from viseme_editor.phonetics.arpabet import SILENCE, base, duration_weight, is_vowel
from viseme_editor.phonetics.refine import refine_alignment
from viseme_editor.phonetics.g2p import DICTIONARY, Transcription, TranscribedWord, text_to_phonemes
from viseme_editor.phonetics.voiced import (
    Region,
    detect_voiced_regions,
    fill_silence,
    no_speech_error,
    spread_words,
)

__all__ = ["AlignReport", "MAX_CHUNK_SECONDS", "force_align", "force_align_report", "get_decoder", "decoder_load_seconds", "SAMPLE_RATE"]

log = logging.getLogger(__name__)

SAMPLE_RATE = 16000
FRAME = 0.01  # pocketsphinx frame period (s)
_DECODER_OPTIONS = dict(lm=None, samprate=SAMPLE_RATE, bestpath=False, beam=1e-200, pbeam=1e-200, wbeam=1e-150,
                        loglevel="FATAL")
_MAX_ROUNDS = 3
_CMN_INIT = "40,3,-1"  # pocketsphinx's initial cepstral mean for the en-us model
_MIN_SPEECH_OVERLAP = 0.25  # fraction of a word's span that must lie on speech to trust it
_PHRASE_PAUSE = 0.2  # s: a gap between speech regions this long separates phrases
MAX_CHUNK_SECONDS = 60.0
_CORE = (0.5, 0.75)  # a chunk's core ends at the longest pause in this part of it (fractions of its length)
_CHUNK_END = 0.85  # its audio ends at the last pause after this fraction of its length
_MIN_CHUNK = 8.0  # s: a chunk that fails is tried again at half length down to this
_CHUNK_ATTEMPTS = 3  # alignments of one chunk with more or fewer words before it is given up
_SLACK_WORDS = 3  # words added at least when a chunk was given too few
_FILL = 0.97  # a chunk is given the words expected in this fraction of its speech ...
_SHRINK = 0.92  # ... and this fraction of them again while pocketsphinx finds no alignment (too many)

_lock = threading.RLock()
_decoder = None
_decoder_load_seconds: float | None = None
_added: set[str] = set()


def get_decoder():
    """The shared pocketsphinx decoder (loaded on first call, ~0.2-0.5 s). Use it under ``decoder_lock()``."""
    global _decoder, _decoder_load_seconds
    with _lock:
        if _decoder is None:
            import pocketsphinx

            t0 = time.perf_counter()
            _decoder = pocketsphinx.Decoder(**_DECODER_OPTIONS)
            _decoder_load_seconds = time.perf_counter() - t0
            log.info("pocketsphinx decoder loaded in %.2f s", _decoder_load_seconds)
        return _decoder


def decoder_load_seconds() -> float | None:
    """How long loading the decoder took (None if not loaded yet)."""
    return _decoder_load_seconds


def decoder_lock() -> threading.RLock:
    return _lock


@dataclass
class _Aligned:
    index: int  # word index in the transcription
    start: float
    end: float
    phones: list[Phone]


_RESAMPLE_BLOCK = 120.0  # s: recordings that Audio.resampled would filter (not FFT) go block by block
_RESAMPLE_MARGIN = 1.0  # s of audio either side of a block, so the filter's edges fall outside it


def _pcm16(audio: Audio) -> np.ndarray:
    mono = audio.mono()
    if mono.n_frames <= FFT_RESAMPLE_MAX or mono.sample_rate == SAMPLE_RATE:
        x = mono.resampled(SAMPLE_RATE).samples[:, 0].astype(np.float64)
    else:
        x = _resampled_in_blocks(mono)
    peak = float(np.max(np.abs(x))) if x.size else 0.0
    out = np.empty(x.shape, np.int16)
    step = 1 << 22
    for i in range(0, len(x), step):
        y = x[i:i + step].astype(np.float64)
        if peak > 0:
            y *= 0.8 / peak  # level does not matter to the model (cepstral mean normalisation), clipping would
        out[i:i + step] = np.round(y * 32767.0)
    return out


def _resampled_in_blocks(mono: Audio) -> np.ndarray:
    """``mono`` at SAMPLE_RATE as float32, resampled in blocks cut at whole periods of the exact ratio
    (the polyphase filter that :meth:`Audio.resampled` uses on long recordings)."""
    from scipy.signal import resample_poly

    ratio = Fraction(SAMPLE_RATE, mono.sample_rate)
    up, down = ratio.numerator, ratio.denominator
    x = mono.samples[:, 0]
    n = len(x)
    block = max(down, int(_RESAMPLE_BLOCK * mono.sample_rate) // down * down)
    margin = -(-int(_RESAMPLE_MARGIN * mono.sample_rate) // down) * down
    out = np.empty(-(-n * up // down), np.float32)
    for b0 in range(0, n, block):
        b1 = min(n, b0 + block)
        lo, hi = max(0, b0 - margin), min(n, b1 + margin)
        y = resample_poly(x[lo:hi].astype(np.float64), up, down)
        o0, o1 = b0 * up // down, min(len(out), -(-b1 * up // down))
        skip = (b0 - lo) * up // down
        out[o0:o1] = y[skip:skip + o1 - o0]
    return out


def _decoder_name(decoder, word: TranscribedWord) -> str:
    """The name pocketsphinx knows ``word`` by, adding it if needed."""
    plain = [base(p) for p in word.phonemes]
    if word.source == DICTIONARY and re.fullmatch(r"[a-z0-9'\-.]+", word.text):
        if decoder.lookup_word(word.text) is not None:
            return word.text
    digest = hashlib.sha1(" ".join(plain).encode()).hexdigest()[:8]
    safe = re.sub(r"[^a-z0-9']", "_", word.text.lower()) or "w"
    name = f"{safe}__{digest}"
    if name not in _added and decoder.lookup_word(name) is None:
        decoder.add_word(name, " ".join(plain), False)
    _added.add(name)
    return name


def _strip_alt(name: str) -> str:
    return re.sub(r"\(\d+\)$", "", name)


def _is_filler(name: str) -> bool:
    return name in ("<s>", "</s>", "<sil>", "[NOISE]", "SIL") or name.startswith("+") or name.startswith("[")


def _stressed_labels(word: TranscribedWord, ps_phones: Sequence[str]) -> list[str]:
    """Our stressed labels for the phones pocketsphinx aligned to ``word``."""
    ps = [p.upper() for p in ps_phones]
    candidates = [word.phonemes, *word.alternatives]
    if word.source == DICTIONARY:
        candidates += list(cmu.pronunciations(word.text))
    for cand in candidates:
        if [base(p) for p in cand] == ps:
            return list(cand)
    # Map by edit-distance alignment to our pronunciation; unmatched vowels stay without a digit.
    ours = list(word.phonemes)
    m, n = len(ps), len(ours)
    cost = np.zeros((m + 1, n + 1))
    cost[:, 0] = np.arange(m + 1)
    cost[0, :] = np.arange(n + 1)
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            sub = 0.0 if ps[i - 1] == base(ours[j - 1]) else (0.5 if is_vowel(ps[i - 1]) == is_vowel(ours[j - 1]) else 1.0)
            cost[i, j] = min(cost[i - 1, j] + 1, cost[i, j - 1] + 1, cost[i - 1, j - 1] + sub)
    out = list(ps)
    i, j = m, n
    while i > 0 and j > 0:
        if cost[i, j] == cost[i - 1, j - 1] + (0.0 if ps[i - 1] == base(ours[j - 1]) else (0.5 if is_vowel(ps[i - 1]) == is_vowel(ours[j - 1]) else 1.0)):
            if is_vowel(ps[i - 1]) and is_vowel(ours[j - 1]) and ours[j - 1][-1].isdigit():
                out[i - 1] = ps[i - 1] + ours[j - 1][-1]
            i, j = i - 1, j - 1
        elif cost[i, j] == cost[i - 1, j] + 1:
            i -= 1
        else:
            j -= 1
    return out


def _run_pocketsphinx(decoder, pcm: np.ndarray, names: Sequence[str]):
    """Two passes over ``pcm``; returns [(name, start_frame, n_frames, [(phone, start, n)])] or raises RuntimeError."""
    decoder.set_align_text(" ".join(names))
    raw = pcm.tobytes()
    # The cepstral mean carries over between utterances; start each from the same value so that a
    # result does not depend on what was aligned before.
    decoder.set_cmn(_CMN_INIT)
    decoder.start_utt()
    decoder.process_raw(raw, full_utt=True)
    decoder.end_utt()
    if decoder.hyp() is None:
        raise RuntimeError("no alignment was found")
    decoder.set_alignment()
    decoder.set_cmn(_CMN_INIT)
    decoder.start_utt()
    decoder.process_raw(raw, full_utt=True)
    decoder.end_utt()
    al = decoder.get_alignment()
    if al is None:
        raise RuntimeError("no phone alignment was found")
    out = []
    for w in al:
        phones = [(p.name, p.start, p.duration) for p in w]
        out.append((w.name, w.start, w.duration, phones))
    return out


def _overlap(a0: float, a1: float, regions: Sequence[Region]) -> float:
    return sum(max(0.0, min(a1, r.end) - max(a0, r.start)) for r in regions)


def _align_span(
    decoder,
    pcm: np.ndarray,
    words: Sequence[TranscribedWord],
    first: int,
    last: int,
    t0: float,
    t1: float,
    regions: Sequence[Region],
) -> tuple[list[_Aligned], str | None, list[tuple[float, str]]]:
    """Align words[first:last] to the audio between t0 and t1. Returns the trusted aligned words
    (a prefix, possibly empty), a reason when not all were aligned, and notes on local repairs."""
    s0, s1 = int(round(t0 * SAMPLE_RATE)), int(round(t1 * SAMPLE_RATE))
    seg = pcm[s0:s1]
    if len(seg) < int(0.05 * SAMPLE_RATE):
        return [], "no audio is left", []
    names = [_decoder_name(decoder, w) for w in words[first:last]]
    try:
        raw = _run_pocketsphinx(decoder, seg, names)
    except RuntimeError as exc:
        return [], f"pocketsphinx found no alignment ({str(exc).strip() or 'failed'})", []
    aligned: list[_Aligned] = []
    silences: list[tuple[float, float, int]] = []  # (start, end, number of words aligned before it)
    k = first
    reason = None
    for name, sf, nf, phones in raw:
        if _is_filler(name):
            silences.append((float(t0 + sf * FRAME), float(min(t1, t0 + (sf + nf) * FRAME)), len(aligned)))
            continue
        if k >= last or _strip_alt(name) != names[k - first]:
            reason = f"pocketsphinx returned {_strip_alt(name)!r} where the transcript has {words[k].text!r}" if k < last else "pocketsphinx returned extra words"
            break
        w = words[k]
        ps_labels = [p for p, _, _ in phones]
        labels = _stressed_labels(w, ps_labels)
        ph = []
        for lab, (_p, ps_start, ps_n) in zip(labels, phones):
            a = float(t0 + ps_start * FRAME)
            b = float(min(t1, t0 + (ps_start + ps_n) * FRAME))
            ph.append(Phone(a, b, lab, w.text))
        start = float(t0 + sf * FRAME)
        end = float(min(t1, t0 + (sf + nf) * FRAME))
        aligned.append(_Aligned(k, start, end, ph))
        k += 1
    if reason is None and k < last:
        reason = f"pocketsphinx stopped after {k - first} of {last - first} words"
    # Trust check: the last aligned words must lie on speech; pocketsphinx parks words it cannot
    # place in the trailing silence.
    while aligned:
        a = aligned[-1]
        span = max(a.end - a.start, 1e-9)
        if _overlap(a.start, a.end, regions) / span >= _MIN_SPEECH_OVERLAP:
            break
        reason = (f"pocketsphinx placed {words[a.index].text!r} at {a.start:.2f}-{a.end:.2f} s, where there is no speech")
        aligned.pop()
    repairs = _repair_squeezes(aligned, silences, words, regions)
    squeezed = [a for a in aligned if len(a.phones) >= 3 and _squeezed(a)]
    if squeezed and not repairs:
        # Not changed (fast speech looks like this too), only reported.
        text = ", ".join(repr(words[a.index].text) for a in squeezed[:5])
        return aligned, reason, [(squeezed[0].start, f"pocketsphinx pressed {text} into its minimum length (30 ms a phone): "
                                 "such a word may not be in the recording - check the transcript")]
    return aligned, reason, repairs


def _squeezed(a: _Aligned) -> bool:
    """Every phone at (or near) pocketsphinx's minimum of 3 frames: the word was pressed into too little time."""
    d = [p.end - p.start for p in a.phones]
    return bool(d) and max(d) <= 0.045 + 1e-9 and sum(d) / len(d) <= 0.04 + 1e-9


def _repair_squeezes(
    aligned: list[_Aligned], silences: Sequence[tuple[float, float, int]], words: Sequence[TranscribedWord],
    regions: Sequence[Region],
) -> list[tuple[float, str]]:
    """Where pocketsphinx put a long silence on speech and squeezed the words next to it to minimum
    length (a transcript word that was not spoken, or a word said differently), spread those words over
    the speech from the silence's start to the end of the squeezed run instead. Returns (time, note)s."""
    notes: list[tuple[float, str]] = []
    for s0, s1, pos in silences:
        if pos > len(aligned):
            break  # after words the trust check dropped
        if s1 - s0 < 0.15 or _overlap(s0, s1, regions) < 0.8 * (s1 - s0):
            continue
        after = pos
        while after < len(aligned) and _squeezed(aligned[after]):
            after += 1
        before = pos
        while before > 0 and _squeezed(aligned[before - 1]):
            before -= 1
        if after == pos and before == pos:
            continue  # a pause inside a bridged gap (a long closure, a breath): nothing was squeezed
        lo = aligned[before].start if before < pos else s0
        hi = aligned[after - 1].end if after > pos else s1
        idx = list(range(before, after))
        span = [Region(max(r.start, lo), min(r.end, hi)) for r in regions if r.end > lo and r.start < hi]
        span = [r for r in span if r.duration > 0.01] or [Region(lo, hi)]
        phones, ws = spread_words([words[aligned[i].index] for i in idx], span)
        k = 0
        for i, w in zip(idx, ws):
            n = len(words[aligned[i].index].phonemes)
            aligned[i] = _Aligned(aligned[i].index, w.start, w.end, list(phones[k:k + n]))
            k += n
        text = " ".join(words[aligned[i].index].text for i in idx)
        notes.append((s0,
            f"pocketsphinx put a pause on speech at {s0:.2f}-{s1:.2f} s and squeezed {text!r} to minimum length "
            f"(a word not spoken, or said differently?); spread {text!r} over {lo:.2f}-{hi:.2f} s instead - check the transcript"
        ))
    return notes


def _phrase_groups(words: Sequence[TranscribedWord], first: int, last: int) -> list[tuple[int, int]]:
    groups, start = [], first
    for i in range(first, last):
        if words[i].pause_after or i == last - 1:
            groups.append((start, i + 1))
            start = i + 1
    return groups


def _chunks(regions: Sequence[Region], t0: float, t1: float) -> list[tuple[float, float]]:
    """Speech between t0 and t1 cut at pauses of at least _PHRASE_PAUSE (each chunk padded into its pauses)."""
    rs = [r for r in regions if r.end > t0 and r.start < t1]
    chunks: list[list[float]] = []
    for r in rs:
        if chunks and r.start - chunks[-1][1] < _PHRASE_PAUSE:
            chunks[-1][1] = r.end
        else:
            chunks.append([r.start, r.end])
    # give each chunk half of the pause on either side, so pocketsphinx sees silence around it
    out = []
    for i, (s, e) in enumerate(chunks):
        lo = t0 if i == 0 else 0.5 * (chunks[i - 1][1] + s)
        hi = t1 if i == len(chunks) - 1 else 0.5 * (e + chunks[i + 1][0])
        out.append((float(lo), float(hi)))
    return out


def _words_text(words: Sequence[TranscribedWord], a: int, b: int, limit: int = 6) -> str:
    ws = [w.text for w in words[a:b]]
    return " ".join(ws if len(ws) <= limit else ws[:limit] + ["..."])


@dataclass(frozen=True)
class AlignReport:
    """How a recording was aligned: the chunks (start, end, aligned by pocketsphinx or not), how
    many words were spread over speech regions instead of aligned, and how many stop boundaries the
    refinement moved (kept out of ``Alignment.notes``, which the editor shows as a message)."""

    chunks: tuple[tuple[float, float, bool], ...]
    words_spread: int
    boundaries_moved: int = 0  # stop boundaries moved onto closures and bursts (``refine=True``)
    refined: bool = False

    @property
    def refinement_note(self) -> str:
        """What the stop refinement did, in one line (empty when it was off)."""
        if not self.refined:
            return ""
        return f"stop boundaries refined on the waveform: {self.boundaries_moved} moved onto closures and bursts"


def force_align(
    audio: Audio | str | os.PathLike[str],
    transcript: Transcription | str,
    *,
    fallback: bool = True,
    max_chunk_seconds: float = MAX_CHUNK_SECONDS,
    refine: bool = True,
) -> Alignment:
    """Phones and words of ``transcript`` timed on ``audio`` (an :class:`Audio` or a path).

    Recordings longer than ``max_chunk_seconds`` are aligned in chunks of at most that length, cut
    at pauses (memory and time linear in length). With ``refine`` (the default) the stops' boundaries
    are then moved onto their closure gaps and release bursts in the waveform where it shows them
    clearly (:mod:`viseme_editor.phonetics.refine`).

    Raises :class:`InputError` when the audio cannot be read, holds no speech, or the transcript has
    no words; with ``fallback=False`` also when pocketsphinx cannot align every word.
    """
    return force_align_report(audio, transcript, fallback=fallback, max_chunk_seconds=max_chunk_seconds, refine=refine)[0]


def force_align_report(
    audio: Audio | str | os.PathLike[str],
    transcript: Transcription | str,
    *,
    fallback: bool = True,
    max_chunk_seconds: float = MAX_CHUNK_SECONDS,
    refine: bool = True,
) -> tuple[Alignment, AlignReport]:
    """:func:`force_align` and a report of the chunks it used."""
    if not isinstance(audio, Audio):
        audio = load_audio(audio)
    transcription = text_to_phonemes(transcript) if isinstance(transcript, str) else transcript
    words = transcription.words
    if not words:
        raise InputError(None, "the transcript has no words to align")
    if audio.n_frames == 0:
        raise InputError(audio.path, "contains no audio samples (zero length)")
    if not max_chunk_seconds > 2.0:
        raise ValueError(f"max_chunk_seconds must be more than 2 s, got {max_chunk_seconds!r}")
    regions = detect_voiced_regions(audio)
    if not regions:
        raise no_speech_error(audio)
    duration = audio.duration
    pcm = _pcm16(audio)
    run = _Run(words, regions, pcm, audio.path, fallback)
    with _lock:
        run.decoder = get_decoder()
        if duration <= max_chunk_seconds:
            run.align_whole(0.0, duration)
        else:
            run.align_chunked(duration, max_chunk_seconds)
    aligned = sorted(run.aligned, key=lambda a: a.index)
    _absorb_pauses_on_speech(aligned, regions)
    phones = [p for a in aligned for p in a.phones]
    phones = _clean_phones(phones, duration)
    out_words = tuple(Word(a.start, a.end, words[a.index].text) for a in aligned)
    alignment = Alignment(
        phones=tuple(fill_silence(phones, 0.0, duration)),
        words=out_words,
        label_set=ARPABET,
        source="pocketsphinx+fallback" if run.fell_back else "pocketsphinx",
        notes=tuple(run.notes) + tuple(transcription.warnings),
    )
    moved = 0
    if refine:
        alignment, moved = refine_alignment(alignment, audio)
    return alignment, AlignReport(tuple(run.chunks), run.words_spread, moved, refine)


class _Run:
    """One alignment: the words placed so far, notes, and the chunks used."""

    def __init__(self, words: Sequence[TranscribedWord], regions: Sequence[Region], pcm: np.ndarray,
                 path, fallback: bool) -> None:
        self.words, self.regions, self.pcm, self.path, self.fallback = words, regions, pcm, path, fallback
        self.decoder = None
        self.aligned: list[_Aligned] = []
        self.notes: list[str] = []
        self.fell_back = False
        self.chunks: list[tuple[float, float, bool]] = []
        self.words_spread = 0

    def span(self, first: int, last: int, t0: float, t1: float, keep_until: float = float("inf")):
        """_align_span, with the repair notes about words kept (those ending by ``keep_until``) taken."""
        got, reason, repairs = _align_span(self.decoder, self.pcm, self.words, first, last, t0, t1, self.regions)
        for at, note in repairs:
            if at <= keep_until:
                self.notes.append(note)
                self.fell_back = self.fell_back or note.startswith("pocketsphinx put a pause")
        return got, reason

    def fail(self, reason: str) -> None:
        self.fell_back = True
        if not self.fallback:
            raise InputError(self.path, f"forced alignment failed: {reason}")

    def spread(self, a: int, b: int, t0: float, t1: float) -> None:
        placed = _spread(self.words, a, b, t0, t1, self.regions, self.aligned, self.notes)
        self.words_spread += len(placed)
        self.aligned += placed

    def align_whole(self, t0: float, t1: float, first: int = 0) -> None:
        """words[first:] on t0..t1 with every fallback (the whole recording when it is short)."""
        words = self.words
        start_index, t, spread_before = first, t0, self.words_spread
        for _round in range(_MAX_ROUNDS):
            start_first, start_t = first, t
            got, reason = self.span(first, len(words), t, t1)
            self.aligned += got
            if got:
                first = got[-1].index + 1
                t = got[-1].end
            if reason is None:
                break
            self.fail(reason)
            where = f"from {start_t:.2f} s" if start_first else "from the start"
            self.notes.append(f"pocketsphinx could not align {_words_text(words, start_first, len(words))!r} {where}: {reason}")
            if not got or first >= len(words):
                break
            self.notes.append(f"aligning the remaining {len(words) - first} words again from {t:.2f} s")
        if first < len(words) and first == start_index:
            first = self.align_phrases(first, t0, t1)
        if first < len(words):
            self.spread(first, len(words), t, t1)
        self.chunks.append((t0, t1, self.words_spread == spread_before))

    def align_phrases(self, first: int, t0: float, t1: float) -> int:
        """Nothing aligned: phrase by phrase when pauses and punctuation agree. Returns the next unplaced word."""
        groups = _phrase_groups(self.words, first, len(self.words))
        chunks = _chunks(self.regions, t0, t1)
        if not (len(groups) > 1 and len(groups) == len(chunks)):
            return first
        self.notes.append(f"split into {len(groups)} phrases at pauses and aligned each separately")
        leftovers: list[tuple[int, int, float, float]] = []
        for (a, b), (c0, c1) in zip(groups, chunks):
            got, reason = self.span(a, b, c0, c1)
            self.aligned += got
            done = got[-1].index + 1 if got else a
            if done < b:
                leftovers.append((done, b, got[-1].end if got else c0, c1))
                self.notes.append(f"phrase {_words_text(self.words, a, b)!r}: {reason}")
        for a, b, c0, c1 in leftovers:
            self.spread(a, b, c0, c1)
        return len(self.words)

    def align_chunked(self, duration: float, max_chunk: float) -> None:
        """Chunk by chunk: each chunk is given the audio up to a pause at most ``max_chunk`` s on and
        rather fewer words than expected in it (given more than the audio holds, pocketsphinx finds no
        alignment; given fewer, it stretches the last ones). Only the words that end by the longest
        pause in the chunk's middle part (its core) are kept, so that stretching stays in the slack at
        the chunk's end; the next chunk starts after the last kept word."""
        words = self.words
        weight = np.concatenate([[0.0], np.cumsum([_word_weight(w) for w in words])])
        pauses = _pauses(self.regions)
        speech = _SpeechTime(self.regions)
        rate = weight[-1] / max(speech.between(0.0, duration), 1e-9)  # phone weight per second of speech
        first, t, limit = 0, 0.0, max_chunk
        while first < len(words):
            final = t + limit >= duration  # the rest of the recording, with all the words left
            if final:
                end = core_end = duration
                last = len(words)
            else:
                end = _latest_pause(pauses, t + _CHUNK_END * limit, t + limit) or t + limit
                core_end = _longest_pause(pauses, t + _CORE[0] * limit, t + _CORE[1] * limit) or t + _CORE[1] * limit
                expected = weight[first] + _FILL * rate * speech.between(t, end)
                last = min(max(int(np.searchsorted(weight, expected)), first + 1), len(words))
            got, reason, kept = self.align_chunk(first, last, t, end, core_end, may_shrink=not final)
            if final and reason is None and kept and kept[-1].index == len(words) - 1:
                self.aligned += kept
                self.chunks.append((t, duration, True))
                return
            if kept and len(kept) < len(got):  # pocketsphinx went past the core: trust the core
                self.aligned += kept
                self.chunks.append((t, core_end, True))
                nxt = got[len(kept)]
                first = nxt.index
                t = max(kept[-1].end, min(core_end, nxt.start))
            elif kept and kept[-1].end > t + 1.0:  # lost track inside the core: start again after the last good word
                self.aligned += kept
                self.chunks.append((t, kept[-1].end, True))
                first, t = kept[-1].index + 1, kept[-1].end
            elif limit > _MIN_CHUNK:  # pocketsphinx often aligns a shorter piece of what it cannot align whole
                limit = max(_MIN_CHUNK, 0.5 * limit)
                continue
            elif final:
                self.align_whole(t, duration, first)
                return
            else:
                first, t = self.spread_chunk(first, t, core_end, rate, weight, reason or "no words were aligned")
            limit = max_chunk
            rate = self.rate(weight, speech) or rate

    def align_chunk(self, first: int, last: int, t0: float, t1: float, core_end: float, *, may_shrink: bool):
        """words[first:last] on t0..t1, with fewer words if pocketsphinx finds no alignment (too many
        for the audio) and more if all of them fit in the core (too few to reach its end)."""
        words = self.words
        for _attempt in range(_CHUNK_ATTEMPTS):
            got, reason = self.span(first, last, t0, t1, keep_until=core_end)
            kept = [a for a in got if a.end <= core_end + 1e-6]
            if len(kept) < len(got):
                break
            if not got and may_shrink and last - first > 1:
                last = first + max(1, int((last - first) * _SHRINK))
            elif got and reason is None and last < len(words):
                last = min(len(words), last + max(_SLACK_WORDS, (last - first) // 5))
            else:
                break
        return got, reason, kept

    def spread_chunk(self, first: int, t: float, core_end: float, rate: float, weight: np.ndarray, reason: str) -> tuple[int, float]:
        """A chunk pocketsphinx could not align: the words expected in its core are spread over it."""
        self.fail(reason)
        expected = weight[first] + rate * _SpeechTime(self.regions).between(t, core_end)
        last = max(first + 1, min(len(self.words), int(np.searchsorted(weight, expected))))
        self.notes.append(f"pocketsphinx could not align the chunk {t:.2f}-{core_end:.2f} s "
                          f"({_words_text(self.words, first, last)!r}): {reason}")
        self.spread(first, last, t, core_end)
        self.chunks.append((t, core_end, False))
        return last, core_end

    def rate(self, weight: np.ndarray, speech: "_SpeechTime") -> float | None:
        """Phone weight per second of speech in what pocketsphinx aligned so far (None before any)."""
        if not self.aligned:
            return None
        last = self.aligned[-1]
        time_spoken = speech.between(0.0, last.end)
        return float(weight[last.index + 1] / time_spoken) if time_spoken > 1.0 else None


def _word_weight(word: TranscribedWord) -> float:
    return sum(duration_weight(p) for p in word.phonemes) or 1.0


def _pauses(regions: Sequence[Region]) -> list[tuple[float, float]]:
    """(middle, length) of each gap between speech regions."""
    return [(0.5 * (a.end + b.start), b.start - a.end) for a, b in zip(regions, regions[1:])]


def _latest_pause(pauses: Sequence[tuple[float, float]], lo: float, hi: float) -> float | None:
    inside = [m for m, _d in pauses if lo <= m <= hi]
    return inside[-1] if inside else None


def _longest_pause(pauses: Sequence[tuple[float, float]], lo: float, hi: float) -> float | None:
    inside = [(d, m) for m, d in pauses if lo <= m <= hi]
    return max(inside)[1] if inside else None


class _SpeechTime:
    """Seconds of speech between two times (cumulative over the regions)."""

    def __init__(self, regions: Sequence[Region]) -> None:
        self.starts = np.array([r.start for r in regions])
        self.ends = np.array([r.end for r in regions])

    def between(self, t0: float, t1: float) -> float:
        return float(np.sum(np.clip(np.minimum(self.ends, t1) - np.maximum(self.starts, t0), 0.0, None)))


_MAX_ABSORBED_PAUSE = 0.25


def _absorb_pauses_on_speech(aligned: list[_Aligned], regions: Sequence[Region]) -> None:
    """Short pauses between words that lie on sound (on synthetic speech pocketsphinx labels stop
    closures and the end of a nasal as silence) are given to the last phone of the word before, so the
    mouth does not drop to rest inside a phrase; the next word keeps the start pocketsphinx found (it
    measured closer to espeak-ng's phoneme starts than moving it). A real pause (quiet, or longer than
    _MAX_ABSORBED_PAUSE) stays "sil", so the mouth can rest there."""
    for a, b in zip(aligned, aligned[1:]):
        gap = b.start - a.end
        if not (1e-6 < gap < _MAX_ABSORBED_PAUSE) or not a.phones or not b.phones:
            continue
        if _overlap(a.end, b.start, regions) < 0.5 * gap:
            continue
        p = a.phones[-1]
        a.phones[-1] = Phone(p.start, b.start, p.label, p.word)
        a.end = b.start


def _spread(
    words: Sequence[TranscribedWord],
    a: int,
    b: int,
    t0: float,
    t1: float,
    regions: Sequence[Region],
    aligned: list[_Aligned],
    notes: list[str],
) -> list[_Aligned]:
    """words[a:b] spread over the speech between t0 and t1 (or squeezed into that time)."""
    span_regions = [Region(max(r.start, t0), min(r.end, t1)) for r in regions if r.end > t0 + 0.01 and r.start < t1 - 0.01]
    span_regions = [r for r in span_regions if r.duration >= 0.02]
    text = _words_text(words, a, b)
    n_phones = sum(len(w.phonemes) for w in words[a:b])
    if span_regions:
        notes.append(f"{text!r}: spread over the speech from {t0:.2f} to {t1:.2f} s by typical phoneme durations")
    else:
        need = 0.01 * n_phones
        if t1 - t0 < need:
            # No room: take time from the end of the aligned word before (keeping 70% of it).
            prev = max((x for x in aligned if x.index < a), key=lambda x: x.index, default=None)
            if prev is not None:
                new_end = max(prev.start + 0.7 * (prev.end - prev.start), t1 - need)
                if new_end < prev.end:
                    prev.phones = _compress(prev.phones, prev.start, new_end)
                    prev.end = new_end
                    t0 = new_end
        notes.append(
            f"{text!r}: no speech found for these words (not spoken, or the recording ends early); "
            f"placed in the remaining {max(t1 - t0, 0):.2f} s so the track is complete - check the transcript"
        )
        span_regions = [Region(t0, t1)] if t1 > t0 else []
    if not span_regions:
        return []
    phones, ws = spread_words(words[a:b], span_regions)
    out = []
    k = 0
    for i, w in zip(range(a, b), ws):
        ph = phones[k:k + len(words[i].phonemes)]
        k += len(words[i].phonemes)
        out.append(_Aligned(i, w.start, w.end, list(ph)))
    return out


def _compress(phones: Sequence[Phone], start: float, end: float) -> list[Phone]:
    if not phones:
        return []
    a0, a1 = phones[0].start, phones[-1].end
    scale = (end - start) / max(a1 - a0, 1e-9)
    return [Phone(start + (p.start - a0) * scale, start + (p.end - a0) * scale, p.label, p.word) for p in phones]


def _clean_phones(phones: Sequence[Phone], duration: float) -> list[Phone]:
    """Clip to the audio, keep time order, drop zero-length phones."""
    out: list[Phone] = []
    t = 0.0
    for p in phones:
        s = min(max(p.start, t), duration)
        e = min(max(p.end, s), duration)
        if e - s <= 1e-6:
            continue
        out.append(Phone(s, e, p.label, p.word))
        t = e
    return out
