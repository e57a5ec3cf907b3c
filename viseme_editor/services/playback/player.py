"""The player: play, pause, seek, loop and scrub, with the audio device's clock driving the playhead.

The player coordinates; the parts live beside it: the time source and the device clock follower
in clock.py, the format and the output stream in device.py, scrub grains in grains.py, the play
request in program.py.

The tick: while playing, a GUI timer (``tick_ms``, 16 ms) calls :meth:`Player.tick`, which reads
the position (the device's clock through :class:`DeviceClock`, or the wall clock), sets the
playhead and emits ``position_changed``. All time comes from the injected ``time_source``, so a
test with a :class:`FakeTime` advances it and calls ``tick()``.

With a device, the position is what the device reports as played minus ``output_latency``,
mapped through the play request (start, end, loop) in device frames.

The fallback. Without a device (``QMediaDevices.defaultAudioOutput()`` is null on these machines),
when the stream does not start within ``stall_timeout`` seconds (3 s; the null sink stalls 0.7-2 s),
when the device fails during playback (see :meth:`AudioStream.failure`), or when the device time
stands still for ``stall_timeout`` mid-play, the player continues from the current position on the
wall clock (a :class:`Stopwatch` on the time source) and emits ``status_message`` saying that no
audio output was found (and why). ``clock`` says which clock runs ("audio" / "wall");
``clock_changed`` announces a switch.

The A/V offset (``av_offset_ms``) is added to the time given to the playhead during playback: a
positive offset shows the picture that many ms ahead of the sound (for a display that lags).
``position`` is the audio time, without the offset.

Scrubbing: with ``begin_scrub()`` every playhead change that the player did not make itself plays a
grain (grains.py) until ``end_scrub()``.
"""

from __future__ import annotations

import math
from typing import Any, Callable

from PySide6.QtCore import QObject, Qt, QTimer, Signal

from viseme_editor.core.audio import Audio
from viseme_editor.services.playback.clock import NEVER_STARTED, DeviceClock, MonotonicTime, TimeSource, WallClock
from viseme_editor.services.playback.device import AudioOutput, AudioStream, DeviceFormat
from viseme_editor.services.playback.grains import GrainStream
from viseme_editor.services.playback.program import Program

__all__ = [
    "Player", "create_player", "STOPPED", "PLAYING", "PAUSED", "AUDIO_CLOCK", "WALL_CLOCK",
    "NO_DEVICE_MESSAGE", "STALLED_MESSAGE", "LOST_MESSAGE",
]

STOPPED, PLAYING, PAUSED = "stopped", "playing", "paused"
AUDIO_CLOCK, WALL_CLOCK = "audio", "wall"
NO_DEVICE_MESSAGE = "No audio output was found: playing silently (wall clock)."
STALLED_MESSAGE = "The audio output did not start: no audio output was found, playing silently (wall clock)."
LOST_MESSAGE = "The audio output was lost ({why}): no audio output was found, playing silently (wall clock)."


class Player(QObject):
    """Play, pause, stop, seek, play a range (looping or not) and scrub; drives a playhead.

    Signals: ``state_changed(str)`` (STOPPED / PLAYING / PAUSED), ``position_changed(float)`` (audio
    time, each tick while playing), ``clock_changed(str)`` ("audio" / "wall"), ``status_message(str)``
    (for the status bar), ``finished()`` (a non-looping request reached its end), ``grain_played(float)``.

    ``device``: a QAudioDevice to use; None = the default output at play time; pass a null
    ``QAudioDevice()`` to force the wall clock. ``sink_factory(device, qt_format)`` builds the sink
    (default ``QAudioSink``; tests pass fakes). ``playhead`` may be None (then only signals).
    ``time_source``: where every time reading comes from (default :class:`MonotonicTime`; tests
    pass a :class:`FakeTime`).
    """

    state_changed = Signal(str)
    position_changed = Signal(float)
    clock_changed = Signal(str)
    status_message = Signal(str)
    finished = Signal()
    grain_played = Signal(float)

    def __init__(self, playhead: Any = None, parent: QObject | None = None, *, device: Any = None,
                 sink_factory: Callable[[Any, Any], Any] | None = None, tick_ms: int = 16,
                 stall_timeout: float = 3.0, buffer_seconds: float = 0.15,
                 time_source: TimeSource | None = None) -> None:
        super().__init__(parent)
        self._playhead = None
        self._output = AudioOutput(device, sink_factory, self)
        self._buffer_seconds = float(buffer_seconds)
        self._time: TimeSource = time_source if time_source is not None else MonotonicTime()
        self._duration = 0.0
        self._rate = 1             # frames per second of the request: the clip's, the device's, or 1000 for silence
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
        self._program: Program | None = None
        self._stream: AudioStream | None = None
        self._device_clock = DeviceClock(stall_timeout)
        self._wall = WallClock(self._time)
        self._grains: GrainStream | None = None
        self.grains = 0
        self._speed = 1.0
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(int(tick_ms))
        self._timer.timeout.connect(self.tick)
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
        self._output.set_audio(audio)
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
        return self._output.format

    @property
    def position(self) -> float:
        """The audio time (s) of the last tick (or of the last seek / stop)."""
        return self._position

    def device_position(self) -> float | None:
        """The clip time the device reports as played right now, unsmoothed (None on the wall clock).

        For tests and benchmarks: ``position`` is this time smoothed between the device's steps.
        """
        stream, prog = self._stream, self._program
        if self._clock != AUDIO_CLOCK or stream is None or prog is None:
            return None
        raw = stream.played_seconds() - self.output_latency
        frame, _ = prog.clip_frame(max(0.0, raw) * self._real_rate() - stream.offset)
        return frame / self._rate

    @property
    def _sink(self):
        """The playing stream's sink, or None (for the real-device tests)."""
        return self._stream.sink if self._stream is not None else None

    @property
    def _grain_sink(self):
        """The grain stream's sink, or None (for the real-device tests)."""
        return self._grains.sink if self._grains is not None else None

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
    def speed(self) -> float:
        return self._speed

    def set_speed(self, speed: float) -> None:
        """Play at `speed` times normal (0.5: half speed, the sound an octave lower, as a tape);
        a running request goes on from where it is at the new speed."""
        speed = float(speed)
        if not (math.isfinite(speed) and 0.1 <= speed <= 4.0):
            raise ValueError(f"speed must be between 0.1 and 4, got {speed!r}")
        if speed == self._speed:
            return
        prog, state = self._program, self._state
        if prog is None or state == STOPPED:
            self._speed = speed
            self._output.set_speed(speed)
            return
        self.tick()
        t, end = self._position, self._seconds(prog.end)
        loop_start, loop, back_to = self._seconds(prog.loop_start), prog.loop, self._return_to
        self._timer.stop()
        self._close_stream()
        self._speed = speed
        self._output.set_speed(speed)
        self._begin(t, end, loop_start, loop)
        self._return_to = back_to
        if state == PAUSED:
            self.pause()

    @property
    def output_latency_ms(self) -> float:
        return self.output_latency * 1000.0

    def set_output_latency_ms(self, ms: float) -> None:
        """Subtracted from the device's reported time (for outputs whose report leads what is heard)."""
        self.output_latency = _finite_ms(ms) / 1000.0

    @property
    def av_offset_ms(self) -> float:
        return self._av_offset * 1000.0

    def set_av_offset_ms(self, ms: float) -> None:
        self._av_offset = _finite_ms(ms) / 1000.0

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
        self.tick()
        if self._state != PLAYING:
            return
        if self._clock == AUDIO_CLOCK and self._stream is not None:
            self._stream.suspend()
        else:
            self._wall.hold()
        self._timer.stop()
        self._set_state(PAUSED)

    def resume(self) -> None:
        if self._state != PAUSED:
            return
        if self._clock == AUDIO_CLOCK and self._stream is not None:
            self._stream.resume()
            self._device_clock.hold(self._time.now())
        else:
            self._wall.resume()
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
        t = self._clamp(t)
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
        t = self._clamp(t)
        self.grains += 1
        if self._output.ready():
            if self._grains is None:
                self._open_grain_stream()
            if self._grains is not None:
                self._grains.play(t)
        self.grain_played.emit(t)

    # ------------------------------------------------------------------ the tick

    def tick(self) -> None:
        """Read the clock and publish the position (the timer calls this every ``tick_ms`` while playing)."""
        if self._state != PLAYING or self._program is None:
            return
        prog = self._program
        if self._clock == AUDIO_CLOCK:
            d = self._device_frames(prog)
            if d is None:
                return  # the stream has not started, or the clock just fell back (and ticked)
        else:
            d = self._wall_frames()
        frame, done = prog.clip_frame(d)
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

    def _device_frames(self, prog: Program) -> float | None:
        """Frames into the current request by the device's clock; None while it has not started, or
        after falling back to the wall clock (which has ticked then)."""
        stream = self._stream
        why = None if stream is None else stream.failure()
        if stream is None or why is not None:
            return self._fall_back(self._played_in_program(), LOST_MESSAGE.format(why=why or "no stream"))
        raw = stream.played_seconds() - self.output_latency
        reading = self._device_clock.read(raw, self._time.now(), stream.end_seconds(prog, self._real_rate()))
        if reading.stall == NEVER_STARTED:
            return self._fall_back(0.0, STALLED_MESSAGE)
        if reading.stall is not None:
            return self._fall_back(self._played_in_program(), LOST_MESSAGE.format(why="it stopped playing"))
        if reading.seconds is None:
            return None
        return reading.seconds * self._real_rate() - stream.offset

    def _fall_back(self, played_frames: float, message: str) -> None:
        self._start_wall_clock(played_frames, message)
        self.tick()

    def _played_in_program(self) -> float:
        """Frames of the current request played so far (from the last known position)."""
        prog = self._program
        if prog is None:
            return 0.0
        pos = self._position * self._rate
        if pos >= prog.start:
            return pos - prog.start
        return (prog.end - prog.start) + (pos - prog.loop_start)

    # ------------------------------------------------------------------ internals: requests

    def _clamp(self, t: float) -> float:
        return min(max(0.0, float(t)), self._duration)

    def _frames(self, t: float) -> int:
        return int(round(t * self._rate))

    def _seconds(self, f: float) -> float:
        return f / self._rate

    def _request(self, start: float, end: float, loop_start: float, loop: bool) -> Program:
        return Program(self._frames(start), self._frames(end), self._frames(loop_start), loop)

    def _begin(self, start: float, end: float, loop_start: float, loop: bool) -> None:
        self._timer.stop()
        self._close_stream()
        self._return_to = start
        self._program = self._request(start, end, loop_start, loop)
        self._position = start
        if not self._open_stream():
            self._start_wall_clock(0.0, NO_DEVICE_MESSAGE)
        self._publish(start, offset=True)
        self._timer.start()
        self._set_state(PLAYING)

    def _restart_at(self, t: float, end: float, loop_start: float, loop: bool) -> None:
        self._program = self._request(t, end, loop_start, loop)
        if self._clock == AUDIO_CLOCK and self._stream is not None:
            self._stream.switch(self._program)
        else:
            self._wall.move_to(0.0)

    # ------------------------------------------------------------------ internals: device

    def _open_stream(self) -> bool:
        """Start the audio stream of the current program; False when there is no usable device."""
        if not self._output.ready():
            return False
        # frames are device frames from here on: rescale the request if the device rate differs
        rate = self._output.format.sample_rate / self._speed  # frames per second of the clip
        if self._rate != rate:
            self._program = self._program.scaled(rate / self._rate)
            self._rate = rate
        stream = self._output.open_stream(self._program, self._buffer_seconds)
        if stream is None:
            return False
        self._stream = stream
        self._device_clock.start(self._time.now())
        self._set_clock(AUDIO_CLOCK)
        return True

    def _close_stream(self) -> None:
        stream, self._stream = self._stream, None
        if stream is not None:
            stream.close()

    def _start_wall_clock(self, played_frames: float, message: str) -> None:
        self._close_stream()
        self._wall.start(played_frames / self._real_rate())
        self._set_clock(WALL_CLOCK)
        self.status_message.emit(message)

    def _wall_frames(self) -> float:
        return self._wall.seconds() * self._real_rate()

    def _real_rate(self) -> float:
        """Frames of the request per second of real time (the clip's rate times the speed)."""
        return self._rate * self._speed

    def _open_grain_stream(self) -> None:
        new_sink = self._output.sink_maker()
        if new_sink is not None:
            self._grains = GrainStream(self._output.pcm, self._output.format, new_sink, self)

    def _close_grain_stream(self) -> None:
        grains, self._grains = self._grains, None
        if grains is not None:
            grains.close()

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
            self._position = self._clamp(t)

    def _set_state(self, state: str) -> None:
        if state != self._state:
            self._state = state
            self.state_changed.emit(state)

    def _set_clock(self, clock: str) -> None:
        if clock != self._clock:
            self._clock = clock
            self.clock_changed.emit(clock)


def _finite_ms(ms: float) -> float:
    if not math.isfinite(float(ms)):
        raise ValueError(f"ms must be a finite number, got {ms!r}")
    return float(ms)


def create_player(playhead: Any, document: Any = None) -> Player:
    """The editor's player, following `playhead` (the composition root passes the audio on with
    set_audio and connects status_message to the status bar)."""
    return Player(playhead)
