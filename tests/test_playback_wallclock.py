"""The player without a sound device, on a fake clock: the wall-clock fallback, transport, loop, seek,
scrub, A/V offset, losing the device mid-play (a fake sink on the same fake clock), and the pure
parts (format choice, conversion, requests, smoother, device clock).

Time moves only when a test advances the FakeTime; `run` then ticks the player as its timer would,
so positions are exact (up to float rounding), whatever the machine's load."""

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from PySide6.QtCore import QObject, Signal
from PySide6.QtMultimedia import QAudioDevice, QAudioFormat, QtAudio

from viseme_editor.core.audio import Audio
from viseme_editor.services.playback import (
    AUDIO_CLOCK, MAX_LEAD, NO_DEVICE_MESSAGE, PAUSED, PLAYING, STOPPED, WALL_CLOCK, ClockSmoother, DeviceClock,
    DeviceFormat, FakeTime, MonotonicTime, Player, Program, WallClock, choose_format, convert_samples,
)
from viseme_editor.services.playback.clock import NEVER_STARTED, STOPPED_ADVANCING, DeviceReading

try:
    from viseme_editor.model.playhead import Playhead
except ImportError:  # the editor's model is not there yet: a stand-in with the same interface
    class Playhead(QObject):
        time_changed = Signal(float)

        def __init__(self):
            super().__init__()
            self.time = 0.0

        def set_time(self, t):
            t = max(0.0, float(t))
            if t != self.time:
                self.time = t
                self.time_changed.emit(t)


RATE = 22050
TICK = 1 / 64  # s: a binary fraction, so sums of ticks are exact
EXACT = 1e-9


def tone(seconds=2.0, rate=RATE, channels=1):
    t = np.arange(int(seconds * rate)) / rate
    x = (0.2 * np.sin(2 * np.pi * 220 * t)).astype(np.float32)
    return Audio(np.repeat(x[:, None], channels, axis=1), rate)


def run(player, clock, seconds):
    """Advance the fake clock by `seconds` (a whole number of ticks), ticking the player after each tick."""
    n = round(seconds / TICK)
    assert n * TICK == pytest.approx(seconds, abs=1e-12), "run whole ticks"
    for _ in range(n):
        clock.advance(TICK)
        player.tick()


@dataclass
class Rig:
    player: Player
    playhead: Playhead
    clock: FakeTime
    times: list = field(default_factory=list)

    def run(self, seconds):
        run(self.player, self.clock, seconds)


@pytest.fixture
def rig(qtbot):
    clock = FakeTime()
    playhead = Playhead()
    # a null device: no sound, as on these machines
    player = Player(playhead, device=QAudioDevice(), time_source=clock)
    player.set_audio(tone(2.0))
    r = Rig(player, playhead, clock)
    playhead.time_changed.connect(r.times.append)
    yield r
    player.stop()


# ----------------------------------------------------------------------------- the wall clock


def test_playback_without_device_falls_back_to_the_wall_clock(qtbot, rig):
    with qtbot.waitSignal(rig.player.status_message, timeout=1000) as msg:
        rig.player.play()
    assert msg.args == [NO_DEVICE_MESSAGE] and "no audio output was found" in NO_DEVICE_MESSAGE.lower()
    assert rig.player.clock == WALL_CLOCK and rig.player.state == PLAYING
    rig.run(20 * TICK)
    assert rig.playhead.time == pytest.approx(20 * TICK, abs=EXACT)
    assert len(rig.times) == 20 and all(b > a for a, b in zip(rig.times, rig.times[1:]))  # one per tick, forward


def test_playback_wall_clock_reads_the_time_not_the_ticks(qtbot, rig):
    rig.player.play()
    rig.clock.advance(0.5)                 # no tick for half a second (a busy GUI thread)
    rig.player.tick()
    assert rig.playhead.time == pytest.approx(0.5, abs=EXACT)
    rig.player.tick()
    rig.player.tick()                      # ticks without time do not move it
    assert rig.playhead.time == pytest.approx(0.5, abs=EXACT) and rig.player.position == rig.playhead.time


def test_playback_timer_ticks_the_player(qtbot, rig):
    rig.player.play()
    rig.clock.advance(0.25)
    # the player's own timer (16 ms) reads the advanced clock
    qtbot.waitUntil(lambda: rig.playhead.time == pytest.approx(0.25, abs=EXACT), timeout=2000)
    assert rig.player.position == pytest.approx(0.25, abs=EXACT)


def test_playback_pause_freezes_and_resume_continues(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.play()
    rig.run(0.25)
    player.pause()
    assert player.state == PAUSED
    assert playhead.time == pytest.approx(0.25, abs=EXACT) and player.position == playhead.time
    rig.run(0.5)                           # paused: time passes, the playhead stands still
    rig.clock.advance(1.0)
    assert playhead.time == pytest.approx(0.25, abs=EXACT) and player.position == playhead.time
    player.pause()                         # no-op when paused
    assert player.state == PAUSED
    player.resume()
    rig.run(0.125)
    assert playhead.time == pytest.approx(0.375, abs=EXACT) and player.state == PLAYING
    player.resume()                        # no-op when playing
    rig.run(TICK)
    assert playhead.time == pytest.approx(0.375 + TICK, abs=EXACT)


def test_playback_toggle_plays_pauses_and_resumes(qtbot, rig):
    player = rig.player
    player.toggle()
    assert player.state == PLAYING
    rig.run(0.125)
    player.toggle()
    assert player.state == PAUSED and player.position == pytest.approx(0.125, abs=EXACT)
    rig.clock.advance(0.5)
    player.toggle()
    rig.run(0.125)
    assert player.state == PLAYING and player.position == pytest.approx(0.25, abs=EXACT)


def test_playback_stop_returns_to_the_start_and_plays_from_the_playhead(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    playhead.set_time(0.8)
    player.play()
    rig.run(0.25)
    assert playhead.time == pytest.approx(1.05, abs=EXACT)
    player.stop()
    assert player.state == STOPPED and playhead.time == pytest.approx(0.8)
    rig.run(0.25)
    assert playhead.time == pytest.approx(0.8)  # stopped: nothing moves
    player.play()
    assert playhead.time == pytest.approx(0.8)
    rig.run(TICK)
    assert playhead.time == pytest.approx(0.8 + TICK, abs=EXACT)
    player.stop(return_to_start=False)
    assert playhead.time == pytest.approx(0.8 + TICK, abs=EXACT)


def test_playback_seek_while_playing(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.play()
    rig.run(0.125)
    player.seek(1.5)
    assert playhead.time == 1.5 and player.position == 1.5     # at once
    rig.run(0.125)
    assert playhead.time == pytest.approx(1.625, abs=EXACT)
    # a click on the playhead by another view seeks too (the player did not set that time itself)
    playhead.set_time(0.4)
    assert player.position == 0.4
    rig.run(0.125)
    assert playhead.time == pytest.approx(0.525, abs=EXACT) and player.state == PLAYING
    player.seek(-1.0)                                              # clamped to the clip
    assert playhead.time == 0.0


def test_playback_seek_while_paused_continues_from_there(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.play()
    rig.run(0.25)
    player.pause()
    player.seek(1.0)
    assert playhead.time == 1.0 and player.state == PAUSED
    rig.run(0.25)
    assert playhead.time == 1.0
    player.resume()
    rig.run(0.125)
    assert playhead.time == pytest.approx(1.125, abs=EXACT)


def test_playback_seek_while_stopped_moves_the_playhead_only(qtbot, rig):
    rig.player.seek(0.7)
    assert rig.playhead.time == 0.7 and rig.player.position == 0.7 and rig.player.state == STOPPED
    rig.player.play()                                              # from there
    rig.run(TICK)
    assert rig.playhead.time == pytest.approx(0.7 + TICK, abs=EXACT)


def test_playback_range_ends_at_its_end(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.play_range(0.5, 0.8, loop=False)
    assert playhead.time == 0.5
    rig.run(19 * TICK)                                             # 0.296875 s of the 0.3 s range
    assert player.state == PLAYING and playhead.time == pytest.approx(0.5 + 19 * TICK, abs=EXACT)
    with qtbot.waitSignal(player.finished, timeout=1000):
        rig.run(TICK)                                              # past the end: the tick stops at it
    assert player.state == STOPPED and playhead.time == pytest.approx(0.8, abs=1e-12)
    rig.run(0.25)
    assert playhead.time == pytest.approx(0.8, abs=1e-12)


def test_playback_range_bounds(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.play_range(0.8, 0.5, loop=False)                        # given backwards: the same range
    rig.run(0.25)
    assert playhead.time == pytest.approx(0.75, abs=EXACT)
    rig.run(0.0625)
    assert player.state == STOPPED and playhead.time == pytest.approx(0.8, abs=1e-12)
    with pytest.raises(ValueError, match="span"):
        player.play_range(0.5, 0.5)
    with pytest.raises(ValueError, match="span"):
        player.play_range(2.5, 3.0)                                # after the clip
    player.play_range(1.75, 9.0, loop=False)                       # clamped to the clip's end
    with qtbot.waitSignal(player.finished, timeout=1000):
        rig.run(0.25 + TICK)
    assert playhead.time == pytest.approx(2.0, abs=1e-12)


def test_playback_seek_past_a_range_plays_to_the_end_of_the_clip(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.play_range(0.5, 0.8, loop=False)
    rig.run(TICK)
    player.seek(1.0)
    rig.run(0.5)
    assert playhead.time == pytest.approx(1.5, abs=EXACT) and player.state == PLAYING
    with qtbot.waitSignal(player.finished, timeout=1000):
        rig.run(0.5 + TICK)
    assert playhead.time == pytest.approx(2.0, abs=1e-12)


def test_playback_range_loops(qtbot, rig):
    player, playhead, times = rig.player, rig.playhead, rig.times
    player.play_range(0.5, 0.8, loop=True)
    rig.run(1.0)                                                   # 1 s over a 0.3 s loop: three wraps
    seen = [t for t in times if t >= 0.5 - 1e-9]
    assert min(seen) >= 0.5 - 1e-9 and max(seen) <= 0.8 + 1e-9
    assert sum(1 for a, b in zip(seen, seen[1:]) if b < a) == 3
    assert player.state == PLAYING and playhead.time == pytest.approx(0.6, abs=EXACT)  # 0.5 + (1.0 mod 0.3)
    player.set_loop(False)                                         # the running loop plays out to its end
    rig.run(0.1875)
    assert player.state == PLAYING and playhead.time == pytest.approx(0.7875, abs=EXACT)
    with qtbot.waitSignal(player.finished, timeout=1000):
        rig.run(TICK)
    assert player.state == STOPPED and playhead.time == pytest.approx(0.8, abs=1e-12)


def test_playback_loop_setting_loops_the_whole_clip(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.set_loop(True)
    playhead.set_time(1.5)
    player.play()
    rig.run(0.75)                                                  # past the end: from the clip's start
    assert player.state == PLAYING and playhead.time == pytest.approx(0.25, abs=EXACT)


def test_playback_plays_to_the_end_of_the_clip(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    playhead.set_time(1.8)
    player.play()
    rig.run(0.1875)
    assert player.state == PLAYING and playhead.time == pytest.approx(1.9875, abs=EXACT)
    with qtbot.waitSignal(player.finished, timeout=1000):
        rig.run(TICK)
    assert playhead.time == pytest.approx(2.0, abs=1e-12)
    assert player.state == STOPPED
    player.play()                                                  # at the end: play starts over
    assert playhead.time == 0.0 and player.state == PLAYING


def test_playback_av_offset_shifts_the_playhead(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    player.set_av_offset_ms(100)
    assert player.av_offset_ms == pytest.approx(100)
    player.play()
    assert playhead.time == pytest.approx(0.1, abs=EXACT) and player.position == 0.0
    rig.run(0.25)
    assert player.position == pytest.approx(0.25, abs=EXACT)
    assert playhead.time == pytest.approx(0.35, abs=EXACT)         # the picture 100 ms ahead of the sound
    player.pause()
    assert playhead.time == pytest.approx(player.position + 0.1, abs=1e-9)
    player.resume()
    rig.run(0.125)
    assert player.position == pytest.approx(0.375, abs=EXACT) and playhead.time == pytest.approx(0.475, abs=EXACT)
    player.stop()
    assert playhead.time == 0.0                                    # back to the start, without the offset
    with pytest.raises(ValueError, match="ms"):
        player.set_av_offset_ms(float("nan"))
    with pytest.raises(ValueError, match="ms"):
        player.set_output_latency_ms(float("inf"))


def test_playback_scrub_plays_grains_at_the_cursor(qtbot, rig):
    player, playhead = rig.player, rig.playhead
    grains = []
    player.grain_played.connect(grains.append)
    player.begin_scrub()
    for t in (0.2, 0.3, 0.5):
        playhead.set_time(t)       # a drag of the playhead by the waveform view
    player.end_scrub()
    assert grains == [0.2, 0.3, 0.5] and player.state == STOPPED and player.grains == 3
    # scrubbing during playback pauses it and resumes from the new time
    player.play()
    rig.run(0.125)
    player.begin_scrub()
    assert player.state == PAUSED
    playhead.set_time(1.2)
    rig.run(0.25)                  # the drag takes its time: paused meanwhile
    assert playhead.time == 1.2
    player.end_scrub()
    assert player.state == PLAYING
    rig.run(0.125)
    assert playhead.time == pytest.approx(1.325, abs=EXACT)


def test_playback_silence_without_audio(qtbot):
    clock = FakeTime()
    playhead = Playhead()
    player = Player(playhead, device=QAudioDevice(), time_source=clock)
    player.set_audio(None, duration=0.3)
    player.play()
    run(player, clock, 0.25)
    assert playhead.time == pytest.approx(0.25, abs=EXACT) and player.clock == WALL_CLOCK
    with qtbot.waitSignal(player.finished, timeout=1000):
        run(player, clock, 0.0625)
    assert playhead.time == pytest.approx(0.3, abs=1e-12)


def test_playback_real_time_source_is_monotonic():
    source = MonotonicTime()
    a = source.now()
    time.sleep(0.01)
    b = source.now()
    assert b > a


def test_playback_fake_time_only_goes_forward():
    clock = FakeTime(5.0)
    clock.advance(0.25)
    assert clock.now() == 5.25
    with pytest.raises(ValueError, match="back"):
        clock.advance(-0.1)


def test_playback_wall_clock_runs_holds_and_moves():
    clock = FakeTime()
    wall = WallClock(clock)
    assert wall.seconds() == 0.0
    clock.advance(1.0)
    assert wall.seconds() == 0.0                        # not started
    wall.start(0.5)
    clock.advance(0.25)
    assert wall.seconds() == 0.75
    wall.hold()
    clock.advance(1.0)
    assert wall.seconds() == 0.75                       # held
    wall.move_to(0.125)                                 # a seek while held stays held
    clock.advance(1.0)
    assert wall.seconds() == 0.125
    wall.resume()
    clock.advance(0.25)
    assert wall.seconds() == 0.375
    wall.move_to(1.0)                                   # a seek while running runs on
    clock.advance(0.5)
    assert wall.seconds() == 1.5


# ----------------------------------------------------------------------------- losing the device


class FakeDevice:
    def isNull(self):
        return False

    def preferredFormat(self):
        f = QAudioFormat()
        f.setSampleRate(48000)
        f.setChannelCount(2)
        f.setSampleFormat(QAudioFormat.SampleFormat.Int16)
        return f

    def isFormatSupported(self, fmt):
        return fmt.sampleRate() == 48000 and fmt.channelCount() == 2 and fmt.sampleFormat() == QAudioFormat.SampleFormat.Int16


class FakeSink:
    """Plays on the fake clock from start(), reading the source a buffer ahead as a device does (it cannot
    play more than it has read), until lose() (a fatal error) or freeze() (its time stands still)."""

    BUFFER = 0.1  # s

    def __init__(self, fmt, clock):
        self.clock = clock
        self.fmt = fmt
        self.lost = False
        self.t0 = None
        self.source = None
        self.read_frames = 0
        self.frozen_at = None

    def setBufferSize(self, n):
        pass

    def start(self, source):
        self.source = source
        self.t0 = self.clock.now()

    def stop(self):
        self.t0 = None

    def suspend(self):
        pass

    def resume(self):
        pass

    def lose(self):
        self.lost = True

    def freeze(self):
        self.frozen_at = self.processedUSecs()

    def processedUSecs(self):
        if self.frozen_at is not None:
            return self.frozen_at
        if self.t0 is None:
            return 0
        rate, bpf = self.fmt.sampleRate(), self.fmt.bytesPerFrame()
        elapsed = self.clock.now() - self.t0
        want = int((elapsed + self.BUFFER) * rate) - self.read_frames
        if want > 0:
            self.read_frames += len(self.source.read(want * bpf)) // bpf
        return int(round(min(elapsed, self.read_frames / rate) * 1e6))

    def error(self):
        return QtAudio.Error.FatalError if self.lost else QtAudio.Error.NoError

    def state(self):
        return QtAudio.State.StoppedState if self.lost or self.t0 is None else QtAudio.State.ActiveState


def fake_rig(stall_timeout=0.5, seconds=3.0):
    clock = FakeTime()
    playhead = Playhead()
    sinks = []
    player = Player(playhead, device=FakeDevice(), stall_timeout=stall_timeout, time_source=clock,
                    sink_factory=lambda dev, fmt: sinks.append(FakeSink(fmt, clock)) or sinks[-1])
    player.set_audio(tone(seconds))
    return player, playhead, sinks, clock


def test_playback_device_lost_falls_back_without_a_crash(qtbot):
    player, playhead, sinks, clock = fake_rig(stall_timeout=3.0)
    times = []
    playhead.time_changed.connect(times.append)
    player.play()
    assert player.clock == AUDIO_CLOCK
    assert player.device_format == DeviceFormat(48000, 2, "int16")
    run(player, clock, TICK)
    assert playhead.time == 0.0                         # the first report is the baseline: waiting for the sound
    run(player, clock, 0.5 - TICK)
    assert playhead.time == pytest.approx(0.5, abs=1e-6)  # the device's time (its reports are in microseconds)
    assert player.device_position() == pytest.approx(0.5, abs=1e-6)
    sinks[0].lose()
    with qtbot.waitSignal(player.status_message, timeout=1000) as msg:
        player.tick()
    assert "lost" in msg.args[0] and "FatalError" in msg.args[0] and "no audio output was found" in msg.args[0]
    at_loss = playhead.time
    assert at_loss == pytest.approx(0.5, abs=1e-6)
    assert player.clock == WALL_CLOCK and player.state == PLAYING and player.device_position() is None
    run(player, clock, 0.25)
    assert playhead.time == pytest.approx(at_loss + 0.25, abs=EXACT)  # the wall clock goes on from there
    assert all(b >= a - 1e-9 for a, b in zip(times, times[1:]))  # no jump back at the switch
    player.stop()


def test_playback_device_that_stops_advancing_falls_back(qtbot):
    player, playhead, sinks, clock = fake_rig(stall_timeout=0.5)
    messages = []
    player.status_message.connect(messages.append)
    player.play()
    run(player, clock, 0.25)
    assert playhead.time == pytest.approx(0.25, abs=1e-6)
    sinks[0].freeze()                                   # no error, but the device time stands still
    run(player, clock, 0.5)                             # for exactly the stall timeout: held, still audio
    assert player.clock == AUDIO_CLOCK and messages == []
    assert 0.25 - 1e-6 <= playhead.time <= 0.25 + MAX_LEAD + 1e-6  # the smoothed clock waits for the device
    run(player, clock, TICK)                            # longer: the device is given up
    assert "stopped playing" in messages[-1] and player.clock == WALL_CLOCK
    t = playhead.time
    run(player, clock, 0.125)
    assert playhead.time == pytest.approx(t + 0.125, abs=EXACT)
    player.stop()


def test_playback_stream_that_never_starts_falls_back(qtbot):
    player, playhead, sinks, clock = fake_rig(stall_timeout=0.5)
    messages = []
    player.status_message.connect(messages.append)
    player.play()
    sinks[0].freeze()                                   # stalled at 0 from the start
    assert player.clock == AUDIO_CLOCK
    run(player, clock, 0.5)
    assert player.clock == AUDIO_CLOCK and playhead.time == 0.0 and messages == []
    run(player, clock, TICK)
    assert player.clock == WALL_CLOCK
    assert "did not start" in messages[-1] and "no audio output was found" in messages[-1]
    run(player, clock, 0.125)                           # the preview still plays, silently, from the start
    assert playhead.time == pytest.approx(0.125, abs=EXACT)
    player.stop()


def test_playback_output_latency_and_the_end_of_the_data(qtbot):
    player, playhead, sinks, clock = fake_rig(stall_timeout=3.0, seconds=1.0)
    player.set_output_latency_ms(100)
    assert player.output_latency_ms == pytest.approx(100)
    player.play()
    run(player, clock, 0.5)
    assert player.device_position() == pytest.approx(0.4, abs=1e-6)  # what is heard trails the device's report
    assert abs(playhead.time - 0.4) < MAX_LEAD          # the smoothed clock is still settling after the start
    run(player, clock, 0.5)                             # the device has played all the data
    assert player.device_position() == pytest.approx(0.9, abs=1e-6)
    assert playhead.time == pytest.approx(0.9, abs=1e-3)  # settled
    run(player, clock, 0.5)                             # its report stands still, END_GRACE long
    assert player.state == PLAYING and playhead.time <= 0.9 + MAX_LEAD + 1e-6
    with qtbot.waitSignal(player.finished, timeout=1000):
        run(player, clock, TICK)                        # then the request has played out
    assert playhead.time == pytest.approx(1.0, abs=1e-12) and player.clock == AUDIO_CLOCK


# ----------------------------------------------------------------------------- pure parts


def test_playback_choose_format_prefers_the_clip_format():
    every = lambda f: True  # noqa: E731
    assert choose_format(22050, 1, every) == DeviceFormat(22050, 1, "float32")
    only = DeviceFormat(48000, 2, "int16")
    assert choose_format(22050, 1, lambda f: f == only, DeviceFormat(48000, 2, "int16")) == only
    assert choose_format(22050, 1, lambda f: False) is None


def test_playback_convert_keeps_timing_exact():
    audio = tone(1.0, rate=22050)
    out = convert_samples(audio, DeviceFormat(48000, 2, "int16"))
    assert out.shape == (48000, 2) and out.dtype == np.int16       # 1 s is still 1 s: 22050 -> 48000 exactly
    assert np.array_equal(out[:, 0], out[:, 1])
    # a click at 0.5 s is still at 0.5 s after resampling (to a device frame)
    click = np.zeros((22050, 1), np.float32)
    click[11025] = 0.9
    k_out = int(np.argmax(convert_samples(Audio(click, 22050), DeviceFormat(48000, 1, "float32"))[:, 0]))
    assert abs(k_out / 48000 - 0.5) <= 1 / 48000
    f = convert_samples(audio, DeviceFormat(22050, 1, "float32"))
    assert f.dtype == np.float32 and np.array_equal(f, audio.samples)
    u = convert_samples(audio, DeviceFormat(22050, 1, "uint8"))
    assert u.dtype == np.uint8 and abs(int(u.mean()) - 128) <= 1
    s = convert_samples(Audio(np.stack([np.full(10, 0.5), np.full(10, -0.5)], 1).astype(np.float32), 8000),
                        DeviceFormat(8000, 1, "int32"))
    assert np.all(s == 0)


def test_playback_program_maps_and_loops():
    p = Program(100, 200, 150, loop=True)
    assert p.clip_frame(0) == (100, False) and p.clip_frame(99.5) == (199.5, False)
    assert p.clip_frame(100) == (150, False) and p.clip_frame(175) == (175, False)
    assert p.clip_frame(150) == (150, False)
    assert p.chunks(90, 70) == [(190, 10), (150, 50), (150, 10)]
    q = Program(100, 200, 200, loop=False)
    assert q.clip_frame(500) == (200, True) and q.chunks(90, 70) == [(190, 10)]


def test_playback_clock_smoother_is_monotone_and_tracks_the_device():
    s = ClockSmoother()
    wall, raw, out = 0.0, 0.0, []
    for i in range(2000):             # device time in 11.6 ms steps, polled every 16 ms
        wall += 0.016
        raw = math.floor(wall / 0.0116) * 0.0116
        out.append(s.update(raw, wall))
    assert all(b >= a for a, b in zip(out, out[1:]))
    assert abs(out[-1] - raw) < 0.012
    # a stalled device holds the clock within MAX_LEAD
    for i in range(50):
        wall += 0.016
        held = s.update(raw, wall)
    assert held <= raw + 0.04 + 1e-12


def test_playback_device_clock_waits_for_the_stream_then_follows_it():
    c = DeviceClock(stall_timeout=1.0, end_grace=0.5)
    c.start(0.0)
    assert c.read(0.2, 0.125) == DeviceReading()        # the first report: the baseline
    assert c.read(0.2, 0.5) == DeviceReading()          # not moving yet: nothing to show
    assert c.read(0.25, 0.625).seconds == 0.25          # it moved: started
    assert c.read(0.25, 1.625).seconds <= 0.25 + MAX_LEAD  # standing still for the timeout: held
    assert c.read(0.25, 1.75) == DeviceReading(stall=STOPPED_ADVANCING)


def test_playback_device_clock_calls_a_stream_that_never_starts():
    c = DeviceClock(stall_timeout=1.0)
    c.start(10.0)
    assert c.read(0.0, 10.0) == DeviceReading() and c.read(0.0, 11.0) == DeviceReading()
    assert c.read(0.0, 11.125) == DeviceReading(stall=NEVER_STARTED)


def test_playback_device_clock_takes_the_end_and_ignores_a_pause():
    c = DeviceClock(stall_timeout=1.0, end_grace=0.5)
    c.start(0.0)
    c.read(0.0, 0.0)
    assert c.read(0.125, 0.125).seconds == 0.125
    c.hold(5.0)                                         # paused until 5 s: not a stall
    assert c.read(0.125, 5.5).stall is None
    assert c.read(0.125, 5.625, end=0.375).seconds == 0.375  # no progress for END_GRACE, all data handed over
