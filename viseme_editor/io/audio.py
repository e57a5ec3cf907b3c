"""Loading speech recordings: every failure is an InputError that names the file and the problem.

``load_audio(path)`` reads any format soundfile (libsndfile 1.2) reads: WAV, FLAC, OGG/Vorbis, Opus,
MP3, AIFF ... into an :class:`Audio` of float32 samples shaped ``(n_frames, channels)``.

libsndfile's own messages ("Format not recognised.", "System error.", "flac decoder lost sync") do not
tell a user what to do, so each failure is translated: missing file, a directory, an empty file, a
file that is not audio, a damaged or truncated file, a file with no samples, samples that are not
finite numbers. A truncated WAV is not an error to libsndfile (it quietly reads what is there); here
it is, because half a line of dialogue aligned as if it were the whole line is worse than a message.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from viseme_editor.errors import InputError

__all__ = ["Audio", "load_audio"]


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


# "data : 44100 (should be 22028)": libsndfile's log when the data chunk is longer than the file.
_SHORT_CHUNK = re.compile(r"^\s*(data|SSND)\s*:\s*(\d+)\s*\(should be (\d+)\)", re.MULTILINE)
# Streaming writers leave a placeholder length in the header; that is not truncation.
_PLACEHOLDER_LENGTHS = {0, 0xFFFFFFFF, 0x7FFFFFFF, 0xFFFFFFFF - 1}


def _translate(message: str) -> str:
    m = message.lower()
    if "format not recognised" in m or "unknown format" in m:
        return "not an audio file (the format was not recognised)"
    if "unimplemented format" in m or "unsupported" in m:
        return "not a readable audio file (unknown or unsupported encoding, or the header is damaged)"
    if "malformed" in m or "no 'data' chunk" in m or "lost sync" in m or "short count" in m:
        return "the audio data is damaged or truncated"
    if "does not exist" in m or "not a regular file" in m:
        return "not a readable audio file (no audio stream found; the file may be truncated or damaged)"
    if "system error" in m:
        return "the file could not be opened"
    return f"the audio could not be read ({message.strip().rstrip('.')})"


def load_audio(path: str | os.PathLike[str]) -> Audio:
    """Read a recording. Raises :class:`InputError` naming the file and the problem on any failure."""
    import soundfile as sf

    try:
        path_str = os.fspath(path)
    except TypeError:
        raise InputError(None, f"an audio file path is needed, got {type(path).__name__}") from None
    if not path_str:
        raise InputError(None, "no audio file was given (empty path)")
    if not os.path.exists(path_str):
        raise InputError(path_str, "audio file not found")
    if os.path.isdir(path_str):
        raise InputError(path_str, "is a directory, not an audio file")
    if not os.path.isfile(path_str):
        # a pipe or device would block the read (or never end)
        raise InputError(path_str, "is not a regular file (a pipe or a device?)")
    try:
        size = os.path.getsize(path_str)
        with open(path_str, "rb"):
            pass
    except PermissionError:
        raise InputError(path_str, "cannot be read (permission denied)") from None
    except OSError as exc:
        raise InputError(path_str, f"cannot be read ({exc.strerror or exc})") from None
    if size == 0:
        raise InputError(path_str, "the file is empty (0 bytes)")

    try:
        with sf.SoundFile(path_str) as f:
            declared = f.frames
            rate = f.samplerate
            channels = f.channels
            log = f.extra_info or ""
            try:
                data = f.read(dtype="float32", always_2d=True)
            except (sf.SoundFileError, RuntimeError, MemoryError, ValueError) as exc:
                raise InputError(path_str, f"the audio data is damaged or truncated ({_clean(exc)})") from None
    except InputError:
        raise
    except (sf.SoundFileError, RuntimeError, TypeError, ValueError, OSError) as exc:
        raise InputError(path_str, _translate(_clean(exc))) from None

    if rate <= 0 or channels <= 0:
        raise InputError(path_str, f"the header is damaged (sample rate {rate}, {channels} channels)")
    for _chunk, stated, actual in _SHORT_CHUNK.findall(log):
        stated, actual = int(stated), int(actual)
        if stated not in _PLACEHOLDER_LENGTHS and stated > actual:
            raise InputError(
                path_str,
                f"the file is truncated: the header promises {stated} bytes of audio but only {actual} are present "
                f"({actual / max(stated, 1):.0%})",
            )
    if data.shape[0] == 0:
        if declared > 0:
            raise InputError(path_str, "the audio data is damaged or truncated (no samples could be decoded)")
        raise InputError(path_str, "contains no audio samples (zero length)")
    if 0 < declared < (1 << 62) and data.shape[0] < declared * 0.99 - 1:
        raise InputError(
            path_str,
            f"the file is truncated: {data.shape[0]} of {declared} sample frames could be decoded",
        )
    if not np.isfinite(data).all():
        raise InputError(path_str, "contains invalid sample values (NaN or infinity)")
    return Audio(data, rate, path_str)


def _clean(exc: BaseException) -> str:
    """libsndfile's message without the "Error opening 'path': " prefix."""
    msg = str(exc)
    msg = re.sub(r"^Error opening .*?: ", "", msg)
    msg = re.sub(r"^Error\s*:\s*", "", msg)
    return msg.strip()
