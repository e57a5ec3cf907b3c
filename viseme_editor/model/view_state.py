"""How the document is shown: snap to frames, the visible time range, the parameter rows, the
spectrogram row, the time format of the axis (seconds, frames, timecode) and how the view follows
the playhead during playback. Shared by the views and the track controller; not undoable.

Setters emit only when the value changes, so a view that writes what it shows while following the
signal does not loop. `persist()` keeps the user's preferences (rows, spectrogram, time format,
follow mode) in QSettings from one run to the next; the visible range belongs to the session, and
snap to frames to the project (the composition root keeps it equal to the document's).
"""

from __future__ import annotations

from typing import Iterable

from PySide6.QtCore import QObject, QSettings, Signal

DEFAULT_PARAMETERS = ("jaw_open", "lip_aperture", "lip_width", "lip_protrusion")
TIME_FORMATS = ("seconds", "frames", "timecode")
FOLLOW_MODES = ("off", "page", "continuous")
PARAMETERS_KEY = "view/parameters"
SPECTROGRAM_KEY = "view/spectrogram"
TIME_FORMAT_KEY = "view/time_format"
FOLLOW_KEY = "view/follow_playhead"


class ViewState(QObject):
    snap_changed = Signal(bool)
    parameters_changed = Signal(object)  # tuple of parameter names, in row order
    spectrogram_changed = Signal(bool)
    visible_range_changed = Signal(float, float)  # seconds
    time_format_changed = Signal(str)  # one of TIME_FORMATS
    follow_changed = Signal(str)  # one of FOLLOW_MODES

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._snap = False
        self._parameters: tuple[str, ...] = DEFAULT_PARAMETERS
        self._spectrogram = False
        self._visible_range = (0.0, 1.0)
        self._time_format = "seconds"
        self._follow = "page"

    # ------------------------------------------------------------------ read
    @property
    def snap_to_frames(self) -> bool:
        """Dragged, nudged and inserted visemes land on frames."""
        return self._snap

    @property
    def parameters(self) -> tuple[str, ...]:
        """The parameter rows asked for (a viseme set without some of them shows the others)."""
        return self._parameters

    @property
    def spectrogram(self) -> bool:
        return self._spectrogram

    @property
    def visible_range(self) -> tuple[float, float]:
        """The time range on screen (s)."""
        return self._visible_range

    @property
    def time_format(self) -> str:
        """How the time axis, the status bar and the tooltips show time: seconds, frames or timecode."""
        return self._time_format

    @property
    def follow(self) -> str:
        """During playback the view follows the playhead: "off", "page" (a page at a time) or "continuous"."""
        return self._follow

    # ------------------------------------------------------------------ write
    def set_time_format(self, name: str) -> None:
        if name not in TIME_FORMATS:
            raise ValueError(f"time format: expected one of {', '.join(TIME_FORMATS)}, got {name!r}")
        if name != self._time_format:
            self._time_format = name
            self.time_format_changed.emit(name)

    def set_follow(self, mode: str) -> None:
        if mode not in FOLLOW_MODES:
            raise ValueError(f"follow: expected one of {', '.join(FOLLOW_MODES)}, got {mode!r}")
        if mode != self._follow:
            self._follow = mode
            self.follow_changed.emit(mode)

    def set_snap_to_frames(self, on: bool) -> None:
        if bool(on) != self._snap:
            self._snap = bool(on)
            self.snap_changed.emit(self._snap)

    def set_parameters(self, names: Iterable[str]) -> None:
        names = tuple(dict.fromkeys(names))  # in order, once each
        if names != self._parameters:
            self._parameters = names
            self.parameters_changed.emit(names)

    def set_spectrogram(self, on: bool) -> None:
        if bool(on) != self._spectrogram:
            self._spectrogram = bool(on)
            self.spectrogram_changed.emit(self._spectrogram)

    def set_visible_range(self, start: float, end: float) -> None:
        new = (float(start), float(end))
        if new != self._visible_range:
            self._visible_range = new
            self.visible_range_changed.emit(*new)

    # ------------------------------------------------------------------ preferences
    def persist(self) -> "ViewState":
        """Take the stored preferences (QSettings of the application) and store every later change."""
        s = QSettings()
        stored_format, stored_follow = s.value(TIME_FORMAT_KEY), s.value(FOLLOW_KEY)
        if stored_format in TIME_FORMATS:
            self.set_time_format(stored_format)
        if stored_follow in FOLLOW_MODES:
            self.set_follow(stored_follow)
        self.set_spectrogram(_as_bool(s.value(SPECTROGRAM_KEY, self._spectrogram)))
        stored = s.value(PARAMETERS_KEY)
        if stored is not None:
            # an INI file gives a one-element list back as a string, an empty one as ""
            self.set_parameters([stored] if isinstance(stored, str) and stored else
                                [] if isinstance(stored, str) else [str(n) for n in stored])
        self.time_format_changed.connect(lambda name: QSettings().setValue(TIME_FORMAT_KEY, name))
        self.follow_changed.connect(lambda mode: QSettings().setValue(FOLLOW_KEY, mode))
        self.spectrogram_changed.connect(lambda on: QSettings().setValue(SPECTROGRAM_KEY, on))
        self.parameters_changed.connect(lambda names: QSettings().setValue(PARAMETERS_KEY, list(names)))
        return self


def _as_bool(value) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    return bool(value)
