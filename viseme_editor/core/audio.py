"""Speech samples: the :class:`Audio` value every layer shares (loading it is ``viseme_editor.io.audio``)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

__all__ = ["Audio"]


@dataclass(frozen=True, eq=False)
class Audio:
    """Samples in [-1, 1] as float32 ``(n_frames, channels)``, read-only; ``path`` is where they came from."""

    samples: np.ndarray
    sample_rate: int
    path: str | None = None

    def __post_init__(self) -> None:
        rate = self.sample_rate
        if isinstance(rate, float) and rate.is_integer():
            rate = int(rate)
        if not isinstance(rate, (int, np.integer)) or isinstance(rate, bool) or rate <= 0:
            raise ValueError(f"sample_rate must be a positive integer, got {self.sample_rate!r}")
        x = np.asarray(self.samples)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[1] < 1:
            raise ValueError(f"samples must have shape (n_frames, channels), got {np.shape(self.samples)}")
        x = np.array(x, dtype=np.float32, copy=True) if (x.dtype != np.float32 or x.flags.writeable) else x
        x.setflags(write=False)
        object.__setattr__(self, "samples", x)
        object.__setattr__(self, "sample_rate", int(rate))
        if self.path is not None:
            object.__setattr__(self, "path", os.fspath(self.path))

    @property
    def n_frames(self) -> int:
        return int(self.samples.shape[0])

    @property
    def channels(self) -> int:
        return int(self.samples.shape[1])

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.n_frames / self.sample_rate

    def mono(self) -> "Audio":
        """The mean of the channels (the same object if already mono)."""
        if self.channels == 1:
            return self
        return Audio(self.samples.mean(axis=1, keepdims=True, dtype=np.float64).astype(np.float32),
                     self.sample_rate, self.path)

    def resampled(self, rate: int) -> "Audio":
        """Resampled to ``rate`` Hz with a polyphase filter at the exact ratio (e.g. 22050 -> 16000 is 320/441)."""
        if isinstance(rate, float) and rate.is_integer():
            rate = int(rate)
        if not isinstance(rate, (int, np.integer)) or isinstance(rate, bool) or rate <= 0:
            raise ValueError(f"rate must be a positive integer, got {rate!r}")
        rate = int(rate)
        if rate == self.sample_rate:
            return self
        ratio = Fraction(rate, self.sample_rate)
        if self.n_frames == 0:
            y = np.zeros((0, self.channels), np.float32)
        else:
            y = _resample(self.samples.astype(np.float64), ratio.numerator, ratio.denominator)
        return Audio(y.astype(np.float32), rate, self.path)

    def channel(self, index: int = 0) -> np.ndarray:
        """One channel as a 1-D read-only view."""
        return self.samples[:, index]


# Up to this many input frames resampling is one FFT (numpy only); longer files use scipy's polyphase
# filter, whose import (~1 s cold) is then small beside the work.
FFT_RESAMPLE_MAX = 1 << 22


def _resample(x: np.ndarray, up: int, down: int) -> np.ndarray:
    """(n, channels) at rate * up / down, ceil(n * up / down) frames, zero phase (an event keeps its time)."""
    n = x.shape[0]
    n_out = -(-n * up // down)
    if n > FFT_RESAMPLE_MAX:
        from scipy.signal import resample_poly

        return resample_poly(x, up, down, axis=0)
    # zero padding keeps the circular transform from wrapping the end onto the start; the padded
    # length is a multiple of `down`, so the output grid lands exactly on the new sample times
    guard = max(256, n // 64)
    length = -(-(n + guard) // down) * down
    length_out = length * up // down
    spectrum = np.fft.rfft(x, n=length, axis=0)
    keep = min(spectrum.shape[0], length_out // 2 + 1)
    out = np.zeros((length_out // 2 + 1, x.shape[1]), complex)
    out[:keep] = spectrum[:keep]
    if up < down:  # anti-aliasing: roll the top 5% of the kept band off smoothly (less ringing)
        roll = max(1, keep // 20)
        out[keep - roll:keep] *= (0.5 + 0.5 * np.cos(np.linspace(0.0, np.pi, roll)))[:, None]
    y = np.fft.irfft(out, n=length_out, axis=0) * (length_out / length)
    return y[:n_out]
