"""Audio playback whose clock drives the playhead, with a wall-clock fallback when there is no sound.

    player = Player(playhead)                 # playhead: QObject with time, set_time(t), time_changed(float)
    player.set_audio(load_audio("line.wav"))
    player.play()                             # from the playhead
    player.play_range(1.0, 2.5, loop=True)    # play the selection, looping
    player.pause(); player.resume(); player.stop(); player.seek(1.2)
    player.begin_scrub(); player.scrub_to(t) ...; player.end_scrub()   # grains while dragging
    player.set_speed(0.5)                     # half speed (a tape: an octave lower)
    player.status_message.connect(statusbar.showMessage)

    Player(playhead, time_source=FakeTime())  # tests: time moves only with advance(s); then tick()

The modules:

- player.py: the :class:`Player`, which coordinates: transport, loop, state, the tick that
  publishes the playhead, the fallback to the wall clock;
- clock.py: time sources, the wall clock, the smoother and the device clock follower;
- device.py: the output device, the format, the conversion, the output stream and its failures;
- grains.py: scrub grains;
- program.py: a play request in frames.
"""

from viseme_editor.services.playback.clock import (
    END_GRACE, GAIN, MAX_LEAD, SNAP, ClockSmoother, DeviceClock, FakeTime, MonotonicTime, Stopwatch, TimeSource,
    WallClock,
)
from viseme_editor.services.playback.device import (
    SAMPLE_FORMATS, DeviceFormat, choose_format, convert_samples, default_device,
)
from viseme_editor.services.playback.grains import GRAIN_FADE, GRAIN_SECONDS
from viseme_editor.services.playback.player import (
    AUDIO_CLOCK, LOST_MESSAGE, NO_DEVICE_MESSAGE, PAUSED, PLAYING, STALLED_MESSAGE, STOPPED, WALL_CLOCK, Player,
    create_player,
)
from viseme_editor.services.playback.program import Program

__all__ = [
    "Player", "create_player", "ClockSmoother", "DeviceFormat", "Program", "choose_format", "convert_samples",
    "default_device", "STOPPED", "PLAYING", "PAUSED", "AUDIO_CLOCK", "WALL_CLOCK", "NO_DEVICE_MESSAGE",
    "STALLED_MESSAGE", "LOST_MESSAGE", "TimeSource", "MonotonicTime", "FakeTime", "Stopwatch", "WallClock",
    "DeviceClock", "SNAP", "MAX_LEAD", "GAIN", "END_GRACE", "GRAIN_SECONDS", "GRAIN_FADE", "SAMPLE_FORMATS",
]
