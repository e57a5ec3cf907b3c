"""The player without a sound device: the wall-clock fallback, transport, loop, seek, scrub, A/V offset,
losing the device mid-play (a fake sink), and the pure parts (format choice, conversion, requests, smoother)."""

import math

import numpy as np
import pytest
from PySide6.QtCore import QObject, Signal
from PySide6.QtMultimedia import QAudioDevice, QAudioFormat, QtAudio

from viseme_editor.core.audio import Audio
from viseme_editor.services.playback import (
    AUDIO_CLOCK, NO_DEVICE_MESSAGE, PAUSED, PLAYING, STOPPED, WALL_CLOCK, ClockSmoother, DeviceFormat, Player,
    Program, choose_format, convert_samples,
)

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


def tone(seconds=2.0, rate=RATE, channels=1):
    t = np.arange(int(seconds * rate)) / rate
    x = (0.2 * np.sin(2 * np.pi * 220 * t)).astype(np.float32)
    return Audio(np.repeat(x[:, None], channels, axis=1), rate)


@pytest.fixture
def rig(qtbot):
    playhead = Playhead()
    player = Player(playhead, device=QAudioDevice())  # a null device: no sound, as on these machines
    player.set_audio(tone(2.0))
    times = []
    playhead.time_changed.connect(times.append)
    yield player, playhead, times
    player.stop()


def test_playback_without_device_falls_back_to_the_wall_clock(qtbot, rig):
    player, playhead, times = rig
    with qtbot.waitSignal(player.status_message, timeout=1000) as msg:
        player.play()
    assert msg.args == [NO_DEVICE_MESSAGE] and "no audio output was found" in NO_DEVICE_MESSAGE.lower()
    assert player.clock == WALL_CLOCK and player.state == PLAYING
    qtbot.waitUntil(lambda: playhead.time > 0.3, timeout=3000)
    assert all(b >= a for a, b in zip(times, times[1:]))  # monotonic
    # the wall clock runs at real time: 0.3 s of playhead took about 0.3 s (generous bounds)
    assert len(times) >= 5


def test_playback_wallclock_advances_at_real_time(qtbot, rig):
    player, playhead, _ = rig
    import time

    player.play()
    t0 = time.perf_counter()
    qtbot.wait(500)
    elapsed = time.perf_counter() - t0
    assert playhead.time == pytest.approx(elapsed, abs=0.1)


def test_playback_pause_freezes_and_resume_continues(qtbot, rig):
    player, playhead, _ = rig
    player.play()
    qtbot.wait(200)
    player.pause()
    assert player.state == PAUSED
    frozen = playhead.time
    assert frozen > 0.1
    qtbot.wait(300)
    assert playhead.time == frozen and player.position == pytest.approx(frozen)
    player.resume()
    qtbot.wait(200)
    assert frozen + 0.1 < playhead.time < frozen + 0.5


def test_playback_stop_returns_to_the_start_and_plays_from_the_playhead(qtbot, rig):
    player, playhead, _ = rig
    playhead.set_time(0.8)
    player.play()
    qtbot.waitUntil(lambda: playhead.time > 0.95, timeout=2000)
    player.stop()
    assert player.state == STOPPED and playhead.time == pytest.approx(0.8)
    player.play()
    qtbot.wait(50)
    assert playhead.time >= 0.8


def test_playback_seek_while_playing(qtbot, rig):
    player, playhead, _ = rig
    player.play()
    qtbot.wait(100)
    player.seek(1.5)
    assert playhead.time == pytest.approx(1.5, abs=0.02)
    qtbot.wait(100)
    assert 1.5 < playhead.time < 1.75
    # a click on the playhead by another view seeks too (the player did not set that time itself)
    playhead.set_time(0.4)
    qtbot.wait(50)
    assert 0.4 <= playhead.time < 0.6 and player.state == PLAYING


def test_playback_range_ends_at_its_end(qtbot, rig):
    player, playhead, _ = rig
    with qtbot.waitSignal(player.finished, timeout=3000):
        player.play_range(0.5, 0.8, loop=False)
    assert player.state == STOPPED and playhead.time == pytest.approx(0.8, abs=1e-6)


def test_playback_range_loops(qtbot, rig):
    player, playhead, times = rig
    player.play_range(0.5, 0.8, loop=True)
    qtbot.wait(1000)
    seen = [t for t in times if t >= 0.5 - 1e-9]
    assert min(seen) >= 0.5 - 1e-9 and max(seen) <= 0.8 + 1e-9
    wraps = sum(1 for a, b in zip(seen, seen[1:]) if b < a)
    assert 2 <= wraps <= 6          # about 1 s over a 0.3 s loop (a loaded machine waits longer)
    assert player.state == PLAYING
    player.set_loop(False)          # the running loop plays out to its end
    qtbot.waitUntil(lambda: player.state == STOPPED, timeout=2000)
    assert playhead.time == pytest.approx(0.8, abs=1e-6)


def test_playback_plays_to_the_end_of_the_clip(qtbot, rig):
    player, playhead, _ = rig
    playhead.set_time(1.8)
    with qtbot.waitSignal(player.finished, timeout=3000):
        player.play()
    assert playhead.time == pytest.approx(2.0, abs=1e-6)
    assert player.state == STOPPED


def test_playback_av_offset_shifts_the_playhead(qtbot, rig):
    player, playhead, _ = rig
    player.set_av_offset_ms(100)
    player.play()
    qtbot.wait(200)
    player.pause()
    assert playhead.time == pytest.approx(player.position + 0.1, abs=1e-9)
    with pytest.raises(ValueError, match="ms"):
        player.set_av_offset_ms(float("nan"))


def test_playback_scrub_plays_grains_at_the_cursor(qtbot, rig):
    player, playhead, _ = rig
    grains = []
    player.grain_played.connect(grains.append)
    player.begin_scrub()
    for t in (0.2, 0.3, 0.5):
        playhead.set_time(t)       # a drag of the playhead by the waveform view
    player.end_scrub()
    assert grains == [0.2, 0.3, 0.5] and player.state == STOPPED
    # scrubbing during playback pauses it and resumes from the new time
    player.play()
    qtbot.wait(100)
    player.begin_scrub()
    assert player.state == PAUSED
    playhead.set_time(1.2)
    player.end_scrub()
    assert player.state == PLAYING
    qtbot.wait(100)
    assert 1.2 <= playhead.time < 1.45


def test_playback_silence_without_audio(qtbot):
    playhead = Playhead()
    player = Player(playhead, device=QAudioDevice())
    player.set_audio(None, duration=0.3)
    with qtbot.waitSignal(player.finished, timeout=2000):
        player.play()
    assert playhead.time == pytest.approx(0.3, abs=1e-6) and player.clock == WALL_CLOCK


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
    """Plays at real time from start() (reading the source as a device would) until lose() is called."""

    def __init__(self, fmt):
        import time

        self.clock = time.perf_counter
        self.fmt = fmt
        self.lost = False
        self.t0 = None
        self.source = None

    def setBufferSize(self, n):
        pass

    def start(self, source):
        self.source = source
        self.t0 = self.clock()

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

    frozen_at = None

    def processedUSecs(self):
        if self.frozen_at is not None:
            return self.frozen_at
        if self.t0 is None:
            return 0
        played = self.clock() - self.t0
        self.source.read(int(played * self.fmt.sampleRate()) * 4 - 0)  # keep the source's read position ahead
        return int(played * 1e6)

    def error(self):
        return QtAudio.Error.FatalError if self.lost else QtAudio.Error.NoError

    def state(self):
        return QtAudio.State.StoppedState if self.lost or self.t0 is None else QtAudio.State.ActiveState


def test_playback_device_lost_falls_back_without_a_crash(qtbot):
    playhead = Playhead()
    sinks = []
    player = Player(playhead, device=FakeDevice(), sink_factory=lambda dev, fmt: sinks.append(FakeSink(fmt)) or sinks[-1])
    player.set_audio(tone(3.0, channels=1))
    times = []
    playhead.time_changed.connect(times.append)
    player.play()
    assert player.clock == AUDIO_CLOCK
    assert player.device_format == DeviceFormat(48000, 2, "int16")
    qtbot.waitUntil(lambda: playhead.time > 0.3, timeout=3000)
    with qtbot.waitSignal(player.status_message, timeout=1000) as msg:
        sinks[0].lose()
    assert "lost" in msg.args[0] and "no audio output was found" in msg.args[0]
    at_loss = playhead.time
    assert player.clock == WALL_CLOCK and player.state == PLAYING
    qtbot.waitUntil(lambda: playhead.time > at_loss + 0.2, timeout=3000)
    assert all(b >= a - 1e-9 for a, b in zip(times, times[1:]))  # no jump back at the switch
    player.stop()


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


def fake_rig(stall_timeout=0.5):
    playhead = Playhead()
    sinks = []
    player = Player(playhead, device=FakeDevice(), stall_timeout=stall_timeout,
                    sink_factory=lambda dev, fmt: sinks.append(FakeSink(fmt)) or sinks[-1])
    player.set_audio(tone(3.0))
    return player, playhead, sinks


def test_playback_device_that_stops_advancing_falls_back(qtbot):
    player, playhead, sinks = fake_rig()
    player.play()
    qtbot.waitUntil(lambda: playhead.time > 0.2, timeout=3000)
    sinks[0].freeze()                                   # no error, but the device time stands still
    with qtbot.waitSignal(player.status_message, timeout=3000) as msg:
        pass
    assert "stopped playing" in msg.args[0] and player.clock == WALL_CLOCK
    t = playhead.time
    qtbot.waitUntil(lambda: playhead.time > t + 0.1, timeout=3000)
    player.stop()


def test_playback_stream_that_never_starts_falls_back(qtbot):
    player, playhead, sinks = fake_rig()
    messages = []
    player.status_message.connect(messages.append)
    player.play()
    sinks[0].freeze()                                   # stalled at 0 from the start
    assert player.clock == AUDIO_CLOCK
    qtbot.waitUntil(lambda: player.clock == WALL_CLOCK, timeout=3000)
    assert "did not start" in messages[-1] and "no audio output was found" in messages[-1]
    qtbot.waitUntil(lambda: playhead.time > 0.1, timeout=3000)   # the preview still plays, silently
    player.stop()
