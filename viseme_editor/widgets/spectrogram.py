"""Spectrogram of a recording (pure numpy): log-magnitude STFT columns placed on the shared time axis.

Column k analyses a Hann window centred on sample k * hop (zero beyond the ends of the file), and it
is drawn over [k * hop - hop / 2, k * hop + hop / 2]: a spectral onset lines up with the waveform's
(drawing column k from k * duration / columns put every column about half a window early).

The whole-file overview has at most `max_columns` columns (its hop grows with the length); a view
zoomed in further than that is recomputed for the visible range only (`compute` with a `detail_hop`),
which costs O(columns on screen), not O(file).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

FMAX = 8000.0  # speech formants and fricatives: the band animators read
WINDOW_SECONDS = 0.025  # at least this long (rounded up to a power of two): resolves formants
FLOOR = 1e-6  # amplitude under which the dB scale stops (silence is not -inf)


@dataclass(frozen=True)
class Spectrogram:
    db: np.ndarray  # (columns, bins) dB, float32
    first: int  # index k of the first column (its centre is sample first * hop)
    hop: int  # samples between column centres
    rate: int
    df: float  # Hz between bins

    @property
    def columns(self) -> int:
        return int(self.db.shape[0])

    @property
    def column_width(self) -> float:
        return self.hop / self.rate

    @property
    def centres(self) -> np.ndarray:
        """Time (s) of each column's window centre."""
        return (self.first + np.arange(self.columns)) * self.hop / self.rate

    @property
    def t0(self) -> float:
        """Left edge of the image: the first centre minus half a hop."""
        return (self.first - 0.5) * self.hop / self.rate

    @property
    def t1(self) -> float:
        return self.t0 + self.columns * self.column_width

    @property
    def rect(self) -> tuple[float, float, float, float]:
        """(x, y, width, height) of the image in data coordinates: bin j centred on j * df."""
        return self.t0, -0.5 * self.df, self.columns * self.column_width, self.db.shape[1] * self.df

    def covers(self, t0: float, t1: float) -> bool:
        return self.t0 <= t0 and t1 <= self.t1


def window_length(rate: int) -> int:
    return 1 << int(np.ceil(np.log2(max(64.0, rate * WINDOW_SECONDS))))


def base_hop(rate: int) -> int:
    """The finest hop: a quarter window (75 % overlap)."""
    return window_length(rate) // 4


def overview_hop(n: int, rate: int, max_columns: int) -> int:
    return max(base_hop(rate), int(np.ceil(n / max(1, max_columns))))


def detail_hop(span: float, rate: int, columns: int) -> int:
    """The hop that gives about `columns` columns over `span` seconds, never finer than `base_hop`."""
    return max(base_hop(rate), int(np.ceil(span * rate / max(1, columns))))


def _frames(x: np.ndarray, starts: np.ndarray, nperseg: int) -> np.ndarray:
    """(len(starts), nperseg) copies of x[s:s + nperseg], zeros outside x (only the few edge frames
    are filled one by one: padding the whole file would copy it)."""
    inside = (starts >= 0) & (starts + nperseg <= len(x))
    if inside.all():  # the usual zoomed-in range: one gather, no zero fill
        return sliding_window_view(x, nperseg)[starts]
    out = np.zeros((len(starts), nperseg), np.float32)
    if inside.any():
        out[inside] = sliding_window_view(x, nperseg)[starts[inside]]
    for row in np.flatnonzero(~inside):
        s = int(starts[row])
        a, b = max(0, s), min(len(x), s + nperseg)
        if a < b:
            out[row, a - s:b - s] = x[a:b]
    return out


def compute(samples: np.ndarray, rate: int, hop: int, t0: float = 0.0, t1: float = np.inf,
            fmax: float = FMAX) -> Spectrogram:
    """The columns on the grid k * hop whose centres cover [t0, t1] (one more each side), clipped to the file."""
    from scipy import fft  # ~4x numpy's rfft on float32 frames (the whole cost of a zoomed-in recompute)

    x = np.ascontiguousarray(samples, dtype=np.float32).reshape(-1)
    nperseg = window_length(rate)
    last = max(0, (len(x) - 1) // hop)
    k0 = int(np.clip(np.floor(t0 * rate / hop) - 1, 0, last))
    k1 = int(np.clip(np.ceil(min(t1, len(x) / rate) * rate / hop) + 1, k0, last))
    starts = np.arange(k0, k1 + 1) * hop - nperseg // 2
    frames = _frames(x, starts, nperseg)
    frames *= np.hanning(nperseg).astype(np.float32)
    df = rate / nperseg
    bins = min(nperseg // 2, int(np.ceil(min(fmax, rate / 2) / df))) + 1
    mag = np.abs(fft.rfft(frames, axis=1)[:, :bins])
    db = (20.0 * np.log10(mag + FLOOR)).astype(np.float32)
    return Spectrogram(db, k0, int(hop), int(rate), float(df))


def overview(samples: np.ndarray, rate: int, max_columns: int = 6000, fmax: float = FMAX) -> Spectrogram:
    """The whole file in at most about `max_columns` columns: a 10-minute file costs as much as a 1-minute one."""
    n = int(np.size(samples))
    return compute(samples, rate, overview_hop(n, rate, max_columns), fmax=fmax)
