"""Stop boundaries moved onto the waveform's closures and bursts, after forced alignment.

pocketsphinx times phones in 10 ms frames with models that blur a stop into its neighbours: the
closure of the P in "up" can start on the vowel's loudest part. A stop (P B T D K G) or affricate
(CH JH) has a mark in the signal that the mouth follows: the closure is a low-energy gap (lips or
tongue shut), the release a burst of high-frequency energy. :func:`refine_stops` looks for them
near the aligner's boundaries and moves the boundaries onto them:

- energy: RMS in 5 ms frames, in dB relative to the utterance's speech level (the 95th percentile of
  the frames above the noise floor's 10th percentile + 10 dB);
- a closure gap: at least 15 ms of frames 35 dB or more under that level, after a louder stretch
  (at least 6 dB over the gap's threshold in the 30 ms before it);
- the closure onset must lie within 60 ms of the stop's start, after the middle of the phone before
  and before the middle of the phone after (so the phone order is kept); a gap two stops could take
  goes to the one whose start is nearer;
- the release: the first sharp rise (10 dB in one frame) of the energy above 2 kHz at the gap's end,
  else the gap's end. The stop's end is moved to 10 ms after it when the aligner ended the stop
  before the release or more than 60 ms after it (the aspiration between is the aligner's call:
  moving the following vowel's onset onto the burst would put it before its voicing);
- a stop after a pause keeps its start (its closure is silence either way); two proposals for one
  boundary (the release of one stop, the closure of the next) give the closure;
- a move that leaves any phone shorter than 20 ms is not made.

Where no clear gap is found (voiced stops with a voice bar, fast speech) nothing moves. The result
says how many boundaries moved.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from viseme_editor.core.alignment import Alignment, Phone, Word
from viseme_editor.core.audio import Audio
from viseme_editor.phonetics.arpabet import SILENCE, base

__all__ = ["STOPS", "RefineResult", "refine_alignment", "refine_stops"]

STOPS = frozenset("P B T D K G CH JH".split())
HOP = 0.005  # s: energy frame
_GAP_DB = 35.0  # a closure frame is this far under the speech level
_MIN_GAP = 0.015  # s
_LOUDER_BEFORE_DB = 6.0  # the stretch before a closure is this much over the gap threshold
_BEFORE = 0.030  # s looked at before a gap
_SEARCH = 0.060  # s either side of the aligner's start
_BURST_DB = 10.0  # rise of the high-frequency energy in one frame
_BURST_SEARCH = (-0.005, 0.015)  # s around the gap's end where a burst is looked for
_HF_CUTOFF = 2000.0  # Hz
_AFTER_RELEASE = 0.010  # s: a moved stop ends this long after its release
_ASPIRATION = 0.060  # s after the release within which the aligner's end is kept (aspiration)
_MIN_PHONE = 0.020  # s
_FLOOR_DB = -120.0
_LEVEL_BLOCK = 1 << 20  # frames at a time


@dataclass(frozen=True)
class RefineResult:
    phones: tuple[Phone, ...]
    words: tuple[Word, ...]
    moved: int  # boundaries moved


class _Signal:
    """5 ms frame levels (dB) of mono samples, and high-frequency levels computed where asked."""

    def __init__(self, samples: np.ndarray, sample_rate: int) -> None:
        self.x, self.sr = samples, sample_rate
        self.hop = max(1, int(round(HOP * sample_rate)))
        self.db = _frame_db(samples, self.hop)
        loud = self.db[self.db > _FLOOR_DB + 1]
        if loud.size:
            floor = float(np.percentile(loud, 10))
            speech = loud[loud > floor + 10.0]
            self.level = float(np.percentile(speech if speech.size else loud, 95))
        else:
            self.level = _FLOOR_DB
        self.gap_threshold = self.level - _GAP_DB

    def frame(self, t: float) -> int:
        return int(np.floor(t * self.sr / self.hop + 1e-9))

    def time(self, k: int) -> float:
        return k * self.hop / self.sr

    def high_band_db(self, k0: int, k1: int) -> np.ndarray:
        """dB above _HF_CUTOFF of frames k0..k1-1 (filtered with some lead so the filter has settled)."""
        from scipy.signal import butter, sosfilt

        lead = 4
        a = max(0, k0 - lead)
        seg = self.x[a * self.hop:k1 * self.hop].astype(np.float64)
        cutoff = min(_HF_CUTOFF, 0.45 * self.sr)
        hf = sosfilt(butter(4, cutoff, btype="highpass", fs=self.sr, output="sos"), seg)
        return _frame_db(hf, self.hop)[k0 - a:]


def _frame_db(x: np.ndarray, hop: int) -> np.ndarray:
    n = len(x) // hop
    out = np.empty(n)
    for b0 in range(0, n, _LEVEL_BLOCK):
        b1 = min(n, b0 + _LEVEL_BLOCK)
        frames = x[b0 * hop:b1 * hop].astype(np.float64).reshape(b1 - b0, hop)
        if np.issubdtype(x.dtype, np.integer):
            frames /= 32768.0
        ms = np.mean(frames * frames, axis=1)
        out[b0:b1] = np.maximum(10.0 * np.log10(np.maximum(ms, 1e-30)), _FLOOR_DB)
    return out


def _gaps(sig: _Signal, lo: float, hi: float) -> list[tuple[float, float]]:
    """(onset, end) of each clear closure gap whose onset lies in [lo, hi]."""
    db = sig.db
    # only onsets inside [lo, hi]: the first frame starting at or after lo, the last starting by hi
    k_lo = max(1, int(np.ceil(lo * sig.sr / sig.hop - 1e-9)))
    k_hi = min(len(db) - 1, sig.frame(hi))
    min_frames = int(round(_MIN_GAP / HOP))
    before = int(round(_BEFORE / HOP))
    gaps = []
    k = k_lo
    while k <= k_hi:
        if db[k] < sig.gap_threshold and db[k - 1] >= sig.gap_threshold:
            e = k
            while e < len(db) and db[e] < sig.gap_threshold:
                e += 1
            if e - k >= min_frames and e < len(db) and np.max(db[max(0, k - before):k]) >= sig.gap_threshold + _LOUDER_BEFORE_DB:
                gaps.append((k, e))
            k = e
        k += 1
    return [(sig.time(a), sig.time(b)) for a, b in gaps]


def _release(sig: _Signal, gap_end: float) -> float:
    """The release after a gap: the first sharp high-frequency rise near its end, else its end."""
    k_end = sig.frame(gap_end)
    k0 = max(1, k_end + int(round(_BURST_SEARCH[0] / HOP)))
    k1 = min(len(sig.db), k_end + int(round(_BURST_SEARCH[1] / HOP)) + 1)
    if k1 - k0 < 1:
        return gap_end
    hf = sig.high_band_db(k0 - 1, k1)
    rise = np.diff(hf)
    hits = np.nonzero(rise >= _BURST_DB)[0]
    return sig.time(k0 + int(hits[0])) if hits.size else gap_end


def refine_alignment(alignment: Alignment, audio: Audio) -> tuple[Alignment, int]:
    """``alignment`` with its stops refined on ``audio`` (:func:`refine_stops`), and how many boundaries moved."""
    mono = audio.mono()
    r = refine_stops(alignment.phones, alignment.words, mono.samples[:, 0], mono.sample_rate)
    return dataclasses.replace(alignment, phones=r.phones, words=r.words), r.moved


def refine_stops(phones: Sequence[Phone], words: Sequence[Word], samples: np.ndarray, sample_rate: int) -> RefineResult:
    """``phones`` (contiguous, covering the audio) with each stop's start moved to its closure onset
    and its end to just after its release where the waveform shows a clear closure gap; ``words``
    follow their phones' boundaries. ``samples``: mono audio (int16 or float)."""
    phones = list(phones)
    if not phones:
        return RefineResult((), tuple(words), 0)
    sig = _Signal(samples, sample_rate)
    old = [p.start for p in phones] + [phones[-1].end]
    proposals = _proposals(phones, sig)
    bounds = list(old)
    for b, t in proposals.items():
        bounds[b] = t
    _undo_short_phones(bounds, old)
    moved = sum(1 for a, b in zip(old, bounds) if a != b)
    new_phones = tuple(Phone(bounds[i], bounds[i + 1], p.label, p.word, p.target) for i, p in enumerate(phones))
    moved_to = {a: b for a, b in zip(old, bounds) if a != b}
    new_words = tuple(Word(_moved(w.start, moved_to), _moved(w.end, moved_to), w.text) for w in words)
    return RefineResult(new_phones, new_words, moved)


def _proposals(phones: Sequence[Phone], sig: _Signal) -> dict[int, float]:
    """New times by boundary index (boundary i is the start of phone i)."""
    found: dict[float, tuple[float, int, float]] = {}  # gap onset -> (distance, stop index, gap end)
    for i, p in enumerate(phones):
        if base(p.label) not in STOPS or i == 0 or phones[i - 1].label == SILENCE:
            continue
        prev, nxt = phones[i - 1], phones[i + 1] if i + 1 < len(phones) else p
        lo = max(p.start - _SEARCH, _middle(prev))
        hi = min(p.start + _SEARCH, _middle(nxt))
        for onset, gap_end in _gaps(sig, lo, hi):
            d = abs(onset - p.start)
            if onset not in found or d < found[onset][0]:
                found[onset] = (d, i, gap_end)
    best: dict[int, tuple[float, float, float]] = {}  # stop index -> (distance, onset, gap end)
    for onset, (d, i, gap_end) in found.items():
        if i not in best or d < best[i][0]:
            best[i] = (d, onset, gap_end)
    closures = {i: onset for i, (_d, onset, _e) in best.items()}
    releases: dict[int, float] = {}
    for i, (_d, _onset, gap_end) in best.items():
        p = phones[i]
        release = _release(sig, gap_end)
        if i + 1 < len(phones) and not (release <= p.end <= release + _ASPIRATION):
            releases[i + 1] = min(release + _AFTER_RELEASE, _middle(phones[i + 1]))
    return {**releases, **closures}  # a closure wins over the release of the stop before


def _middle(p: Phone) -> float:
    return 0.5 * (p.start + p.end)


def _undo_short_phones(bounds: list[float], old: Sequence[float]) -> None:
    """Put back the moved boundaries of any phone left shorter than _MIN_PHONE, until none is."""
    while True:
        short = [i for i in range(len(bounds) - 1)
                 if bounds[i + 1] - bounds[i] < _MIN_PHONE - 1e-9 and (bounds[i] != old[i] or bounds[i + 1] != old[i + 1])]
        if not short:
            return
        for i in short:
            bounds[i], bounds[i + 1] = old[i], old[i + 1]


def _moved(t: float, moved_to: dict[float, float]) -> float:
    for old, new in moved_to.items():
        if abs(old - t) < 1e-6:
            return new
    return t
