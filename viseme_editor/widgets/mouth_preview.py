"""The 2D mouth preview: a thin QWidget over the pure pose function (the pose is a pure function, testable without Qt).

    preview = MouthPreview()
    preview.set_track(MouthTrack.from_result(result, phones=alignment.phones))
    preview.follow(playhead)       # redraws when the playhead moves and the pose changes

The setters sample the parameter vector (cheap) and call ``update()`` only when it (to 1e-9, what
``MouthPose`` equality uses) or the label differs from the one shown; the pose geometry and its
QPainterPaths are built once per change, when first needed (at the next paint, or when ``pose`` is
read), so a playhead that moves faster than the display (a mouse drag) costs one build per
painted frame. ``paintEvent`` paints the prepared paths (``viseme_editor.mouth.render``). The
widget holds no document state: the track and the time come from outside.
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Sequence

from PySide6.QtCore import QRectF, QSize, Signal
from PySide6.QtGui import QPainter
from PySide6.QtWidgets import QSizePolicy, QWidget

import numpy as np

from viseme_editor.mouth.pose import MouthPose, as_vector, mouth_pose
from viseme_editor.mouth.render import COLOURS, MouthPaths, paint_mouth
from viseme_editor.mouth.track import MouthTrack

__all__ = ["MouthPreview"]


class MouthPreview(QWidget):
    """Shows one mouth pose and, optionally, the current viseme label beside it.

    ``pose_changed(float)`` is emitted with the time of the new pose (NaN for poses set directly).
    Counters for tests and benchmarks: ``update_requests`` (calls to update()), ``paint_count``,
    ``last_paint_seconds``.
    """

    pose_changed = Signal(float)

    def __init__(self, parent: QWidget | None = None, *, show_label: bool = True) -> None:
        super().__init__(parent)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
        self.setMinimumSize(120, 90)
        self._track: MouthTrack | None = None
        self._playhead: Any = None
        self._pose: MouthPose | None = mouth_pose({})
        self._key = self._pose.key
        self._values = self._pose.values
        self._paths: MouthPaths | None = None
        self._pose_time = float("nan")
        self._label = ""
        self._show_label = bool(show_label)
        self._drawings: Any = None  # viseme_editor.mouth.folder.FolderFrames, or None: the parametric mouth
        self._drawn = ""
        self.update_requests = 0
        self.paint_count = 0
        self.last_paint_seconds = 0.0

    # ---------------------------------------------------------------- state shown

    @property
    def pose(self) -> MouthPose:
        if self._pose is None:
            self._pose = mouth_pose(self._values)
        return self._pose

    @property
    def pose_time(self) -> float:
        """The time of the pose shown (NaN when it was set directly)."""
        return self._pose_time

    @property
    def label(self) -> str:
        return self._label

    @property
    def track(self) -> MouthTrack | None:
        return self._track

    @property
    def drawing_shown(self) -> str | None:
        """The shape whose drawing is shown (a mouth folder's), or None for the parametric mouth."""
        if self._drawings is None:
            return None
        return self._drawings.shape_at(0.0 if self._pose_time != self._pose_time else self._pose_time)

    @property
    def show_label(self) -> bool:
        return self._show_label

    def set_show_label(self, show: bool) -> None:
        if bool(show) != self._show_label:
            self._show_label = bool(show)
            self._request_update()

    # ---------------------------------------------------------------- setters

    def set_track(self, track: MouthTrack | None) -> None:
        """The curves to follow (a new solve result); the pose at the current time is redrawn."""
        self._track = track
        t = self._pose_time
        if self._playhead is not None:
            t = float(self._playhead.time)
        if track is not None:
            self.set_time(0.0 if t != t else t)

    def set_time(self, t: float) -> None:
        """Show the track's pose (and label) at ``t`` seconds."""
        t = float(t)
        if self._track is None:
            self._pose_time = t
            return
        track = self._track
        self._set(as_vector(track.params_at(t), track.parameter_names), track.label_at(t), t)
        if self._drawings is not None and self._drawings.shape_at(t) != self._drawn:
            self._request_update()

    def set_values(self, values: Mapping[str, float] | Sequence[float], names: Sequence[str] | None = None,
                   label: str | None = None) -> None:
        """Show the pose of one parameter vector (e.g. a viseme's mean while editing it)."""
        self._set(as_vector(values, names), self._label if label is None else label, float("nan"))

    def set_pose(self, pose: MouthPose, label: str | None = None) -> None:
        self._set(pose.values, self._label if label is None else label, float("nan"), pose)

    def set_drawings(self, frames: Any) -> None:
        """Show the animator's drawings (a ``viseme_editor.mouth.folder.FolderFrames``: a mouth folder
        and the drawing of each frame) at the track's times; None: the parametric mouth again."""
        self._drawings = frames
        self._request_update()

    def set_label(self, label: str) -> None:
        if label != self._label:
            self._label = label
            self._request_update()

    # ---------------------------------------------------------------- following a playhead

    def follow(self, playhead: Any) -> None:
        """Follow ``playhead`` (``time``, ``time_changed(float)``); replaces a previous one."""
        self.unfollow()
        self._playhead = playhead
        playhead.time_changed.connect(self.set_time)
        self.set_time(float(playhead.time))

    def unfollow(self) -> None:
        if self._playhead is not None:
            try:
                self._playhead.time_changed.disconnect(self.set_time)
            except (RuntimeError, TypeError):
                pass
            self._playhead = None

    # ---------------------------------------------------------------- Qt

    def sizeHint(self) -> QSize:  # noqa: N802
        return QSize(320, 240)

    def paintEvent(self, event: Any) -> None:  # noqa: N802
        start = time.perf_counter()
        if self._paths is None:
            self._paths = MouthPaths(self.pose)
        painter = QPainter(self)
        try:
            if self._drawings is not None:  # drawing logic: viseme_editor.mouth.folder
                self._drawn = self._drawings.shape_at(0.0 if self._pose_time != self._pose_time else self._pose_time)
                painter.fillRect(self.rect(), COLOURS["skin"])
                self._drawings.folder.paint(painter, QRectF(self.rect()), self._drawn)
            else:
                paint_mouth(painter, self._paths, QRectF(self.rect()), self._label if self._show_label else None)
        finally:
            painter.end()
        self.paint_count += 1
        self.last_paint_seconds = time.perf_counter() - start

    # ---------------------------------------------------------------- internals

    def _set(self, values: np.ndarray, label: str, t: float, pose: MouthPose | None = None) -> None:
        key = tuple(np.round(values, 9).tolist())   # as MouthPose.key
        changed = key != self._key
        self._pose_time = t
        if changed:
            self._key, self._values = key, values
            self._pose, self._paths = pose, None
        if label != self._label:
            self._label = label
            changed = changed or self._show_label
        if changed:
            self._request_update()
            self.pose_changed.emit(t)

    def _request_update(self) -> None:
        self.update_requests += 1
        self.update()


def phone_spans(document: Any) -> tuple:
    """The phones of the document's track as the solver sees them (each key's span, clipped to its
    neighbours): the label under the playhead is the phone whose span holds it."""
    from viseme_editor.core.track import alignment_from_track

    return alignment_from_track(document.track, document.label_set, document.words,
                                audio_duration=document.audio_duration).phones


def create_preview(playhead: Any, solution: Any, document: Any = None, drawings: Any = None) -> MouthPreview:
    """The editor's preview: follows `playhead`, redraws from `solution.result` whenever a solve is
    applied, labelled with the phone whose span holds the playhead (of `document.track`, when a
    document is given). `drawings`: a widgets.mouth_drawings.MouthDrawings whose folder, when one
    is chosen, is drawn instead of the parametric mouth."""
    preview = MouthPreview()
    preview.follow(playhead)

    def refresh() -> None:
        result = getattr(solution, "result", None)
        if result is None:
            preview.set_track(None)
            preview.set_drawings(None)
            return
        preview.set_track(MouthTrack.from_result(result, phones=phone_spans(document)) if document is not None
                          else MouthTrack.from_result(result, keys=None))
        if drawings is not None and document is not None:
            preview.set_drawings(drawings.frames(document, result))

    solution.result_changed.connect(refresh)
    if drawings is not None:
        drawings.changed.connect(refresh)
    if document is not None:
        document.changed.connect(lambda parts: "track" in parts and refresh())
        document.reset.connect(refresh)
    refresh()
    return preview
