"""Audio playback whose clock drives the playhead, with a wall-clock fallback when there is no sound.

    player = Player(playhead)                 # playhead: QObject with time, set_time(t), time_changed(float)
    player.set_audio(load_audio("line.wav"))
    player.play()                             # from the playhead
    player.play_range(1.0, 2.5, loop=True)    # play the selection, looping
    player.pause(); player.resume(); player.stop(); player.seek(1.2)
    player.begin_scrub(); player.scrub_to(t) ...; player.end_scrub()   # grains while dragging
    player.status_message.connect(statusbar.showMessage)

The clock: the audio device is the master. While playing, a GUI timer (``tick_ms``, 16 ms: display rate)
pulls the position and sets the playhead; it never counts ticks. With a device, the position comes
from what the device reports as played, ``QAudioSink.processedUSecs()``, minus ``output_latency``,
mapped through the play request (start, end, loop) in device frames. About the latency: on Qt
6.12's PulseAudio backend, processedUSecs trailed the data Qt had pulled from our source by Qt's
buffer *plus* ~130-150 ms on the null sink, so it already excludes the server's buffering; what no
API reports here is the latency of the hardware after the server (a USB or Bluetooth output), so
``set_output_latency_ms`` (default 0) is there to subtract it (a setting, or a calibration).
processedUSecs advances in steps (~12 ms on the null sink), so a small estimator
(:class:`ClockSmoother`) runs a wall clock between the steps and slews it towards the device time:
it never runs backwards, never gets more than ``MAX_LEAD`` (25 ms) ahead of the device (a stalled
or starved device holds the playhead), and jumps forward when it is more than ``SNAP`` (30 ms)
behind, so it stays within one 30 fps frame of the device.

The fallback. Without a device (``QMediaDevices.defaultAudioOutput()`` is null on these machines),
when the stream does not start within ``stall_timeout`` seconds (3 s; the null sink stalls 0.7-2 s),
when the device fails during playback (``QAudioSink.error()`` is an open, I/O or fatal error, or the
stream stops by itself before its data is played; an underrun is not a failure), or when the device
time stands still for ``stall_timeout`` mid-play, the player continues from the current position on
a ``QElapsedTimer`` and emits ``status_message`` saying that no audio output was found (and why).
``clock`` says which clock runs ("audio" / "wall"); ``clock_changed`` announces a switch.

Note for Qt 6.12: ``QAudioSink.stateChanged`` cannot be connected from Python (PySide6 cannot
convert ``QAudio::State``), so the timer polls ``state()`` / ``error()`` (``QtAudio`` enums).

Seeking while playing keeps the stream open: the source switches to the new position at once and
the playhead jumps to the new time and holds there until the device has played what it had
buffered (``buffer_seconds``, 0.15 s, plus the server's share: ~0.2 s measured on the null sink).
A stream that restarts would stall for 0.7-2 s on the null sink. Loops are gapless (the source
wraps inside the same stream). The source is a Python QIODevice read by Qt's audio thread, so it
needs the GIL: a worker that holds the GIL for longer than the buffer would starve it (the
benchmark measures playback with the solver running in a thread).

The format: the clip is converted once for the device, keeping timing exact. The sample rate is the
clip's own when the device takes it, else the device's preferred rate, reached by polyphase
resampling at the exact ratio (``Audio.resampled``); so device frame k is clip time k / rate.
Channels are duplicated or averaged; samples become Float, Int16, Int32 or UInt8 as supported.

The A/V offset (``av_offset_ms``) is added to the time given to the playhead during playback: a
positive offset shows the picture that many ms ahead of the sound (for a display that lags).
``position`` is the audio time, without the offset.

Scrubbing plays short grains (``GRAIN_SECONDS``, 70 ms with 8 ms raised-cosine fades) at the
cursor through a second stream that stays open (silence between grains) while the gesture lasts;
a newer grain replaces one not yet played. With ``begin_scrub()`` every playhead change that the
player did not make itself plays a grain. The grain stream opens on the first grain of a gesture,
so on the null sink the first grains fall into its start-up stall.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from PySide6.QtCore import QElapsedTimer, QIODevice, QObject, Qt, QTimer, Signal

from viseme_editor.core.audio import Audio

__all__ = [
    "Player", "ClockSmoother", "DeviceFormat", "Program", "choose_format", "convert_samples",
    "STOPPED", "PLAYING", "PAUSED", "AUDIO_CLOCK", "WALL_CLOCK", "NO_DEVICE_MESSAGE",
]

STOPPED, PLAYING, PAUSED = "stopped", "playing", "paused"
AUDIO_CLOCK, WALL_CLOCK = "audio", "wall"
NO_DEVICE_MESSAGE = "No audio output was found: playing silently (wall clock)."
STALLED_MESSAGE = "The audio output did not start: no audio output was found, playing silently (wall clock)."
LOST_MESSAGE = "The audio output was lost ({why}): no audio output was found, playing silently (wall clock)."

GRAIN_SECONDS = 0.07
END_GRACE = 0.5  # s without progress after the last data was handed over: the request has played out
GRAIN_FADE = 0.008
SNAP = 0.03        # s: the device is this far ahead of the smoothed clock: jump to it (under one 30 fps frame)
MAX_LEAD = 0.025   # s: the smoothed clock never leads the device by more (a stalled device holds it)
GAIN = 0.1

SAMPLE_FORMATS = ("float32", "int16", "int32", "uint8")


# ----------------------------------------------------------------------------- pure parts


@dataclass(frozen=True)
class DeviceFormat:
    sample_rate: int
    channels: int
    sample_format: str  # one of SAMPLE_FORMATS

    @property
    def bytes_per_frame(self) -> int:
        return self.channels * {"float32": 4, "int16": 2, "int32": 4, "uint8": 1}[self.sample_format]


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


@dataclass(frozen=True)
class Program:
    """One play request in frames: from ``start`` to ``end``, then (``loop``) ``loop_start``..``end`` again."""

    start: int
    end: int
    loop_start: int
    loop: bool = False

    def clip_frame(self, d: float) -> tuple[float, bool]:
        """Where ``d`` frames after the start are in the clip, and whether a non-looping request is done."""
        d = max(0.0, d)
        first = self.end - self.start
        if d < first:
            return self.start + d, False
        span = self.end - self.loop_start
        if not self.loop or span <= 0:
            return float(self.end), True
        return self.loop_start + math.fmod(d - first, span), False

    def chunks(self, d: int, n: int) -> list[tuple[int, int]]:
        """(clip frame, count) pieces for frames d .. d+n of the request (fewer at a non-looping end)."""
        out: list[tuple[int, int]] = []
        first = self.end - self.start
        span = self.end - self.loop_start
        while n > 0:
            if d < first:
                c = min(n, first - d)
                out.append((self.start + d, c))
            elif self.loop and span > 0:
                off = (d - first) % span
                c = min(n, span - off)
                out.append((self.loop_start + off, c))
            else:
                break
            d += c
            n -= c
        return out


class ClockSmoother:
    """A monotone clock between the steps of a device clock (see the module docstring)."""

    def __init__(self, snap: float = SNAP, max_lead: float = MAX_LEAD, gain: float = GAIN) -> None:
        self.snap, self.max_lead, self.gain = snap, max_lead, gain
        self.value: float | None = None
        self._wall = 0.0

    def reset(self, value: float | None = None, wall: float = 0.0) -> None:
        self.value, self._wall = value, wall

    def hold(self, wall: float) -> None:
        """Restart the wall reference without advancing (after a pause)."""
        self._wall = wall

    def update(self, raw: float, wall: float) -> float:
        if self.value is None:
            self.value, self._wall = raw, wall
            return raw
        pred = self.value + max(0.0, wall - self._wall)
        err = raw - pred
        if err > self.snap:
            pred = raw
        elif err < -self.max_lead:
            pred = raw + self.max_lead
        else:
            pred += self.gain * err
        pred = max(pred, self.value)
        self.value, self._wall = pred, wall
        return pred


# ----------------------------------------------------------------------------- Qt parts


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


def _qt_format(fmt: DeviceFormat):
    from PySide6.QtMultimedia import QAudioFormat

    q = QAudioFormat()
    q.setSampleRate(fmt.sample_rate)
    q.setChannelCount(fmt.channels)
    q.setSampleFormat({
        "float32": QAudioFormat.SampleFormat.Float, "int16": QAudioFormat.SampleFormat.Int16,
        "int32": QAudioFormat.SampleFormat.Int32, "uint8": QAudioFormat.SampleFormat.UInt8,
    }[fmt.sample_format])
    return q


def _from_qt_format(q) -> DeviceFormat | None:
    from PySide6.QtMultimedia import QAudioFormat

    names = {QAudioFormat.SampleFormat.Float: "float32", QAudioFormat.SampleFormat.Int16: "int16",
             QAudioFormat.SampleFormat.Int32: "int32", QAudioFormat.SampleFormat.UInt8: "uint8"}
    if q.sampleRate() <= 0 or q.channelCount() <= 0 or q.sampleFormat() not in names:
        return None
    return DeviceFormat(q.sampleRate(), q.channelCount(), names[q.sampleFormat()])


def default_device():
    """The default audio output, or None when there is none (a null QAudioDevice)."""
    from PySide6.QtMultimedia import QMediaDevices

    dev = QMediaDevices.defaultAudioOutput()
    return None if dev.isNull() else dev


class Player(QObject):
    """Play, pause, stop, seek, play a range (looping or not) and scrub; drives a playhead.

    Signals: ``state_changed(str)`` (STOPPED / PLAYING / PAUSED), ``position_changed(float)`` (audio
    time, each tick while playing), ``clock_changed(str)`` ("audio" / "wall"), ``status_message(str)``
    (for the status bar), ``finished()`` (a non-looping request reached its end), ``grain_played(float)``.

    ``device``: a QAudioDevice to use; None = the default output at play time; pass a null
    ``QAudioDevice()`` to force the wall clock. ``sink_factory(device, qt_format)`` builds the sink
    (default ``QAudioSink``; tests pass fakes). ``playhead`` may be None (then only signals).
    """

    state_changed = Signal(str)
    position_changed = Signal(float)
    clock_changed = Signal(str)
    status_message = Signal(str)
    finished = Signal()
    grain_played = Signal(float)

    def __init__(self, playhead: Any = None, parent: QObject | None = None, *, device: Any = None,
                 sink_factory: Callable[[Any, Any], Any] | None = None, tick_ms: int = 16,
                 stall_timeout: float = 3.0, buffer_seconds: float = 0.15) -> None:
        super().__init__(parent)
        self._playhead = None
        self._device = device
        self._sink_factory = sink_factory
        self._stall_timeout = float(stall_timeout)
        self._buffer_seconds = float(buffer_seconds)
        self._audio: Audio | None = None
        self._duration = 0.0
        self._fmt: DeviceFormat | None = None
        self._pcm: np.ndarray | None = None
        self._rate = 1
        self._state = STOPPED
        self._clock = WALL_CLOCK
        self._loop = False
        self._av_offset = 0.0
        self.output_latency = 0.0
        self._position = 0.0
        self._return_to = 0.0
        self._publishing = False
        self._scrubbing = False
        self._resume_after_scrub = False
        # audio clock state
        self._sink = None
        self._source: _PcmSource | None = None
        self._timeline: _Timeline | None = None
        self._smoother = ClockSmoother()
        self._raw0: float | None = None
        self._started = False
        self._last_raw = 0.0
        self._last_advance = 0.0
        self._start_wall = 0.0
        # wall clock state
        self._program: Program | None = None
        self._wall_base = 0.0     # frames of the program already played when the wall clock (re)started
        self._wall_timer = QElapsedTimer()
        self._elapsed = QElapsedTimer()
        self._elapsed.start()
        # scrub stream
        self._grain_sink = None
        self._grain_source: _GrainSource | None = None
        self.grains = 0
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(int(tick_ms))
        self._timer.timeout.connect(self._tick)
        if playhead is not None:
            self.set_playhead(playhead)

    # ------------------------------------------------------------------ configuration

    def set_playhead(self, playhead: Any) -> None:
        if self._playhead is not None:
            try:
                self._playhead.time_changed.disconnect(self._on_playhead_changed)
            except (RuntimeError, TypeError):
                pass
        self._playhead = playhead
        if playhead is not None:
            playhead.time_changed.connect(self._on_playhead_changed)

    def set_audio(self, audio: Audio | None, duration: float | None = None) -> None:
        """The clip to play (None: silence of ``duration`` seconds, played on the wall clock)."""
        self.stop(return_to_start=False)
        self._close_grain_stream()
        self._audio = audio
        self._fmt = None
        self._pcm = None
        if audio is None:
            self._duration = max(0.0, float(duration or 0.0))
            self._rate = 1000
        else:
            self._duration = audio.duration
            self._rate = audio.sample_rate

    @property
    def duration(self) -> float:
        return self._duration

    @property
    def state(self) -> str:
        return self._state

    @property
    def is_playing(self) -> bool:
        return self._state == PLAYING

    @property
    def clock(self) -> str:
        return self._clock

    @property
    def device_format(self) -> DeviceFormat | None:
        return self._fmt

    @property
    def position(self) -> float:
        """The audio time (s) of the last tick (or of the last seek / stop)."""
        return self._position

    def device_position(self) -> float | None:
        """The clip time the device reports as played right now, unsmoothed (None on the wall clock).

        For tests and benchmarks: ``position`` is this time smoothed between the device's steps.
        """
        sink, prog, timeline = self._sink, self._program, self._timeline
        if self._clock != AUDIO_CLOCK or sink is None or prog is None or timeline is None:
            return None
        raw = sink.processedUSecs() * 1e-6 - self.output_latency
        frame, _ = prog.clip_frame(max(0.0, raw) * self._rate - timeline.offset)
        return frame / self._rate

    @property
    def loop(self) -> bool:
        return self._loop

    def set_loop(self, loop: bool) -> None:
        """Loop the running request (from its range start, or the clip start for play()) and later ones."""
        self._loop = bool(loop)
        prog = self._program
        if prog is not None and self._state != STOPPED and prog.loop != self._loop:
            self._restart_at(self.position, self._seconds(prog.end), self._seconds(prog.loop_start), self._loop)

    @property
    def output_latency_ms(self) -> float:
        return self.output_latency * 1000.0

    def set_output_latency_ms(self, ms: float) -> None:
        """Subtracted from the device's reported time (for outputs whose report leads what is heard)."""
        if not math.isfinite(float(ms)):
            raise ValueError(f"ms must be a finite number, got {ms!r}")
        self.output_latency = float(ms) / 1000.0

    @property
    def av_offset_ms(self) -> float:
        return self._av_offset * 1000.0

    def set_av_offset_ms(self, ms: float) -> None:
        if not math.isfinite(float(ms)):
            raise ValueError(f"ms must be a finite number, got {ms!r}")
        self._av_offset = float(ms) / 1000.0

    # ------------------------------------------------------------------ transport

    def play(self, start: float | None = None) -> None:
        """Play from ``start`` (default: the playhead) to the end; with loop on, the whole clip loops."""
        t = self._playhead_time() if start is None else float(start)
        if t >= self._duration - 1e-9:
            t = 0.0
        self._begin(t, self._duration, 0.0, self._loop)

    def play_range(self, start: float, end: float, loop: bool | None = None) -> None:
        """Play ``start``..``end`` (the selection); loop it when ``loop`` (default: the loop setting)."""
        s, e = sorted((float(start), float(end)))
        s, e = max(0.0, s), min(self._duration, e)
        if e - s <= 0:
            raise ValueError(f"start..end must span some time inside the clip, got {start!r}..{end!r}")
        self._begin(s, e, s, self._loop if loop is None else bool(loop))

    def pause(self) -> None:
        if self._state != PLAYING:
            return
        self._tick()
        if self._state != PLAYING:
            return
        if self._clock == AUDIO_CLOCK and self._sink is not None:
            self._sink.suspend()
        else:
            self._wall_base = self._wall_frames()
        self._timer.stop()
        self._set_state(PAUSED)

    def resume(self) -> None:
        if self._state != PAUSED:
            return
        if self._clock == AUDIO_CLOCK and self._sink is not None:
            self._sink.resume()
            self._smoother.hold(self._now())
            self._last_advance = self._now()
        else:
            self._wall_timer.restart()
        self._timer.start()
        self._set_state(PLAYING)

    def toggle(self) -> None:
        {PLAYING: self.pause, PAUSED: self.resume, STOPPED: self.play}[self._state]()

    def stop(self, return_to_start: bool = True) -> None:
        """Stop; the playhead goes back to where the last play started (``return_to_start``)."""
        was = self._state
        self._timer.stop()
        self._close_stream()
        self._program = None
        if was != STOPPED:
            if return_to_start:
                self._position = self._return_to
                self._publish(self._return_to, offset=False)
            self._set_state(STOPPED)

    def seek(self, t: float) -> None:
        """Move to ``t``; while playing or paused, the audio continues from there."""
        t = min(max(0.0, float(t)), self._duration)
        if self._state == STOPPED or self._program is None:
            self._position = t
            self._publish(t, offset=False)
            return
        prog = self._program
        end = self._seconds(prog.end)
        loop_start = self._seconds(prog.loop_start)
        if t >= end:  # past the end of a range: play to the end of the clip
            end, loop_start = self._duration, (0.0 if prog.loop else self._duration)
        self._restart_at(t, end, loop_start, prog.loop)
        self._position = t
        self._publish(t, offset=self._state == PLAYING)

    # ------------------------------------------------------------------ scrubbing

    def begin_scrub(self) -> None:
        """Start a scrub gesture: playback pauses; playhead changes made by others play grains."""
        self._scrubbing = True
        self._resume_after_scrub = self._state == PLAYING
        if self._resume_after_scrub:
            self.pause()

    def end_scrub(self) -> None:
        """End the gesture: the grain stream closes; playback resumes from the playhead if it was playing."""
        self._scrubbing = False
        self._close_grain_stream()
        if self._resume_after_scrub:
            self._resume_after_scrub = False
            self.seek(self._playhead_time())
            self.resume()

    def scrub_to(self, t: float) -> None:
        """Play one grain at ``t`` (silently counted when there is no device)."""
        t = min(max(0.0, float(t)), self._duration)
        self.grains += 1
        if self._audio is not None and self._ensure_format():
            if self._grain_source is None:
                self._open_grain_stream()
            if self._grain_source is not None:
                self._grain_source.queue(self._grain_bytes(t))
        self.grain_played.emit(t)

    # ------------------------------------------------------------------ internals: requests

    def _frames(self, t: float) -> int:
        return int(round(t * self._rate))

    def _seconds(self, f: float) -> float:
        return f / self._rate

    def _begin(self, start: float, end: float, loop_start: float, loop: bool) -> None:
        self._timer.stop()
        self._close_stream()
        self._return_to = start
        self._program = Program(self._frames(start), self._frames(end), self._frames(loop_start), loop)
        self._position = start
        if not self._open_stream():
            self._start_wall_clock(0.0, NO_DEVICE_MESSAGE)
        self._publish(start, offset=True)
        self._timer.start()
        self._set_state(PLAYING)

    def _restart_at(self, t: float, end: float, loop_start: float, loop: bool) -> None:
        prog = Program(self._frames(t), self._frames(end), self._frames(loop_start), loop)
        self._program = prog
        if self._clock == AUDIO_CLOCK and self._timeline is not None:
            self._timeline.switch(prog)
        else:
            self._wall_base = 0.0
            self._wall_timer.restart()

    # ------------------------------------------------------------------ internals: device

    def _now(self) -> float:
        return self._elapsed.nsecsElapsed() * 1e-9

    def _device_or_none(self):
        if self._device is not None:
            return None if self._device.isNull() else self._device
        return default_device()

    def _ensure_format(self) -> bool:
        if self._fmt is not None:
            return True
        if self._audio is None:
            return False
        dev = self._device_or_none()
        if dev is None:
            return False
        preferred = _from_qt_format(dev.preferredFormat())
        fmt = choose_format(self._audio.sample_rate, self._audio.channels,
                            lambda f: bool(dev.isFormatSupported(_qt_format(f))), preferred)
        if fmt is None:
            return False
        self._fmt = fmt
        self._pcm = convert_samples(self._audio, fmt)
        return True

    def _make_sink(self, dev):
        if self._sink_factory is not None:
            return self._sink_factory(dev, _qt_format(self._fmt))
        from PySide6.QtMultimedia import QAudioSink

        return QAudioSink(dev, _qt_format(self._fmt), self)

    def _open_stream(self) -> bool:
        """Start the audio stream of the current program; False when there is no usable device."""
        if self._audio is None or not self._ensure_format():
            return False
        # frames are device frames from here on: rescale the request if the device rate differs
        if self._rate != self._fmt.sample_rate:
            p = self._program
            k = self._fmt.sample_rate / self._rate
            self._rate = self._fmt.sample_rate
            self._program = Program(int(round(p.start * k)), int(round(p.end * k)), int(round(p.loop_start * k)), p.loop)
        dev = self._device_or_none()
        self._timeline = _Timeline(self._pcm)
        self._timeline.switch(self._program, offset=0)
        self._source = _PcmSource(self._timeline, self._fmt.bytes_per_frame, self)
        self._source.open(QIODevice.OpenModeFlag.ReadOnly)
        sink = self._make_sink(dev)
        try:
            sink.setBufferSize(int(self._buffer_seconds * self._fmt.sample_rate) * self._fmt.bytes_per_frame)
        except Exception:  # noqa: BLE001 - a sink that cannot resize keeps its default
            pass
        self._sink = sink
        sink.start(self._source)
        if self._sink_failed():
            self._close_stream()
            return False
        self._smoother.reset()
        self._raw0 = None
        self._started = False
        self._start_wall = self._now()
        self._set_clock(AUDIO_CLOCK)
        return True

    def _sink_failed(self) -> str | None:
        """Why the stream cannot go on (an open, I/O or fatal error, or a stop we did not ask for), else None.

        An underrun (the source ran dry for a moment, or at the end) is not a failure: the stream
        continues when data arrives.
        """
        from PySide6.QtMultimedia import QtAudio

        sink = self._sink
        if sink is None:
            return "no stream"
        err = sink.error()
        if err not in (QtAudio.Error.NoError, QtAudio.Error.UnderrunError):
            return getattr(err, "name", str(err))
        if sink.state() == QtAudio.State.StoppedState:
            timeline = self._timeline
            if timeline is not None and timeline.remaining() == 0:
                return None  # it stopped at the end of the data: the tick finishes the request
            return "the stream stopped"
        return None

    def _close_stream(self) -> None:
        sink, self._sink = self._sink, None
        if sink is not None:
            try:
                sink.stop()
            finally:
                if hasattr(sink, "deleteLater"):
                    sink.deleteLater()
        if self._source is not None:
            self._source.close()
            self._source.deleteLater()
            self._source = None
        self._timeline = None

    def _start_wall_clock(self, played_frames: float, message: str) -> None:
        self._close_stream()
        self._wall_base = played_frames
        self._wall_timer.start()
        self._set_clock(WALL_CLOCK)
        self.status_message.emit(message)

    def _wall_frames(self) -> float:
        return self._wall_base + self._wall_timer.nsecsElapsed() * 1e-9 * self._rate

    # ------------------------------------------------------------------ internals: the tick

    def _tick(self) -> None:
        if self._state != PLAYING or self._program is None:
            return
        prog = self._program
        if self._clock == AUDIO_CLOCK:
            why = self._sink_failed()
            timeline = self._timeline
            if why is not None or timeline is None:
                self._start_wall_clock(self._played_in_program(), LOST_MESSAGE.format(why=why or "no stream"))
                return self._tick()
            now = self._now()
            raw = self._sink.processedUSecs() * 1e-6 - self.output_latency
            if self._raw0 is None:
                self._raw0 = raw
            if not self._started:
                if raw != self._raw0:
                    self._started = True
                    self._last_raw, self._last_advance = raw, now
                elif now - self._start_wall > self._stall_timeout:
                    self._start_wall_clock(0.0, STALLED_MESSAGE)
                    return self._tick()
                else:
                    return  # the stream has not started: the playhead waits for the sound
            if raw != self._last_raw:
                self._last_raw, self._last_advance = raw, now
            elif now - self._last_advance > END_GRACE and timeline.remaining() == 0:
                raw = (timeline.offset + (prog.end - prog.start)) / self._rate  # all data played: the end
            elif now - self._last_advance > self._stall_timeout:
                self._start_wall_clock(self._played_in_program(), LOST_MESSAGE.format(why="it stopped playing"))
                return self._tick()
            stream_s = self._smoother.update(max(0.0, raw), now)
            d = stream_s * self._rate - timeline.offset  # frames into the current request
            frame, done = prog.clip_frame(d)
        else:
            frame, done = prog.clip_frame(self._wall_frames())
        t = self._seconds(frame)
        self._position = t
        self._publish(t, offset=True)
        self.position_changed.emit(t)
        if done:
            self._timer.stop()
            self._close_stream()
            self._program = None
            self._set_state(STOPPED)
            self.finished.emit()

    def _played_in_program(self) -> float:
        """Frames of the current request played so far (from the last known position)."""
        prog = self._program
        if prog is None:
            return 0.0
        pos = self._position * self._rate
        if pos >= prog.start:
            return pos - prog.start
        return (prog.end - prog.start) + (pos - prog.loop_start)

    # ------------------------------------------------------------------ internals: playhead

    def _playhead_time(self) -> float:
        if self._playhead is None:
            return self._position
        return float(self._playhead.time)

    def _publish(self, t: float, offset: bool) -> None:
        if self._playhead is None:
            return
        shown = t + (self._av_offset if offset else 0.0)
        self._publishing = True
        try:
            self._playhead.set_time(shown)
        finally:
            self._publishing = False

    def _on_playhead_changed(self, t: float) -> None:
        if self._publishing:
            return
        if self._scrubbing:
            self.scrub_to(t)
        elif self._state != STOPPED:
            self.seek(t)
        else:
            self._position = min(max(0.0, float(t)), self._duration)

    def _set_state(self, state: str) -> None:
        if state != self._state:
            self._state = state
            self.state_changed.emit(state)

    def _set_clock(self, clock: str) -> None:
        if clock != self._clock:
            self._clock = clock
            self.clock_changed.emit(clock)

    # ------------------------------------------------------------------ internals: grains

    def _grain_bytes(self, t: float) -> bytes:
        rate = self._fmt.sample_rate
        n = int(round(GRAIN_SECONDS * rate))
        a = int(round(t * rate))
        a = min(max(0, a - n // 2), max(0, self._pcm.shape[0] - n))
        seg = self._pcm[a:a + n]
        fade = int(round(GRAIN_FADE * rate))
        env = np.ones(seg.shape[0])
        if fade > 0 and seg.shape[0] > 2 * fade:
            ramp = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, fade))
            env[:fade] = ramp
            env[-fade:] = ramp[::-1]
        if self._fmt.sample_format == "uint8":
            out = ((seg.astype(np.float64) - 128.0) * env[:, None] + 128.0).round().astype(np.uint8)
        else:
            out = (seg.astype(np.float64) * env[:, None]).astype(seg.dtype)
        return out.tobytes()

    def _open_grain_stream(self) -> None:
        dev = self._device_or_none()
        if dev is None or self._fmt is None:
            return
        silence = convert_samples(Audio(np.zeros((1, 1), np.float32), self._fmt.sample_rate), self._fmt).tobytes()
        src = _GrainSource(self._fmt.bytes_per_frame, silence, self)
        src.open(QIODevice.OpenModeFlag.ReadOnly)
        sink = self._make_sink(dev)
        try:
            sink.setBufferSize(int(0.05 * self._fmt.sample_rate) * self._fmt.bytes_per_frame)
        except Exception:  # noqa: BLE001
            pass
        sink.start(src)
        self._grain_sink, self._grain_source = sink, src

    def _close_grain_stream(self) -> None:
        if self._grain_sink is not None:
            self._grain_sink.stop()
            if hasattr(self._grain_sink, "deleteLater"):
                self._grain_sink.deleteLater()
            self._grain_sink = None
        if self._grain_source is not None:
            self._grain_source.close()
            self._grain_source.deleteLater()
            self._grain_source = None


def create_player(playhead: Any, document: Any = None) -> Player:
    """The editor's player, following `playhead` (the composition root passes the audio on with
    set_audio and connects status_message to the status bar)."""
    return Player(playhead)
