"""How the document is shown: snap to frames, the visible time range, the parameter rows, the
spectrogram row. Shared by the views and the track controller; not undoable, not part of the document.

Setters emit only when the value changes, so a view that writes what it shows while following the
signal does not loop. `persist()` keeps the user's preferences (rows, spectrogram, snap) in QSettings
from one run to the next; the visible range belongs to the session and is not stored.
"""

from __future__ import annotations

from typing import Iterable

from PySide6.QtCore import QObject, QSettings, Signal

DEFAULT_PARAMETERS = ("jaw_open", "lip_aperture", "lip_width", "lip_protrusion")
SNAP_KEY = "view/snap_to_frames"
PARAMETERS_KEY = "view/parameters"
SPECTROGRAM_KEY = "view/spectrogram"


class ViewState(QObject):
    snap_changed = Signal(bool)
    parameters_changed = Signal(object)  # tuple of parameter names, in row order
    spectrogram_changed = Signal(bool)
    visible_range_changed = Signal(float, float)  # seconds

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._snap = False
        self._parameters: tuple[str, ...] = DEFAULT_PARAMETERS
        self._spectrogram = False
        self._visible_range = (0.0, 1.0)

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

    # ------------------------------------------------------------------ write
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
        self.set_snap_to_frames(_as_bool(s.value(SNAP_KEY, self._snap)))
        self.set_spectrogram(_as_bool(s.value(SPECTROGRAM_KEY, self._spectrogram)))
        stored = s.value(PARAMETERS_KEY)
        if stored is not None:
            # an INI file gives a one-element list back as a string, an empty one as ""
            self.set_parameters([stored] if isinstance(stored, str) and stored else
                                [] if isinstance(stored, str) else [str(n) for n in stored])
        self.snap_changed.connect(lambda on: QSettings().setValue(SNAP_KEY, on))
        self.spectrogram_changed.connect(lambda on: QSettings().setValue(SPECTROGRAM_KEY, on))
        self.parameters_changed.connect(lambda names: QSettings().setValue(PARAMETERS_KEY, list(names)))
        return self


def _as_bool(value) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("true", "1", "yes")
    return bool(value)
