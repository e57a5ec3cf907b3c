"""The single playhead: one time in seconds that every view follows and the player drives."""

from __future__ import annotations

import math

from PySide6.QtCore import QObject, Signal


class Playhead(QObject):
    """`time` (s). `set_time(t)` clamps to [0, duration] and emits `time_changed(t)` only when it changes,
    so a view that sets the time while following it does not loop."""

    time_changed = Signal(float)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._time = 0.0
        self._duration = math.inf

    @property
    def time(self) -> float:
        return self._time

    @property
    def duration(self) -> float:
        return self._duration

    def set_duration(self, duration: float) -> None:
        self._duration = max(0.0, float(duration))
        if self._time > self._duration:
            self.set_time(self._duration)

    def set_time(self, t: float) -> None:
        t = min(max(0.0, float(t)), self._duration)
        if t != self._time:
            self._time = t
            self.time_changed.emit(t)
