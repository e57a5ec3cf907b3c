"""The audio device: the format the clip is converted to, and the output stream that plays a request.

The format: the clip is converted once for the device, keeping timing exact. The sample rate is the
clip's own when the device takes it, else the device's preferred rate, reached by polyphase
resampling at the exact ratio (``Audio.resampled``); so device frame k is clip time k / rate.
Channels are duplicated or averaged; samples become Float, Int16, Int32 or UInt8 as supported.

The stream (:class:`AudioStream`): a ``QAudioSink`` in pull mode reading a :class:`_PcmSource`, a
Python QIODevice that Qt's audio thread reads, so it needs the GIL: a worker that holds the GIL for
longer than the buffer (``buffer_seconds``, 0.15 s) would starve it (the benchmark measures playback
with the solver running in a thread). The source reads a :class:`_Timeline`, the current request:
seeking while playing switches the request in the same stream at once, and loops wrap inside it,
gaplessly. A stream that restarted would stall for 0.7-2 s on the null sink; after a switch the
device still plays what it had buffered (the buffer plus the server's share: ~0.2 s measured on
the null sink), so the playhead jumps to the new time and holds there until the new audio arrives.

What the device reports as played is ``QAudioSink.processedUSecs()``. On Qt 6.12's PulseAudio
backend it trailed the data Qt had pulled from the source by Qt's buffer *plus* ~130-150 ms on the
null sink, so it already excludes the server's buffering; what no API reports here is the latency
of the hardware after the server (a USB or Bluetooth output), which the player's
``set_output_latency_ms`` subtracts (a setting, or a calibration).

A failure (:meth:`AudioStream.failure`) is an open, I/O or fatal error, or a stream that stops by
itself before its data is played; an underrun is not one. On Qt 6.12 ``QAudioSink.stateChanged``
cannot be connected from Python (PySide6 cannot convert ``QAudio::State``), so the player's timer
polls ``state()`` / ``error()`` (``QtAudio`` enums).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from PySide6.QtCore import QIODevice, QObject

from viseme_editor.core.audio import Audio
from viseme_editor.services.playback.program import Program

__all__ = [
    "DeviceFormat", "SAMPLE_FORMATS", "choose_format", "convert_samples", "default_device", "device_format_for",
    "AudioOutput", "make_sink", "close_sink", "AudioStream",
]

SAMPLE_FORMATS = ("float32", "int16", "int32", "uint8")
_SAMPLE_BYTES = {"float32": 4, "int16": 2, "int32": 4, "uint8": 1}


# ----------------------------------------------------------------------------- the format


@dataclass(frozen=True)
class DeviceFormat:
    sample_rate: int
    channels: int
    sample_format: str  # one of SAMPLE_FORMATS

    @property
    def bytes_per_frame(self) -> int:
        return self.channels * _SAMPLE_BYTES[self.sample_format]


def choose_format(rate: int, channels: int, supports: Callable[[DeviceFormat], bool],
                  preferred: DeviceFormat | None = None) -> DeviceFormat | None:
    """The first format the device ``supports``: the clip's rate before the preferred rate, the
    clip's channel count before the preferred count (then 2, 1), Float before Int16, Int32, UInt8."""
    rates = [rate] + ([preferred.sample_rate] if preferred and preferred.sample_rate > 0 else []) + [48000, 44100]
    chans = [channels] + ([preferred.channels] if preferred and preferred.channels > 0 else []) + [2, 1]
    seen: set[DeviceFormat] = set()
    for r in dict.fromkeys(rates):
        for c in dict.fromkeys(chans):
            for f in SAMPLE_FORMATS:
                fmt = DeviceFormat(int(r), int(c), f)
                if fmt not in seen:
                    seen.add(fmt)
                    if supports(fmt):
                        return fmt
    return None


def convert_samples(audio: Audio, fmt: DeviceFormat) -> np.ndarray:
    """The clip as an (n_frames, fmt.channels) array of the device's sample type, at fmt.sample_rate.

    Resampling is polyphase at the exact rational ratio, so frame k is at k / fmt.sample_rate seconds.
    """
    a = audio.resampled(fmt.sample_rate) if fmt.sample_rate != audio.sample_rate else audio
    x = np.asarray(a.samples, dtype=np.float32)
    if x.shape[1] != fmt.channels:
        if fmt.channels == 1:
            x = x.mean(axis=1, keepdims=True)
        elif x.shape[1] == 1:
            x = np.repeat(x, fmt.channels, axis=1)
        elif x.shape[1] > fmt.channels:
            x = x[:, :fmt.channels]
        else:
            x = np.concatenate([x, np.repeat(x.mean(axis=1, keepdims=True), fmt.channels - x.shape[1], axis=1)], 1)
    x = np.clip(x, -1.0, 1.0)
    if fmt.sample_format == "float32":
        return np.ascontiguousarray(x, dtype=np.float32)
    if fmt.sample_format == "int16":
        return np.round(x * 32767.0).astype(np.int16)
    if fmt.sample_format == "int32":
        return np.round(x.astype(np.float64) * 2147483647.0).astype(np.int32)
    return np.round(x * 127.0 + 128.0).astype(np.uint8)


def _qt_sample_formats() -> dict[str, Any]:
    from PySide6.QtMultimedia import QAudioFormat

    f = QAudioFormat.SampleFormat
    return {"float32": f.Float, "int16": f.Int16, "int32": f.Int32, "uint8": f.UInt8}


def qt_format(fmt: DeviceFormat):
    """The ``QAudioFormat`` of ``fmt``."""
    from PySide6.QtMultimedia import QAudioFormat

    q = QAudioFormat()
    q.setSampleRate(fmt.sample_rate)
    q.setChannelCount(fmt.channels)
    q.setSampleFormat(_qt_sample_formats()[fmt.sample_format])
    return q


def from_qt_format(q) -> DeviceFormat | None:
    """``q`` (a ``QAudioFormat``) as a DeviceFormat; None when it is invalid or of another sample type."""
    names = {v: k for k, v in _qt_sample_formats().items()}
    if q.sampleRate() <= 0 or q.channelCount() <= 0 or q.sampleFormat() not in names:
        return None
    return DeviceFormat(q.sampleRate(), q.channelCount(), names[q.sampleFormat()])


def default_device():
    """The default audio output, or None when there is none (a null QAudioDevice)."""
    from PySide6.QtMultimedia import QMediaDevices

    dev = QMediaDevices.defaultAudioOutput()
    return None if dev.isNull() else dev


def device_format_for(audio: Audio, device) -> DeviceFormat | None:
    """The format ``device`` (a QAudioDevice) plays ``audio`` in (see :func:`choose_format`)."""
    preferred = from_qt_format(device.preferredFormat())
    return choose_format(audio.sample_rate, audio.channels,
                         lambda f: bool(device.isFormatSupported(qt_format(f))), preferred)


# ----------------------------------------------------------------------------- the output and its sinks


class AudioOutput:
    """The device to play on and the clip converted for it (once, on first use).

    ``device``: a QAudioDevice; None = the default output, looked up each time; a null
    ``QAudioDevice()`` = no device. ``sink_factory(device, qt_format)`` builds the sinks (default
    ``QAudioSink``, a child of ``parent``).
    """

    def __init__(self, device: Any = None, sink_factory: Callable[[Any, Any], Any] | None = None,
                 parent: QObject | None = None) -> None:
        self._device = device
        self._sink_factory = sink_factory
        self._parent = parent
        self._audio: Audio | None = None
        self.format: DeviceFormat | None = None
        self.pcm: np.ndarray | None = None
        self.speed = 1.0
        self._slow_pcm: np.ndarray | None = None  # the clip converted for playing at `speed`

    def set_audio(self, audio: Audio | None) -> None:
        self._audio, self.format, self.pcm, self._slow_pcm = audio, None, None, None

    def set_speed(self, speed: float) -> None:
        """Streams opened from now on play the clip at `speed` (slower is lower, like a tape)."""
        if speed != self.speed:
            self.speed, self._slow_pcm = float(speed), None

    def play_pcm(self) -> np.ndarray | None:
        """The clip as streams play it: `pcm`, or at another speed the clip taken as recorded at
        rate x speed and converted to the device rate (frame f is at f x speed / rate s of the clip)."""
        if self.speed == 1.0 or self._audio is None or self.format is None:
            return self.pcm
        if self._slow_pcm is None:
            a = self._audio
            self._slow_pcm = convert_samples(Audio(a.samples, int(round(a.sample_rate * self.speed))), self.format)
        return self._slow_pcm

    def device(self):
        """The device to use now, or None when there is none."""
        if self._device is not None:
            return None if self._device.isNull() else self._device
        return default_device()

    def ready(self) -> bool:
        """Whether there is a clip, a device and a format for it (the clip is converted on the first call)."""
        if self.format is not None:
            return True
        if self._audio is None:
            return False
        dev = self.device()
        fmt = None if dev is None else device_format_for(self._audio, dev)
        if fmt is None:
            return False
        self.format, self.pcm = fmt, convert_samples(self._audio, fmt)
        return True

    def sink_maker(self) -> Callable[[], Any] | None:
        """Builds sinks in the format on the current device; None when not ready or there is no device."""
        dev = self.device() if self.ready() else None
        if dev is None:
            return None
        fmt = self.format
        return lambda: make_sink(dev, fmt, self._sink_factory, self._parent)

    def open_stream(self, program: Program, buffer_seconds: float) -> AudioStream | None:
        """A stream playing ``program`` (in device frames); None when there is no usable device."""
        new_sink = self.sink_maker()
        if new_sink is None:
            return None
        return AudioStream.open(self.play_pcm(), self.format, program, new_sink, buffer_seconds, self._parent)



def make_sink(device, fmt: DeviceFormat, factory: Callable[[Any, Any], Any] | None = None,
              parent: QObject | None = None):
    """A sink for ``device`` in ``fmt``: ``factory(device, qt_format)`` when given, else a ``QAudioSink``."""
    if factory is not None:
        return factory(device, qt_format(fmt))
    from PySide6.QtMultimedia import QAudioSink

    return QAudioSink(device, qt_format(fmt), parent)


def set_buffer_seconds(sink, seconds: float, fmt: DeviceFormat) -> None:
    try:
        sink.setBufferSize(int(seconds * fmt.sample_rate) * fmt.bytes_per_frame)
    except Exception:  # noqa: BLE001 - a sink that cannot resize keeps its default
        pass


def close_sink(sink) -> None:
    try:
        sink.stop()
    finally:
        if hasattr(sink, "deleteLater"):
            sink.deleteLater()


def close_stream(sink, source) -> None:
    """Stop the sink, then close the source it read from (both are deleted by the event loop)."""
    try:
        close_sink(sink)
    finally:
        source.close()
        source.deleteLater()


# ----------------------------------------------------------------------------- the stream


class _Timeline:
    """The current play request and how many frames the source has handed out (shared with the audio thread)."""

    def __init__(self, pcm: np.ndarray) -> None:
        self.pcm = pcm
        self.lock = threading.Lock()
        self.program: Program | None = None
        self.offset = 0        # stream frame where the current program starts
        self.read_pos = 0      # stream frames handed to the device so far

    def switch(self, program: Program, offset: int | None = None) -> None:
        with self.lock:
            self.offset = self.read_pos if offset is None else offset
            self.program = program

    def read(self, n: int) -> bytes:
        with self.lock:
            prog = self.program
            if prog is None or n <= 0:
                return b""
            pieces = prog.chunks(self.read_pos - self.offset, n)
            if not pieces:
                return b""
            data = b"".join(self.pcm[a:a + c].tobytes() for a, c in pieces)
            self.read_pos += sum(c for _, c in pieces)
            return data

    def remaining(self) -> int:
        with self.lock:
            prog = self.program
            if prog is None:
                return 0
            if prog.loop:
                return 1 << 30
            return max(0, (prog.end - prog.start) - (self.read_pos - self.offset))


class _PcmSource(QIODevice):
    """Pull-mode source for QAudioSink: reads the timeline (may be called from Qt's audio thread)."""

    def __init__(self, timeline: _Timeline, bytes_per_frame: int, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._timeline = timeline
        self._bpf = bytes_per_frame

    def isSequential(self) -> bool:  # noqa: N802
        return True

    def readData(self, maxlen: int) -> bytes:  # noqa: N802
        return self._timeline.read(int(maxlen) // self._bpf)

    def writeData(self, data: Any) -> int:  # noqa: N802
        return -1

    def bytesAvailable(self) -> int:  # noqa: N802
        return min(self._timeline.remaining() * self._bpf, 1 << 30) + super().bytesAvailable()


class AudioStream:
    """An open output stream playing requests from the converted clip ``pcm`` (frames are device frames)."""

    def __init__(self, sink, source: _PcmSource, timeline: _Timeline) -> None:
        self.sink = sink
        self._source = source
        self._timeline = timeline

    @classmethod
    def open(cls, pcm: np.ndarray, fmt: DeviceFormat, program: Program, new_sink: Callable[[], Any],
             buffer_seconds: float, parent: QObject | None = None) -> AudioStream | None:
        """Start playing ``program`` on a sink from ``new_sink()``; None when the sink fails at once."""
        timeline = _Timeline(pcm)
        timeline.switch(program, offset=0)
        source = _PcmSource(timeline, fmt.bytes_per_frame, parent)
        source.open(QIODevice.OpenModeFlag.ReadOnly)
        sink = new_sink()
        set_buffer_seconds(sink, buffer_seconds, fmt)
        stream = cls(sink, source, timeline)
        sink.start(source)
        if stream.failure() is not None:
            stream.close()
            return None
        return stream

    @property
    def offset(self) -> int:
        """The stream frame where the current request starts."""
        return self._timeline.offset

    def switch(self, program: Program) -> None:
        """Play ``program`` from the next frame the device reads."""
        self._timeline.switch(program)

    def played_seconds(self) -> float:
        """Stream time the device reports as played (it advances in steps)."""
        return self.sink.processedUSecs() * 1e-6

    def end_seconds(self, program: Program, rate: int) -> float | None:
        """The stream time at which ``program`` has played out, once all its data is handed over (else None)."""
        if self._timeline.remaining() != 0:
            return None
        return (self._timeline.offset + (program.end - program.start)) / rate

    def suspend(self) -> None:
        self.sink.suspend()

    def resume(self) -> None:
        self.sink.resume()

    def failure(self) -> str | None:
        """Why the stream cannot go on (an open, I/O or fatal error, or a stop we did not ask for), else None.

        An underrun (the source ran dry for a moment, or at the end) is not a failure: the stream
        continues when data arrives.
        """
        from PySide6.QtMultimedia import QtAudio

        err = self.sink.error()
        if err not in (QtAudio.Error.NoError, QtAudio.Error.UnderrunError):
            return getattr(err, "name", str(err))
        if self.sink.state() == QtAudio.State.StoppedState:
            if self._timeline.remaining() == 0:
                return None  # it stopped at the end of the data: the tick finishes the request
            return "the stream stopped"
        return None

    def close(self) -> None:
        close_stream(self.sink, self._source)
