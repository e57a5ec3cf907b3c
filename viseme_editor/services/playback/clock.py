"""Time for the player: the time source it reads, and how it follows the device's clock.

The audio device is the master. While playing, a GUI timer (16 ms: display rate) pulls the position
and sets the playhead; it never counts ticks: every reading comes from a :class:`TimeSource`
(:class:`MonotonicTime` in the application, :class:`FakeTime` in tests, which only moves when the
test advances it) and, with a device, from the time the device reports as played.

That report advances in steps (~12 ms on the PulseAudio null sink), so :class:`ClockSmoother` runs
the time source between the steps and slews it towards the device time: it never runs backwards,
never gets more than ``MAX_LEAD`` (25 ms) ahead of the device (a stalled or starved device holds
the playhead), and jumps forward when it is more than ``SNAP`` (30 ms) behind, so it stays within
one 30 fps frame of the device.

:class:`DeviceClock` adds what a stream does around that: it waits for the reported time to move
before it shows anything (a new stream on the null sink stalls 0.7-2 s before it starts), calls a
stall when the time does not start within ``stall_timeout`` or stands still that long mid-play
(the player then falls back to the wall clock, a :class:`WallClock`), and takes the end of the
data as played when the report has stopped for ``END_GRACE`` after the last data was handed over.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

__all__ = [
    "TimeSource", "MonotonicTime", "FakeTime", "Stopwatch", "WallClock", "ClockSmoother", "DeviceClock",
    "DeviceReading", "NEVER_STARTED", "STOPPED_ADVANCING", "SNAP", "MAX_LEAD", "GAIN", "END_GRACE",
]

SNAP = 0.03        # s: the device is this far ahead of the smoothed clock: jump to it (under one 30 fps frame)
MAX_LEAD = 0.025   # s: the smoothed clock never leads the device by more (a stalled device holds it)
GAIN = 0.1
END_GRACE = 0.5    # s without progress after the last data was handed over: the request has played out

NEVER_STARTED = "never started"
STOPPED_ADVANCING = "stopped advancing"


class TimeSource(Protocol):
    """A monotonic clock: ``now()`` in seconds from an arbitrary origin, never decreasing."""

    def now(self) -> float: ...


class MonotonicTime:
    """The system's monotonic clock (``time.monotonic``)."""

    def now(self) -> float:
        return time.monotonic()


class FakeTime:
    """A clock that moves only when told to: ``advance(seconds)`` (for deterministic tests)."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)

    def now(self) -> float:
        return self._now

    def advance(self, seconds: float) -> None:
        if not seconds >= 0.0:
            raise ValueError(f"a monotonic clock cannot go back: advance({seconds!r})")
        self._now += float(seconds)


class Stopwatch:
    """Seconds since the last ``restart()`` on a time source."""

    def __init__(self, source: TimeSource) -> None:
        self._source = source
        self._start = source.now()

    def restart(self) -> None:
        self._start = self._source.now()

    def elapsed(self) -> float:
        return self._source.now() - self._start


class WallClock:
    """Seconds into a request by the time source alone (playing without a device); it can be held."""

    def __init__(self, source: TimeSource) -> None:
        self._watch = Stopwatch(source)
        self._base = 0.0
        self._running = False

    def start(self, seconds: float = 0.0) -> None:
        """Run from ``seconds`` into the request, now."""
        self.move_to(seconds)
        self._running = True

    def move_to(self, seconds: float) -> None:
        """Go to ``seconds`` into the request, running on or held as it was."""
        self._base = float(seconds)
        self._watch.restart()

    def hold(self) -> None:
        """Stop where it is (a pause)."""
        self._base = self.seconds()
        self._running = False

    def resume(self) -> None:
        self.start(self._base)

    def seconds(self) -> float:
        return self._base + (self._watch.elapsed() if self._running else 0.0)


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


@dataclass(frozen=True)
class DeviceReading:
    """One look at the device: the smoothed stream time, or nothing yet, or why the device stalled."""

    seconds: float | None = None   # None: the stream has not started (or it stalled)
    stall: str | None = None       # NEVER_STARTED or STOPPED_ADVANCING


class DeviceClock:
    """Follows the stream time a device reports as played (see the module docstring)."""

    def __init__(self, stall_timeout: float, end_grace: float = END_GRACE) -> None:
        self.stall_timeout = float(stall_timeout)
        self.end_grace = float(end_grace)
        self._smoother = ClockSmoother()
        self._first: float | None = None
        self._started = False
        self._last_raw = 0.0
        self._last_advance = 0.0
        self._opened_at = 0.0

    def start(self, now: float) -> None:
        """A new stream opened at ``now``: wait for its time to move."""
        self._smoother.reset()
        self._first = None
        self._started = False
        self._opened_at = now

    def hold(self, now: float) -> None:
        """The stream resumes after a pause: the pause is neither progress nor a stall."""
        self._smoother.hold(now)
        self._last_advance = now

    def read(self, raw: float, now: float, end: float | None = None) -> DeviceReading:
        """The stream time for the device's report ``raw`` at ``now``.

        ``end``: the stream time at which all the data handed over has played, once there is no
        more to hand over (None while there is).
        """
        if self._first is None:
            self._first = raw
        if not self._started:
            if raw == self._first:
                if now - self._opened_at > self.stall_timeout:
                    return DeviceReading(stall=NEVER_STARTED)
                return DeviceReading()  # the playhead waits for the sound
            self._started = True
            self._last_raw, self._last_advance = raw, now
        if raw != self._last_raw:
            self._last_raw, self._last_advance = raw, now
        elif now - self._last_advance > self.end_grace and end is not None:
            raw = end  # all data played: the end
        elif now - self._last_advance > self.stall_timeout:
            return DeviceReading(stall=STOPPED_ADVANCING)
        return DeviceReading(seconds=self._smoother.update(max(0.0, raw), now))
