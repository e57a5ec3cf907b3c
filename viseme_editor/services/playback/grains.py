"""Scrub grains: short pieces of the clip at the cursor while the user drags the playhead.

A grain is ``GRAIN_SECONDS`` (70 ms) of the converted clip centred on the cursor, with
``GRAIN_FADE`` (8 ms) raised-cosine fades. The grains play through a second stream
(:class:`GrainStream`) that stays open while the gesture lasts, playing silence between grains; a
newer grain replaces one not yet played. The player opens it on the first grain of a gesture, so
on the null sink the first grains fall into its start-up stall.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

import numpy as np
from PySide6.QtCore import QIODevice, QObject

from viseme_editor.core.audio import Audio
from viseme_editor.services.playback.device import DeviceFormat, close_stream, convert_samples, set_buffer_seconds

__all__ = ["GRAIN_SECONDS", "GRAIN_FADE", "grain_bytes", "GrainStream"]

GRAIN_SECONDS = 0.07
GRAIN_FADE = 0.008
GRAIN_BUFFER_SECONDS = 0.05  # a short buffer: the grain follows the cursor closely


def grain_bytes(pcm: np.ndarray, fmt: DeviceFormat, t: float) -> bytes:
    """The grain at clip time ``t`` of ``pcm`` (the clip converted to ``fmt``), faded in and out."""
    rate = fmt.sample_rate
    n = int(round(GRAIN_SECONDS * rate))
    a = int(round(t * rate))
    a = min(max(0, a - n // 2), max(0, pcm.shape[0] - n))
    seg = pcm[a:a + n]
    fade = int(round(GRAIN_FADE * rate))
    env = np.ones(seg.shape[0])
    if fade > 0 and seg.shape[0] > 2 * fade:
        ramp = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, fade))
        env[:fade] = ramp
        env[-fade:] = ramp[::-1]
    if fmt.sample_format == "uint8":
        out = ((seg.astype(np.float64) - 128.0) * env[:, None] + 128.0).round().astype(np.uint8)
    else:
        out = (seg.astype(np.float64) * env[:, None]).astype(seg.dtype)
    return out.tobytes()


class _GrainSource(QIODevice):
    """Pull-mode source for scrub grains: the queued grain, then silence (the stream stays open)."""

    def __init__(self, bytes_per_frame: int, silence: bytes, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._bpf = bytes_per_frame
        self._silence = silence  # one frame of silence
        self._lock = threading.Lock()
        self._pending = b""

    def queue(self, data: bytes) -> None:
        with self._lock:
            self._pending = data  # a newer grain replaces one not yet played

    def isSequential(self) -> bool:  # noqa: N802
        return True

    def readData(self, maxlen: int) -> bytes:  # noqa: N802
        n = int(maxlen) // self._bpf * self._bpf
        with self._lock:
            out = self._pending[:n]
            self._pending = self._pending[n:]
        if len(out) < n:
            out += self._silence * ((n - len(out)) // self._bpf)
        return out

    def writeData(self, data: Any) -> int:  # noqa: N802
        return -1

    def bytesAvailable(self) -> int:  # noqa: N802
        return (1 << 20) + super().bytesAvailable()


class GrainStream:
    """An open stream playing grains of ``pcm`` (the clip converted to ``fmt``) and silence between them."""

    def __init__(self, pcm: np.ndarray, fmt: DeviceFormat, new_sink: Callable[[], Any],
                 parent: QObject | None = None) -> None:
        self._pcm, self._fmt = pcm, fmt
        silence = convert_samples(Audio(np.zeros((1, 1), np.float32), fmt.sample_rate), fmt).tobytes()
        self._source = _GrainSource(fmt.bytes_per_frame, silence, parent)
        self._source.open(QIODevice.OpenModeFlag.ReadOnly)
        self.sink = new_sink()
        set_buffer_seconds(self.sink, GRAIN_BUFFER_SECONDS, fmt)
        self.sink.start(self._source)

    def play(self, t: float) -> None:
        """Play the grain at clip time ``t`` next, replacing a grain not yet played."""
        self._source.queue(grain_bytes(self._pcm, self._fmt, t))

    def close(self) -> None:
        close_stream(self.sink, self._source)
