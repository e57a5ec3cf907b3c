"""All time plots in one GraphicsLayoutWidget sharing one x axis and the playhead:
waveform, words, viseme track, and one plot per chosen mouth parameter (curve, targets as
mean +- range, optional overlay of another model)."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QLineF, QPointF, QRectF, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QPainterPath, QPen
from PySide6.QtWidgets import QGraphicsItem, QScrollBar, QSizePolicy, QVBoxLayout, QWidget

from viseme_editor.model.view_state import DEFAULT_PARAMETERS, ViewState
from viseme_editor.widgets.track_controller import TrackController, WordController
from viseme_editor.widgets.track_items import WARNING, VisemeTrackItem, WordsItem
from viseme_editor.widgets.waveform import WaveformItem
from viseme_editor.widgets import spectrogram
from viseme_editor.widgets.spectrogram import Spectrogram
from viseme_editor.widgets.timecode import fps_text, timecode

AXIS_WIDTH = 96
CURVE = QColor(20, 90, 170)
OVERLAY = QColor(200, 60, 140)
OVERLAY_STALE_ALPHA = 70  # the overlay while a drag's previews stream (it is re-solved at the end)
TARGET = QColor(90, 90, 90)
FRAME_GRID = QColor(120, 140, 200, 70)
FRAME_GRID_PIXELS = 6.0  # the frame grid shows when frames are at least this far apart on screen
FOLLOW_MARGIN = 0.05  # of the visible span: a paged view puts the playhead this far from its left edge
SCROLL_STEPS = 1000  # the time scroll bar's units per second
ROW_HEIGHTS = {"wave": 90, "words": 30, "track": 60, "param": 120}
SPEC_DEBOUNCE_MS = 60  # the spectrogram detail is recomputed when the view range rests this long
SPEC_DETAIL_COLUMNS = 600  # columns per recompute (with the margins): ~3 px each on screen, ~5 ms at 48 kHz
SPEC_MARGIN = 0.25  # of the visible span computed on each side, so small pans need no recompute
SPEC_DETAIL_GAIN = 1.5  # the detail replaces the overview only when it is at least this much finer


class _Axis(pg.AxisItem):
    """pyqtgraph's axis, its bounding rectangle computed once per layout. Qt asks for it ~6 times per
    axis and repaint (cache, culling); pyqtgraph maps two rectangles in Python each time, ~1.3 ms of
    a drag's repaint of 24 axes. The answer depends only on the two geometries and the tick style."""

    _bounds_key = None
    _bounds = None

    def __init__(self, orientation: str) -> None:
        super().__init__(orientation)
        # seconds stay seconds: with SI prefixes a clip past 1000 s read "time (ks)"
        self.enableAutoSIPrefix(False)

    def boundingRect(self):  # noqa: N802 - Qt's name
        view = self.linkedView()
        key = (self.geometry().getRect(), None if view is None else view.geometry().getRect(), self.grid,
               self.style["tickLength"], self.style["hideOverlappingLabels"])
        if key != self._bounds_key:
            self._bounds, self._bounds_key = super().boundingRect(), key
        return QRectF(self._bounds)


class TimeAxis(_Axis):
    """The time axis in seconds, in frames of the project rate, or in timecode: in frames and
    timecode the ticks fall on whole frames (pyqtgraph's tick spacing, computed in frames)."""

    def __init__(self) -> None:
        super().__init__("bottom")
        self.fps = 30.0
        self.time_format = "seconds"

    def set_format(self, time_format: str, fps: float) -> None:
        if (time_format, fps) != (self.time_format, self.fps):
            self.time_format, self.fps = time_format, float(fps)
            self.picture = None  # pyqtgraph's cached drawing of the ticks
            self.update()

    def tickValues(self, minVal, maxVal, size):  # noqa: N802, N803 - pyqtgraph's names
        if self.time_format == "seconds":
            return super().tickValues(minVal, maxVal, size)
        fps = self.fps
        levels = []
        for spacing, values in super().tickValues(minVal * fps, maxVal * fps, size):
            if spacing < 1:
                continue  # no ticks between frames
            whole = [v / fps for v in values if abs(v - round(v)) < 1e-6]
            levels.append((spacing / fps, whole))
        return levels

    def tickStrings(self, values, scale, spacing):  # noqa: N802 - pyqtgraph's name
        if self.time_format == "frames":
            return [str(int(round(v * self.fps))) for v in values]
        if self.time_format == "timecode":
            return [timecode(v + 0.5 / self.fps, self.fps) for v in values]
        return super().tickStrings(values, scale, spacing)


def _plot(name: str, show_axis: bool = False) -> pg.PlotItem:
    p = pg.PlotItem(axisItems={"left": _Axis("left"), "bottom": TimeAxis()})
    p.setMenuEnabled(False)
    p.hideButtons()
    p.getAxis("left").setWidth(AXIS_WIDTH)
    p.getAxis("bottom").setStyle(showValues=show_axis)
    if not show_axis:
        p.getAxis("bottom").setHeight(4)
    p.setMouseEnabled(x=True, y=False)
    p.vb.setLimits(xMin=-0.5)
    for side in ("left", "bottom"):
        # an axis (with its grid lines across the plot) is painted again with every repaint of its
        # plot, e.g. for each new curve during a drag: keep it as a pixmap until it changes
        p.getAxis(side).setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
    return p


class FrameGridItem(pg.GraphicsObject):
    """A thin line at every frame of the project rate, drawn only when frames are at least
    FRAME_GRID_PIXELS apart on screen (zoomed in); `lines_drawn`: how many the last paint drew."""

    def __init__(self, y_range: tuple[float, float]) -> None:
        super().__init__()
        self.fps = 30.0
        self._duration = 1.0
        self._y = y_range
        self.lines_drawn = 0
        self._pen = QPen(FRAME_GRID)
        self._pen.setCosmetic(True)
        self._pen.setWidthF(1.0)
        self.setZValue(-10)

    def set_fps(self, fps: float) -> None:
        self.fps = float(fps)
        self.update()

    def set_duration(self, d: float) -> None:
        self.prepareGeometryChange()
        self._duration = max(1e-3, float(d))
        self.update()

    def boundingRect(self) -> QRectF:  # noqa: N802
        return QRectF(0.0, self._y[0], self._duration, self._y[1] - self._y[0])

    def viewRangeChanged(self) -> None:  # noqa: N802
        self.update()

    def paint(self, p, *args) -> None:
        vb = self.getViewBox()
        self.lines_drawn = 0
        if vb is None:
            return
        (x0, x1), _ = vb.viewRange()
        tr = p.transform()
        px_per_frame = tr.m11() / self.fps
        if px_per_frame < FRAME_GRID_PIXELS:
            return
        first, last = max(0, int(np.ceil(x0 * self.fps))), int(np.floor(min(x1, self._duration) * self.fps))
        if last < first:
            return
        top, bottom = tr.map(QPointF(0, self._y[1])).y(), tr.map(QPointF(0, self._y[0])).y()
        p.resetTransform()
        p.setPen(self._pen)
        xs = tr.m11() * (np.arange(first, last + 1) / self.fps) + tr.dx()
        p.drawLines([QLineF(x, top, x, bottom) for x in xs])
        self.lines_drawn = len(xs)


class TargetsItem(pg.GraphicsObject):
    """Targets as a dot at the mean and a bar of +- range; relaxed targets in the warning colour.

    The geometry is built once per data change (a path of bars in data coordinates, polygons of dots)
    and painted with cosmetic pens, so a repaint costs a few Qt calls however many targets there are."""

    def __init__(self) -> None:
        super().__init__()
        self.times = self.means = self.ranges = np.zeros(0)
        self.relaxed = np.zeros(0, bool)
        self._rel = np.zeros(0, bool)
        self._rect = QRectF(0, 0, 1, 1)
        self._geometry = None  # (x0, x1, bars, dots) of the visible targets, built on paint
        self.data_changes = 0  # set_data calls that changed something (tests, benchmarks)
        self._pens = []
        for color, width in ((TARGET, 1.0), (WARNING, 2.0)):
            bar = QPen(color)
            bar.setCosmetic(True)
            bar.setWidthF(width)
            dot = QPen(color)
            dot.setCosmetic(True)
            dot.setWidthF(7.0)
            dot.setCapStyle(Qt.PenCapStyle.RoundCap)
            self._pens.append((bar, dot))

    def set_data(self, times, means, ranges, relaxed) -> None:
        times, means, ranges = np.asarray(times, float), np.asarray(means, float), np.asarray(ranges, float)
        rel = np.zeros(len(times), bool)
        relaxed = np.asarray(relaxed, bool)
        rel[:len(relaxed)] = relaxed[:len(times)]
        if (len(times) == len(self.times) and np.array_equal(rel, self._rel) and np.array_equal(times, self.times)
                and np.array_equal(means, self.means) and np.array_equal(ranges, self.ranges)):
            return  # nothing to redraw (a drag moves one viseme: most plots keep their targets)
        self.times, self.means, self.ranges, self.relaxed, self._rel = times, means, ranges, relaxed, rel
        self._geometry = None
        self.data_changes += 1
        if len(times):
            lo, hi = float((means - ranges).min()), float((means + ranges).max())
            rect = QRectF(float(times.min()), lo, max(1e-3, float(np.ptp(times))), max(1e-3, hi - lo))
        else:
            rect = QRectF(0, 0, 1, 1)
        if rect != self._rect:
            self.prepareGeometryChange()
            self._rect = rect
        self.update()

    def viewRangeChanged(self) -> None:  # noqa: N802 - pyqtgraph hook: the visible targets change
        self._geometry = None

    def _visible_geometry(self):
        """Bars (a path in data coordinates) and dots of the targets in the visible time range (plus a
        margin), normal and relaxed; rebuilt only when the data or the view range changed."""
        vb = self.getViewBox()
        if vb is not None:
            (x0, x1), _ = vb.viewRange()
        else:
            x0, x1 = -np.inf, np.inf
        g = self._geometry
        if g is not None and g[0] == x0 and g[1] == x1:
            return g[2], g[3]
        margin = 0.05 * (x1 - x0) if np.isfinite(x1 - x0) else 0.0
        shown = (self.times >= x0 - margin) & (self.times <= x1 + margin)
        bars, dots = [], []
        for mask in (shown & ~self._rel, shown & self._rel):
            t, m, r = self.times[mask], self.means[mask], self.ranges[mask]
            if len(t):
                xs = np.repeat(t, 2)
                ys = np.empty(2 * len(t))
                ys[0::2], ys[1::2] = m - r, m + r
                bars.append(pg.arrayToQPath(xs, ys, connect="pairs"))
            else:
                bars.append(QPainterPath())
            poly = pg.functions.create_qpolygonf(len(t))
            if len(t):
                xy = pg.functions.ndarray_from_qpolygonf(poly)
                xy[:, 0], xy[:, 1] = t, m
            dots.append(poly)
        self._geometry = (x0, x1, bars, dots)
        return bars, dots

    def boundingRect(self) -> QRectF:  # noqa: N802
        return self._rect.adjusted(-0.05, -0.05, 0.05, 0.05)

    def paint(self, p, *args) -> None:
        bars, dots = self._visible_geometry()
        tr = p.transform()
        for k in (0, 1):
            bar, _ = self._pens[k]
            p.setPen(bar)
            p.drawPath(bars[k])
        p.resetTransform()  # dots in device pixels: round whatever the zoom
        for k in (0, 1):
            _, dot = self._pens[k]
            p.setPen(dot)
            p.drawPoints(tr.map(dots[k]))


class ParameterPlot:
    """One parameter: the curve of the chosen model, the overlay, and the targets (mean +- range)."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.plot = _plot(name)
        self.plot.setLabel("left", name.replace("_", " "))
        self.plot.getAxis("left").setStyle(tickFont=_small_font())
        self.plot.getAxis("left").label.setFont(_small_font(bold=True))
        self.y_range = (-0.12, 1.12)
        self.plot.setYRange(*self.y_range, padding=0)
        self.plot.showGrid(x=True, y=True, alpha=0.15)
        self.targets = TargetsItem()
        # a stand-in for the legend (the targets item has no legend sample of its own)
        self.targets_legend = pg.ScatterPlotItem(size=7, pen=pg.mkPen(None), brush=pg.mkBrush(TARGET))
        # the overlay is solved with the exact solve at the end of a gesture: during a drag it is the
        # one from before, drawn faded so nobody compares against a stale curve
        faded = QColor(OVERLAY)
        faded.setAlpha(OVERLAY_STALE_ALPHA)
        self.overlay_pens = {False: pg.mkPen(OVERLAY, width=1.5, style=Qt.PenStyle.DashLine),
                             True: pg.mkPen(faded, width=1.5, style=Qt.PenStyle.DashLine)}  # {draft: pen}
        self.overlay = pg.PlotDataItem(pen=self.overlay_pens[False])
        self.pens = {False: pg.mkPen(CURVE, width=2), True: pg.mkPen(CURVE, width=1)}  # {draft: pen}
        self.draft = False
        self.curve = pg.PlotDataItem(pen=self.pens[False])
        for item in (self.targets, self.overlay, self.curve):
            self.plot.addItem(item)
        # draw only the frames in view, at most a few points per pixel: the PlotItem imposes its own
        # settings on the curves it holds (addItem), so they are set on it, not as item keywords
        self.plot.setClipToView(True)
        self.plot.setDownsampling(auto=True, mode="peak")
        self._shown = {"curve": None, "overlay": None}  # the (t, y) each item shows
        self.curve_changes = 0  # setData calls on the curve (tests, benchmarks)

    def set_targets(self, times, means, ranges, relaxed) -> None:
        self.targets.set_data(times, means, ranges, relaxed)

    def _set(self, which: str, item, t, y) -> bool:
        shown = self._shown[which]
        if y is None:
            if shown is None:
                return False
            self._shown[which] = None
            item.setData([], [])
            return True
        if shown is not None and shown[0] is t and shown[1].shape == y.shape and np.array_equal(shown[1], y):
            return False  # the same curve (a window solve leaves most parameters as they were)
        y = np.array(y, dtype=float)  # own contiguous copy: the result's column is a strided view
        self._shown[which] = (t, y)
        item.setData(t, y, skipFiniteCheck=bool(np.isfinite(y).all()))
        return True

    def set_draft(self, draft: bool) -> None:
        """Draft: a 1-pixel curve (Qt draws it several times faster than a 2-pixel one), while a
        drag streams previews; the 2-pixel curve again with the exact solve at its end."""
        if draft != self.draft:
            self.draft = draft
            self.curve.setPen(self.pens[draft])
            self.overlay.setPen(self.overlay_pens[draft])

    def set_curve(self, t, y) -> bool:
        """Show y over t (t: the shared frame times of the result); False when it was shown already."""
        changed = self._set("curve", self.curve, t, y)
        self.curve_changes += changed
        return changed

    def set_overlay(self, t, y) -> bool:
        return self._set("overlay", self.overlay, t, y)


def _small_font(bold: bool = False):
    from PySide6.QtGui import QFont

    f = QFont()
    f.setPointSize(8)
    f.setBold(bold)
    return f


class TimelineWidget(QWidget):
    """The rows follow the view state (parameters, spectrogram) and write the visible range to it;
    the viseme track's mouse intents go to the track controller (each made here when not given).

    `time_bar` is the horizontal scroll bar of the clip (the window places it under the rows): its
    handle is the visible range. `scrub_started` / `scrub_finished` frame a drag of the playhead
    (the player plays grains in between)."""

    scrub_started = Signal()
    scrub_finished = Signal()

    def __init__(self, document, selection, solution, playhead, view_state: ViewState | None = None,
                 controller: TrackController | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._doc, self._sel, self._solution, self._playhead = document, selection, solution, playhead
        self._view = view_state if view_state is not None else ViewState(self)
        self.controller = controller if controller is not None else TrackController(
            document, selection, playhead, self._view, self)
        self.view = pg.GraphicsLayoutWidget()
        self.view.setBackground("w")
        self.legend = None
        self.view.ci.layout.setSpacing(0)
        self.view.ci.setContentsMargins(2, 2, 8, 2)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.view)

        self.wave_plot = _plot("waveform")
        self.wave_plot.setLabel("left", "audio")
        self.wave_plot.getAxis("left").label.setFont(_small_font(bold=True))
        self.wave_plot.getAxis("left").setTicks([[]])
        self.wave_plot.setYRange(-1, 1, padding=0.02)
        self.waveform = WaveformItem()
        self.wave_plot.addItem(self.waveform)
        self.words_plot = _plot("words")
        self.words_plot.setLabel("left", "words")
        self.words_plot.getAxis("left").label.setFont(_small_font(bold=True))
        self.words_plot.getAxis("left").setTicks([[]])
        self.words_plot.setYRange(0, 1, padding=0)
        self.words = WordsItem(document)
        self.words_plot.addItem(self.words)
        self.word_controller = WordController(document, self._view, self)
        self.word_controller.attach(self.words)
        self.track_plot = _plot("visemes")
        self.track_plot.setLabel("left", "visemes")
        self.track_plot.getAxis("left").label.setFont(_small_font(bold=True))
        self.track_plot.getAxis("left").setTicks([[]])
        self.track_plot.setYRange(0, 1, padding=0)
        self.track = VisemeTrackItem(document, selection, solution)
        self.controller.attach(self.track)
        self.track_plot.addItem(self.track)
        self.track_plot.vb.setMouseEnabled(x=True, y=False)
        self.frame_grids = [FrameGridItem((-1.0, 1.0)), FrameGridItem((0.0, 1.0)), FrameGridItem((0.0, 1.0))]
        for plot, grid in zip((self.wave_plot, self.words_plot, self.track_plot), self.frame_grids):
            plot.addItem(grid, ignoreBounds=True)
        self._playing = False
        self._scrubbing = False
        self.time_bar = QScrollBar(Qt.Orientation.Horizontal)
        self.time_bar.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.time_bar.setToolTip("Where the view is in the clip: drag to scroll (Shift+wheel scrolls too)")
        self.time_bar.valueChanged.connect(self._bar_moved)

        self._init_spectrogram()

        self.param_plots: dict[str, ParameterPlot] = {}
        self._times_key, self._times = None, np.zeros(0)
        self._extent = None  # the duration the rows were last limited to
        self._stale: set[str] = set()  # plots off screen when the last result came
        self._watched = None  # the parent whose resizes may bring plots into view
        self.visible: list[str] = []
        self.playhead_lines: list[pg.InfiniteLine] = []
        self._rows: list[pg.PlotItem] = []
        # the parameter rows from the start: an empty document (a file that failed to open at
        # startup) still shows where curves will be
        self._layout_rows(self._rows_for_document())

        self.view.scene().sigMouseClicked.connect(self._scene_clicked)
        self.view.viewport().installEventFilter(self)
        self._view.set_visible_range(*self.wave_plot.vb.viewRange()[0])
        self.wave_plot.vb.sigXRangeChanged.connect(lambda _vb, r: self._view.set_visible_range(*r))
        self._view.visible_range_changed.connect(self._follow_visible_range)
        self._view.parameters_changed.connect(self._show_parameters)
        self._view.spectrogram_changed.connect(self._show_spectrogram)
        self._view.time_format_changed.connect(lambda _name: self._update_time_format())
        self._view.visible_range_changed.connect(lambda *_: self._update_bar())
        document.reset.connect(self._on_reset)
        document.changed.connect(self._on_changed)
        document.audio_changed.connect(self._on_audio)
        document.duration_changed.connect(self._on_duration)
        document.gesture_finished.connect(self._end_draft)
        solution.result_changed.connect(self._update_curves)
        playhead.time_changed.connect(self._follow_playhead)

    @property
    def view_state(self) -> ViewState:
        return self._view

    @property
    def spectrogram_on(self) -> bool:
        return self._view.spectrogram

    def _rows_for_document(self) -> list[str]:
        """The rows asked for that the viseme set has; its first four when it has none of them."""
        known = self._doc.viseme_set.parameter_names
        return [n for n in (self._view.parameters or DEFAULT_PARAMETERS) if n in known] or list(known[:4])

    # ------------------------------------------------------------------ layout
    def _layout_rows(self, names: list[str]) -> None:
        ci = self.view.ci
        for row in self._rows:
            ci.removeItem(row)
        for line in self.playhead_lines:
            line.getViewBox() and line.getViewBox().removeItem(line)
        self.playhead_lines = []
        rows: list[tuple[pg.PlotItem, int]] = [(self.wave_plot, ROW_HEIGHTS["wave"])]
        if self.spectrogram_on:
            rows.append((self.spec_plot, ROW_HEIGHTS["wave"]))
        rows += [(self.words_plot, ROW_HEIGHTS["words"]), (self.track_plot, ROW_HEIGHTS["track"])]
        for n in names:
            if n not in self.param_plots:
                self.param_plots[n] = ParameterPlot(n)
            rows.append((self.param_plots[n].plot, ROW_HEIGHTS["param"]))
        total = 0
        for i, (plot, h) in enumerate(rows):
            last = i == len(rows) - 1
            plot.getAxis("bottom").setStyle(showValues=last)
            plot.getAxis("bottom").setHeight(None if last else 4)
            if last:
                plot.setLabel("bottom", "time", units="s")
            else:
                plot.setLabel("bottom", None)
                plot.getAxis("bottom").showLabel(False)
            ci.addItem(plot, row=i, col=0)
            ci.layout.setRowPreferredHeight(i, h + (30 if last else 0))
            ci.layout.setRowMinimumHeight(i, (h + (30 if last else 0)) * 0.7)
            # spare height goes to the curves first, then the waveform, never to the words and visemes
            fixed = plot is self.words_plot or plot is self.track_plot
            ci.layout.setRowStretchFactor(i, 0 if fixed else (1 if plot in (self.wave_plot, self.spec_plot) else 3))
            ci.layout.setRowMaximumHeight(i, (h * 1.5 + (30 if last else 0)) if fixed else 1e6)
            total += h
            if plot is not self.wave_plot:
                plot.setXLink(self.wave_plot)
            line = pg.InfiniteLine(pos=self._playhead.time, angle=90, movable=plot is self.wave_plot,
                                   pen=pg.mkPen(QColor(220, 30, 30), width=1.5))
            if plot is self.wave_plot:
                line.setHoverPen(pg.mkPen(QColor(255, 80, 80), width=3))
                line.sigDragged.connect(self._playhead_dragged)
                line.sigPositionChangeFinished.connect(self._playhead_released)
                line.setToolTip("Playhead: drag to scrub (Home / End jump to the ends, Left / Right step a frame)")
            plot.addItem(line, ignoreBounds=True)
            self.playhead_lines.append(line)
        # rows on the left of the scroll area's minimum: a plot needs room for its axis labels
        self.view.setMinimumHeight(int(total * 0.8))
        self._rows = [r for r, _ in rows]
        self.visible = list(names)
        self._place_legend()
        self._update_time_format()
        if self._extent is not None:
            self._update_extent()  # the new rows' limits

    def _place_legend(self) -> None:
        from viseme_editor.core.track import MODEL_TITLES

        if getattr(self, "legend", None) is not None:
            self.legend.scene() and self.legend.scene().removeItem(self.legend)
            self.legend = None
        if not self.visible:
            return
        first = self.param_plots[self.visible[0]]
        s = self._doc.settings
        # one row along the top edge, see-through: it covers as little of the first curve as it can
        legend = pg.LegendItem(offset=(-8, 1), labelTextSize="8pt", brush=pg.mkBrush(255, 255, 255, 150),
                               pen=pg.mkPen(200, 200, 200), labelTextColor=QColor(40, 40, 40),
                               colCount=3 if s.overlay else 2, verSpacing=-6)
        legend.setParentItem(first.plot.vb)
        legend.addItem(first.curve, MODEL_TITLES[s.model])
        if s.overlay:
            legend.addItem(first.overlay, f"{MODEL_TITLES[s.overlay]} (compare)")
        legend.addItem(first.targets_legend, "target: mean +- 3 sigma")
        self.legend = legend

    def _init_spectrogram(self) -> None:
        self.spec_plot = _plot("spectrogram")
        self.spec_plot.setLabel("left", "spectrum")
        self.spec_plot.getAxis("left").label.setFont(_small_font(bold=True))
        self.spec_plot.getAxis("left").setTicks([[]])
        self.spec_image = pg.ImageItem()  # the whole-file overview
        self.spec_detail = pg.ImageItem()  # the visible range at full resolution, drawn over the overview
        for item in (self.spec_image, self.spec_detail):
            item.setColorMap(pg.colormap.get("viridis"))
            self.spec_plot.addItem(item)
        self._spec_for = None  # the Audio the overview was computed for
        self._spec: Spectrogram | None = None
        self._spec_shown: Spectrogram | None = None  # the detail on screen
        self._spec_samples: np.ndarray | None = None
        # zooming or panning moves the range every frame: recompute once it rests
        self._spec_timer = QTimer(self, singleShot=True, interval=SPEC_DEBOUNCE_MS)
        self._spec_timer.timeout.connect(self._update_spec_detail)
        self.wave_plot.vb.sigXRangeChanged.connect(self._spec_range_changed)

    def set_spectrogram(self, on: bool) -> None:
        """Show or hide the spectrogram row (the view state's setting)."""
        self._view.set_spectrogram(on)

    def _show_spectrogram(self, on: bool) -> None:
        """The spectrogram row in or out (overview computed once per recording, on first show)."""
        if on:
            self._update_spectrogram()
            self._spec_timer.start()  # the view may already be zoomed in
        else:
            self._spec_timer.stop()
            self._clear_spec_detail()
        x_range = self.wave_plot.vb.viewRange()[0]
        self._layout_rows(self.visible)
        self.wave_plot.setXRange(*x_range, padding=0)

    def _update_spectrogram(self) -> None:
        a = self._doc.audio
        if a is None:
            self.spec_image.clear()
            self._spec_for = self._spec = self._spec_samples = None
            self._clear_spec_detail()
            return
        if self._spec_for is a:
            return
        self._spec_samples = a.channel(0) if a.channels == 1 else a.mono().channel(0)
        self._spec = spectrogram.overview(self._spec_samples, a.sample_rate)
        self._show_spec(self.spec_image, self._spec)
        self.spec_plot.setYRange(0, min(spectrogram.FMAX, a.sample_rate / 2), padding=0)
        self._spec_for = a
        self._clear_spec_detail()
        self._spec_timer.start()

    def _show_spec(self, item: pg.ImageItem, spec: Spectrogram) -> None:
        # one colour scale for overview and detail (the detail's own max would shift its colours)
        hi = float(self._spec.db.max())
        item.setImage(spec.db, levels=(hi - 80.0, hi))
        item.setRect(QRectF(*spec.rect))
        item.show()

    def _clear_spec_detail(self) -> None:
        self._spec_shown = None
        self.spec_detail.clear()
        self.spec_detail.hide()

    def _spec_range_changed(self, *_) -> None:
        if self.spectrogram_on and self._spec is not None:  # nothing at all while it is off
            self._spec_timer.start()

    def _update_spec_detail(self) -> None:
        """Recompute the visible range (plus a margin for panning) when the overview is coarser than
        the screen; zoomed out, the overview alone is drawn."""
        ov = self._spec
        if not self.spectrogram_on or ov is None:
            return
        t0, t1 = self.visible_range()
        pad = SPEC_MARGIN * (t1 - t0)
        hop = spectrogram.detail_hop(t1 - t0 + 2 * pad, ov.rate, SPEC_DETAIL_COLUMNS)
        if hop * SPEC_DETAIL_GAIN > ov.hop:
            self._clear_spec_detail()
            return
        shown, end = self._spec_shown, len(self._spec_samples) / ov.rate
        if shown is not None and shown.hop == hop and shown.covers(max(t0, 0.0), min(t1, end)):
            return
        self._spec_shown = spectrogram.compute(self._spec_samples, ov.rate, hop, t0 - pad, t1 + pad)
        self._show_spec(self.spec_detail, self._spec_shown)

    def set_visible_parameters(self, names) -> None:
        """Show these parameter rows (those of the viseme set), in this order: the view state's setting."""
        known = self._doc.viseme_set.parameter_names
        self._view.set_parameters(n for n in names if n in known)

    def _show_parameters(self, names) -> None:
        known = self._doc.viseme_set.parameter_names
        names = [n for n in names if n in known]
        x_range = self.wave_plot.vb.viewRange()[0]
        self._layout_rows(names)
        self.wave_plot.setXRange(*x_range, padding=0)
        self._update_targets()
        self._update_curves()

    # ------------------------------------------------------------------ model -> view
    def _on_reset(self) -> None:
        names = self._rows_for_document()
        if names != self.visible:
            self._layout_rows(names)
        self._on_audio()
        self._update_extent()
        self.fit()

    def _on_changed(self, parts) -> None:
        if parts & {"settings", "viseme_set"}:
            self._place_legend()  # the model's and the overlay's names
        if "settings" in parts:
            self._update_time_format()  # the frame rate

    def _update_time_format(self) -> None:
        fps, name = self._doc.settings.fps, self._view.time_format
        for plot in self._rows:
            plot.getAxis("bottom").set_format(name, fps)
        for grid in self.frame_grids:
            grid.set_fps(fps)
        if self._rows:
            if name == "seconds":
                self._rows[-1].setLabel("bottom", "time", units="s")
            else:
                what = "frames" if name == "frames" else "timecode HH:MM:SS:FF"
                self._rows[-1].setLabel("bottom", f"time ({what} at {fps_text(fps)} fps)")

    def _on_audio(self) -> None:
        if self.spectrogram_on:
            self._update_spectrogram()
        a = self._doc.audio
        if a is None:
            self.waveform.set_audio(None, None)
        else:
            self.waveform.set_audio(a.channel(0) if a.channels == 1 else a.mono().channel(0), a.sample_rate)

    def _end_draft(self) -> None:
        for plot in self.param_plots.values():
            plot.set_draft(False)

    def _on_duration(self, d: float) -> None:
        if d != self._extent:
            self._update_extent()

    def _update_extent(self) -> None:
        d = self._doc.duration
        self._extent = d
        self.track.set_duration(d)
        self.words.set_duration(d)
        for grid in self.frame_grids:
            grid.set_duration(d)
        self._update_bar()
        for p in self._rows:
            p.vb.setLimits(xMin=-0.05 * d, xMax=1.05 * d + 0.5)

    def fit(self) -> None:
        self.wave_plot.setXRange(0, self._doc.duration, padding=0.01)

    def zoom_to(self, start: float, end: float, margin: float = 0.1) -> None:
        """Show start..end with `margin` of its span on each side (at least a few frames)."""
        span = max(end - start, 4.0 / self._doc.settings.fps)
        pad = margin * span
        c = 0.5 * (start + end)
        self.wave_plot.setXRange(c - 0.5 * span - pad, c + 0.5 * span + pad, padding=0)

    def zoom_to_selection(self) -> bool:
        """Zoom to the selected visemes (their phones' spans); False when nothing is selected."""
        keys = [self._doc.track[i] for i in self._sel.indices]
        if not keys:
            return False
        start = min(k.span[0] if k.span else k.time for k in keys)
        end = max(k.span[1] if k.span else k.time for k in keys)
        self.zoom_to(start, end)
        return True

    def ensure_visible(self, t: float) -> None:
        """Scroll (keeping the zoom) so time t is on screen, a margin in from the edge it left by."""
        x0, x1 = self.visible_range()
        span = x1 - x0
        if x0 <= t <= x1:
            return
        start = t - FOLLOW_MARGIN * span if t > x1 else t - (1 - FOLLOW_MARGIN) * span
        self.wave_plot.setXRange(start, start + span, padding=0)

    def set_playing(self, playing: bool) -> None:
        """Playback runs: the view follows the playhead (the view state's follow mode)."""
        self._playing = bool(playing)

    def _follow_during_playback(self, t: float) -> None:
        mode = self._view.follow
        if not self._playing or self._scrubbing or mode == "off":
            return
        x0, x1 = self.visible_range()
        span = x1 - x0
        if mode == "continuous":
            self.wave_plot.setXRange(t - 0.5 * span, t + 0.5 * span, padding=0)
        elif t > x1 or t < x0:
            self.wave_plot.setXRange(t - FOLLOW_MARGIN * span, t + (1 - FOLLOW_MARGIN) * span, padding=0)

    def scroll_by(self, fraction: float) -> None:
        """Scroll time by `fraction` of the visible span (negative: earlier)."""
        x0, x1 = self.visible_range()
        dt = fraction * (x1 - x0)
        self.wave_plot.setXRange(x0 + dt, x1 + dt, padding=0)

    def _update_bar(self) -> None:
        x0, x1 = self.visible_range()
        d = self._doc.duration
        span = max(x1 - x0, 1e-3)
        bar = self.time_bar
        bar.blockSignals(True)
        bar.setRange(int(min(0.0, x0) * SCROLL_STEPS), int(max(0.0, max(d, x1) - span) * SCROLL_STEPS))
        bar.setPageStep(max(1, int(span * SCROLL_STEPS)))
        bar.setSingleStep(max(1, int(span * SCROLL_STEPS / 20)))
        bar.setValue(int(round(x0 * SCROLL_STEPS)))
        bar.blockSignals(False)

    def _bar_moved(self, value: int) -> None:
        x0, x1 = self.visible_range()
        start = value / SCROLL_STEPS
        if abs(start - x0) * SCROLL_STEPS >= 1:
            self.wave_plot.setXRange(start, start + (x1 - x0), padding=0)

    def zoom(self, factor: float) -> None:
        (x0, x1), _ = self.wave_plot.vb.viewRange()
        c = self._playhead.time if x0 <= self._playhead.time <= x1 else 0.5 * (x0 + x1)
        half = 0.5 * (x1 - x0) / factor
        self.wave_plot.setXRange(c - half, c + half, padding=0)

    def _update_targets(self, names=None) -> None:
        targets = self._solution.targets
        by_name = self._solution.relaxed_by_parameter
        n = len(self._doc.track)
        for name in self.visible if names is None else names:
            plot = self.param_plots[name]
            if targets is None or name not in targets.names:
                plot.set_targets(np.zeros(0), np.zeros(0), np.zeros(0), [])
                continue
            times, means, ranges = (a[:n] for a in targets.of(name))
            rel = np.zeros(len(times), bool)
            hit = [i for i in by_name.get(name, ()) if i < len(times)]
            rel[hit] = True
            plot.set_targets(times, means, ranges, rel)

    def _frame_times(self, r) -> np.ndarray:
        """The frame times of a result, one array per grid (the plots compare it by identity)."""
        key = (r.trajectory.shape[0], r.fps)
        if self._times_key != key:
            self._times_key, self._times = key, r.times
        return self._times

    def visible_range(self) -> tuple[float, float]:
        """The time range on screen, in seconds (the shared x axis; the view state's)."""
        return self._view.visible_range

    def _follow_visible_range(self, start: float, end: float) -> None:
        if tuple(self.wave_plot.vb.viewRange()[0]) != (start, end):
            self.wave_plot.setXRange(start, end, padding=0)

    def on_screen(self, name: str) -> bool:
        """Whether the plot of `name` is at least partly inside the visible part of the view (always
        True while the timeline is not shown: nothing is deferred then)."""
        if not self.isVisible():
            return True
        region = self.view.viewport().visibleRegion()
        plot = self.param_plots[name].plot
        return region.intersects(self.view.mapFromScene(plot.sceneBoundingRect()).boundingRect())

    def _update_curves(self) -> None:
        """Redraw what the new result changed, in the plots on screen: a plot's curve only when its
        values differ from what it shows (a window solve changes a few parameters over a few frames),
        its targets only when they differ; plots scrolled out of view are brought up to date when
        they come into view (`_stale`). The y range is fitted only when no gesture is under way."""
        if self._solution.result is None:
            return
        now = [n for n in self.visible if self.on_screen(n)]
        self._stale.update(n for n in self.visible if n not in now)
        self._stale.difference_update(now)
        self._refresh(now)

    def _refresh(self, names) -> None:
        r = self._solution.result
        ov = self._solution.overlay if self._doc.settings.overlay else None
        t = self._frame_times(r)
        draft = self._doc.gesture_active
        for name in names:
            plot = self.param_plots[name]
            plot.set_draft(draft)
            if name in r.parameter_names:
                y = r.curve(name)
                plot.set_curve(t, y)
                if not self._doc.gesture_active and len(y):
                    # the curve may overshoot 0..1: keep all of it in view (not while dragging: no jitter)
                    y_range = (min(-0.12, float(y.min()) - 0.05), max(1.12, float(y.max()) + 0.05))
                    if y_range != plot.y_range:
                        plot.y_range = y_range
                        plot.plot.setYRange(*y_range, padding=0)
            plot.set_overlay(t, ov.curve(name) if ov is not None and name in ov.parameter_names else None)
        self._update_targets(names)

    def flush_stale(self) -> None:
        """Bring the plots that came into view up to date with the result."""
        if not self._stale or self._solution.result is None:
            return
        names = [n for n in self.visible if n in self._stale and self.on_screen(n)]
        if names:
            self._stale.difference_update(names)
            self._refresh(names)

    def moveEvent(self, ev) -> None:  # noqa: N802 - scrolled in its scroll area
        super().moveEvent(ev)
        self.flush_stale()

    def resizeEvent(self, ev) -> None:  # noqa: N802
        super().resizeEvent(ev)
        QTimer.singleShot(0, self, self.flush_stale)  # after the plots are laid out again

    def showEvent(self, ev) -> None:  # noqa: N802
        super().showEvent(ev)
        parent = self.parentWidget()
        if parent is not None and parent is not self._watched:
            parent.installEventFilter(self)  # the scroll area's viewport: its size says what is visible
            self._watched = parent
        QTimer.singleShot(0, self, self.flush_stale)

    def eventFilter(self, obj, ev) -> bool:  # noqa: N802
        """Ctrl+wheel zooms time (pyqtgraph's own wheel zoom); a plain wheel scrolls the plots up and
        down, Shift+wheel (or a sideways wheel) scrolls time."""
        from PySide6.QtCore import QEvent

        if obj is self._watched:
            if ev.type() == QEvent.Type.Resize:
                QTimer.singleShot(0, self, self.flush_stale)
            return False
        if ev.type() == QEvent.Type.Wheel and not ev.modifiers() & Qt.KeyboardModifier.ControlModifier:
            delta = ev.angleDelta()
            if ev.modifiers() & Qt.KeyboardModifier.ShiftModifier or abs(delta.x()) > abs(delta.y()):
                # Shift+wheel (or a sideways wheel): scroll time, a tenth of the view per notch
                steps = (delta.x() or delta.y()) / 120.0
                self.scroll_by(-0.1 * steps)
                return True
            scroll = self.parentWidget().parentWidget() if self.parentWidget() is not None else None
            bar = getattr(scroll, "verticalScrollBar", None)
            if bar is not None:
                bar().setValue(bar().value() - ev.angleDelta().y() // 2)
            return True
        return False

    def _scene_clicked(self, ev) -> None:
        vb = self.wave_plot.vb
        if ev.button() == Qt.MouseButton.LeftButton and vb.sceneBoundingRect().contains(ev.scenePos()):
            self._playhead.set_time(vb.mapSceneToView(ev.scenePos()).x())

    def _playhead_dragged(self, line) -> None:
        if not self._scrubbing:
            self._scrubbing = True
            self.scrub_started.emit()  # first: the player plays a grain for every move that follows
        self._playhead.set_time(line.value())

    def _playhead_released(self, _line) -> None:
        if self._scrubbing:
            self._scrubbing = False
            self.scrub_finished.emit()

    def _follow_playhead(self, t: float) -> None:
        for line in self.playhead_lines:
            line.blockSignals(True)
            line.setValue(t)
            line.blockSignals(False)
        self._follow_during_playback(t)
