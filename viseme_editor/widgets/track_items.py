"""The word row and the viseme track: one light graphics item each, drawing only what is visible.

Labels are drawn in device pixels (so they do not stretch with zoom); marker geometry comes from the
model. The track item edits nothing: it paints the document, the selection and the solution's
relaxed keys, hit-tests keys, and announces what the mouse asks for with signals (pyqtgraph's
InfiniteLine pattern); the TrackController (track_controller.py) turns them into edits.
"""

from __future__ import annotations

import math

import pyqtgraph as pg
from PySide6.QtCore import QLineF, QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QFont, QFontMetrics, QPen, QStaticText, QTransform

NORMAL = QColor(60, 60, 60)
SELECTED = QColor(30, 110, 230)
WARNING = QColor(230, 90, 0)
WORD_FILL = QColor(235, 240, 250)
WORD_EDGE = QColor(150, 165, 190)
HIT_PIXELS = 7


def _font(size: int = 9, bold: bool = False) -> QFont:
    f = QFont()
    f.setPointSize(size)
    f.setBold(bold)
    return f


class _DeviceItem(pg.GraphicsObject):
    """Base: spans [0, duration] x [0, 1]; subclasses paint in device coordinates."""

    def __init__(self) -> None:
        super().__init__()
        self._duration = 1.0

    def set_duration(self, d: float) -> None:
        self.prepareGeometryChange()
        self._duration = max(1e-3, float(d))
        self.update()

    def boundingRect(self) -> QRectF:  # noqa: N802
        return QRectF(0.0, 0.0, self._duration, 1.0)

    def viewRangeChanged(self) -> None:  # noqa: N802
        self.update()

    def _visible(self) -> tuple[float, float]:
        vb = self.getViewBox()
        if vb is None:
            return 0.0, self._duration
        (x0, x1), _ = vb.viewRange()
        return x0, x1


class WordsItem(_DeviceItem):
    """The words as boxes. Signals (what the mouse asks for; the item changes nothing itself):
    drag_started(index, part) with part "body", "start" or "end" (a word, or one of its edges,
    grabbed), dragged(dt from the press, s), drag_finished(), double_clicked(index)."""

    drag_started = Signal(int, str)
    dragged = Signal(float)
    drag_finished = Signal()
    double_clicked = Signal(int)

    def __init__(self, document) -> None:
        super().__init__()
        self._doc = document
        self.font = _font(9)
        self._dragging = False
        self.setAcceptHoverEvents(True)
        document.changed.connect(self._document_changed)
        document.reset.connect(self._document_reset)

    def _document_reset(self) -> None:
        self._dragging = False
        self.update()

    def hit(self, x: float) -> tuple[int, str] | None:
        """(word index, "start" / "end" within HIT_PIXELS of an edge, else "body") at time x."""
        px = self.pixelWidth() or 1e-3
        best = None
        for i, w in enumerate(self._doc.words):
            for part, edge in (("start", w.start), ("end", w.end)):
                d = abs(x - edge)
                if d <= HIT_PIXELS * px and (best is None or d < best[0]):
                    best = (d, i, part)
        if best is not None:
            return best[1], best[2]
        for i, w in enumerate(self._doc.words):
            if w.start <= x <= w.end:
                return i, "body"
        return None

    def hoverEvent(self, ev) -> None:  # noqa: N802 - pyqtgraph hook
        if ev.isExit() or self._dragging:
            return
        hit = self.hit(ev.pos().x())
        if hit is None:
            self.setToolTip("")
            self.setCursor(Qt.CursorShape.ArrowCursor)
            return
        w = self._doc.words[hit[0]]
        fps = self._doc.settings.fps
        self.setToolTip(f"'{w.text}' {w.start:.3f}-{w.end:.3f} s, frames {int(math.floor(w.start * fps + 1e-6))}-"
                        f"{int(math.floor(w.end * fps + 1e-6))}: drag to move it with its phonemes, drag an edge "
                        "to stretch them, double-click to retype the word or its pronunciation")
        self.setCursor(Qt.CursorShape.SizeHorCursor if hit[1] != "body" else Qt.CursorShape.OpenHandCursor)

    def mouseClickEvent(self, ev) -> None:  # noqa: N802
        if ev.button() != Qt.MouseButton.LeftButton or not ev.double():
            return
        hit = self.hit(ev.pos().x())
        if hit is not None:
            ev.accept()
            self.double_clicked.emit(hit[0])

    def mouseDragEvent(self, ev) -> None:  # noqa: N802
        if ev.button() != Qt.MouseButton.LeftButton:
            ev.ignore()
            return
        x_press = ev.buttonDownPos().x()
        if ev.isStart():
            hit = self.hit(x_press)
            if hit is not None:
                self._dragging = True
                self.drag_started.emit(*hit)
        if not self._dragging:
            ev.ignore()  # off the words: the view pans
            return
        ev.accept()
        self.dragged.emit(ev.pos().x() - x_press)
        if ev.isFinish():
            self._dragging = False
            self.drag_finished.emit()

    def _document_changed(self, parts) -> None:
        if "words" in parts:
            self.update()

    def paint(self, p, *args) -> None:
        x0, x1 = self._visible()
        tr = p.transform()
        top, bottom = tr.map(QPointF(0, 1)).y(), tr.map(QPointF(0, 0)).y()
        y0, y1 = min(top, bottom), max(top, bottom)
        p.resetTransform()
        p.setFont(self.font)
        fm = QFontMetrics(self.font)
        for w in self._doc.words:
            if w.end < x0 or w.start > x1:
                continue
            a, b = tr.map(QPointF(w.start, 0)).x(), tr.map(QPointF(w.end, 0)).x()
            rect = QRectF(a, y0 + 2, max(1.0, b - a), y1 - y0 - 4)
            p.setPen(QPen(WORD_EDGE))
            p.setBrush(QBrush(WORD_FILL))
            p.drawRect(rect)
            p.setPen(QPen(NORMAL))
            text = fm.elidedText(w.text, Qt.TextElideMode.ElideRight, int(max(0, rect.width() - 4)))
            p.drawText(rect, Qt.AlignmentFlag.AlignCenter, text)


class VisemeTrackItem(_DeviceItem):
    """All viseme keys: a line and a label each; relaxed keys in the warning colour with a tooltip.

    Signals (what the mouse asks for; the item changes nothing itself):
    key_clicked(index, modifiers), empty_clicked(time, modifiers), insert_requested(time) (a double
    click off the keys), drag_started(index) / dragged(dt from the press, s) / drag_finished() (a key
    dragged), band_selected(start, end) (a drag off the keys, on every move: a rubber band).
    """

    key_clicked = Signal(int, object)
    empty_clicked = Signal(float, object)
    insert_requested = Signal(float)
    drag_started = Signal(int)
    dragged = Signal(float)
    drag_finished = Signal()
    band_selected = Signal(float, float)

    def __init__(self, document, selection, solution) -> None:
        super().__init__()
        self._doc = document
        self._sel = selection
        self._solution = solution
        self.font = _font(9, bold=True)
        self._metrics = QFontMetrics(self.font)
        self._labels: dict[str, tuple] = {}  # label -> (QStaticText, width)
        self._pens = {}  # (colour rgb, selected) -> pen
        for color in (NORMAL, SELECTED, WARNING):
            for thick in (False, True):
                pen = QPen(color)
                pen.setWidthF(3.0 if thick else 1.5)
                self._pens[(color.rgb(), thick)] = pen
        self._painted_relaxed: frozenset[int] = frozenset()  # the relaxed keys the last paint showed
        self._gesture: str | None = None  # the mouse gesture under way: "move", "band" or None
        self._band: tuple[float, float] | None = None  # the band drawn while Shift+dragging
        self.setAcceptHoverEvents(True)
        document.changed.connect(self._document_changed)
        document.reset.connect(self._document_reset)
        selection.changed.connect(self.update)
        solution.result_changed.connect(self._result_changed)

    # ------------------------------------------------------------------ model -> view
    def _document_changed(self, parts) -> None:
        if "track" in parts:
            self.update()

    def _document_reset(self) -> None:
        # a new document mid-gesture (an open, a recovery): the rest of the gesture asks for nothing
        self._gesture = None
        self._band = None
        self.update()

    def _result_changed(self) -> None:
        # the paint shows which keys, not by how much: most results relax no other keys, no repaint
        if frozenset(self._solution.relaxed_keys) != self._painted_relaxed:
            self.update()

    def color_of(self, index: int) -> QColor:
        if index in self._solution.relaxed_keys:
            return WARNING
        if index in self._sel.indices:
            return SELECTED
        return NORMAL

    def tooltip_of(self, index: int) -> str:
        k = self._doc.track[index]
        fps = self._doc.settings.fps
        text = f"{k.label} at {k.time:.3f} s, frame {int(math.floor(k.time * fps + 1e-6))}"
        if k.dominance != 1.0:
            text += f", dominance x{k.dominance:.2f}"
        if k.sigma_scale != 1.0:
            text += f", sigma x{k.sigma_scale:.2f}"
        misses = self._solution.relaxed_keys.get(index)
        if misses:
            lines = [f"{name}: missed by {miss:.3f} (allowed +-{allowed:.3f})" for name, miss, allowed in misses]
            spacetime = self._doc.settings.model == "spacetime"
            text += ("\nThe solver had to relax this viseme:\n" if spacetime
                     else "\nThis model misses this viseme's range:\n") + "\n".join(lines)
        return text

    def paint(self, p, *args) -> None:
        x0, x1 = self._visible()
        tr = p.transform()
        top, bottom = tr.map(QPointF(0, 1)).y(), tr.map(QPointF(0, 0)).y()
        y0, y1 = min(top, bottom), max(top, bottom)
        p.resetTransform()
        if self._band is not None:
            a, b = (tr.map(QPointF(x, 0)).x() for x in self._band)
            p.fillRect(QRectF(min(a, b), y0, abs(b - a), y1 - y0), QColor(30, 110, 230, 40))
        p.setFont(self.font)
        h = self._metrics.height()
        track = self._doc.track
        shown = [i for i, k in enumerate(track) if x0 <= k.time <= x1]
        # one affine map for every key (the item's transform has no shear): x = m11 t + dx
        xs = [tr.m11() * track[i].time + tr.dx() for i in shown]
        selected = set(self._sel.indices)
        relaxed = self._solution.relaxed_keys
        self._painted_relaxed = frozenset(relaxed)
        self._draw_lines(p, shown, xs, selected, y1, min(y1, y0 + 2 * h + 3))
        rows_end = [-1e9, -1e9]
        for i, x in zip(shown, xs):
            label = track[i].label + (" !" if i in relaxed else "")
            text, w = self._label(label)
            row = 0 if x - w / 2 > rows_end[0] + 2 else (1 if x - w / 2 > rows_end[1] + 2 else None)
            if row is None:
                continue
            rows_end[row] = x + w / 2
            ty = y0 + 2 + row * h
            if i in selected:
                p.fillRect(QRectF(x - w / 2 - 2, ty, w + 4, h), QColor(220, 232, 255))
            p.setPen(self._pens[(self.color_of(i).rgb(), False)])
            p.drawStaticText(QPointF(x - w / 2, ty), text)

    def _draw_lines(self, p, shown, xs, selected, y_from: float, y_to: float) -> None:
        """The keys' lines, one drawLines call per pen (a call per key cost ~1 ms a paint)."""
        groups: dict[tuple, list] = {}
        for i, x in zip(shown, xs):
            groups.setdefault((self.color_of(i).rgb(), i in selected), []).append(QLineF(x, y_from, x, y_to))
        for pen_key, lines in groups.items():
            p.setPen(self._pens[pen_key])
            p.drawLines(lines)

    def _label(self, label: str):
        """The label as a cached static text (laid out once) and its width."""
        hit = self._labels.get(label)
        if hit is None:
            text = QStaticText(label)
            text.setTextFormat(Qt.TextFormat.PlainText)
            text.prepare(QTransform(), self.font)
            hit = self._labels[label] = (text, self._metrics.horizontalAdvance(label))
        return hit

    # ------------------------------------------------------------------ hit testing
    def index_at(self, x: float) -> int | None:
        """The key nearest to time x within HIT_PIXELS pixels."""
        px = self.pixelWidth() or 1e-3
        best, dist = None, HIT_PIXELS * px
        for i, k in enumerate(self._doc.track):
            d = abs(k.time - x)
            if d <= dist:
                best, dist = i, d
        return best

    # ------------------------------------------------------------------ mouse -> intent
    def hoverEvent(self, ev) -> None:  # noqa: N802 - pyqtgraph hook
        if ev.isExit():
            self.setToolTip("")
            return
        if self._gesture is not None:
            return  # no tooltip while dragging (pyqtgraph sends hovers with every move)
        i = self.index_at(ev.pos().x())
        self.setToolTip(self.tooltip_of(i) if i is not None else
                        "Viseme track: drag a viseme to move it, double-click to insert, Ctrl+click to add "
                        "to the selection, Shift+click for a range, drag on empty track to select with a band")

    def mouseClickEvent(self, ev) -> None:  # noqa: N802
        if ev.button() != Qt.MouseButton.LeftButton:
            return
        ev.accept()
        x = ev.pos().x()
        i = self.index_at(x)
        if ev.double():
            if i is None:
                self.insert_requested.emit(x)
        elif i is None:
            self.empty_clicked.emit(x, ev.modifiers())
        else:
            self.key_clicked.emit(i, ev.modifiers())

    def mouseDragEvent(self, ev) -> None:  # noqa: N802
        if ev.button() != Qt.MouseButton.LeftButton:
            ev.ignore()
            return
        x_press = ev.buttonDownPos().x()
        if ev.isStart():
            i = self.index_at(x_press)
            if i is None:
                self._gesture = "band"  # a drag off the keys: a rubber band selects a range
            elif i is not None:
                self._gesture = "move"
                self.drag_started.emit(i)
        if self._gesture is None:
            ev.ignore()
            return
        ev.accept()
        x, finish = ev.pos().x(), ev.isFinish()
        if self._gesture == "band":
            self._band = None if finish else (x_press, x)
            self.band_selected.emit(x_press, x)
            self.update()
        else:
            self.dragged.emit(x - x_press)
        if finish:
            gesture, self._gesture = self._gesture, None
            if gesture == "move":
                self.drag_finished.emit()
