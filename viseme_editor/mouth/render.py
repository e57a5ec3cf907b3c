"""Drawing a :class:`~viseme_editor.mouth.pose.MouthPose` with QPainter (QtGui only, no widgets).

    paths = MouthPaths(pose)              # QPainterPaths built once per pose
    paint_mouth(painter, paths, rect, label="AA")
    image = render_image(pose, 320, 240, label="AA")   # a QImage (needs a QGuiApplication for text)

Painter's order, with no clipping (clip paths are the slow part of the raster engine): the dark
cavity (the whole outer lip contour); the lower teeth and the tongue; the lower lip over them; the
upper teeth (so with the lower lip tucked they are drawn over it: F V); then the skin, as the view
rect minus the outer lip contour (even-odd fill), which hides whatever lies outside the lips; the
upper lip over the upper teeth; the line where the lips meet; the chin line; the label.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QFont, QImage, QPainter, QPainterPath, QPen, QPolygonF, QTransform

from .pose import MouthPose, view_box

__all__ = ["MouthPaths", "paint_mouth", "render_image", "COLOURS"]

COLOURS = {
    "skin": QColor("#e9bf9f"),
    "chin": QColor("#c99a7c"),
    "cavity": QColor("#3b0f16"),
    "teeth": QColor("#f6f2e6"),
    "teeth_line": QColor("#cfc6b0"),
    "tongue": QColor("#cf6470"),
    "lip": QColor("#b8525f"),
    "lip_line": QColor("#7d2f3a"),
    "label": QColor("#3a2a22"),
}


def _path(points, closed: bool = True) -> QPainterPath:
    return _poly_path([QPointF(x, y) for x, y in np.asarray(points, dtype=float).tolist()], closed)


def _poly_path(qpoints, closed: bool = True) -> QPainterPath:
    poly = QPolygonF(qpoints)
    path = QPainterPath()
    path.addPolygon(poly)
    if closed:
        path.closeSubpath()
    return path


class MouthPaths:
    """The QPainterPaths of one pose, in mouth units (build once, paint many times)."""

    __slots__ = ("pose", "outer", "upper_lip", "lower_lip", "upper_teeth", "lower_teeth", "tongue", "jaw", "skin",
                 "closed_line", "upper_lines", "lower_lines")

    def __init__(self, pose: MouthPose) -> None:
        self.pose = pose
        # one QPointF per edge sample, shared by the lip paths (building QPointFs is the costly part)
        xs = pose.xs.tolist()
        uo = [QPointF(x, y) for x, y in zip(xs, pose.upper_outer_y.tolist())]
        ui = [QPointF(x, y) for x, y in zip(xs, pose.upper_inner_y.tolist())]
        li = [QPointF(x, y) for x, y in zip(xs, pose.lower_inner_y.tolist())]
        lo = [QPointF(x, y) for x, y in zip(xs, pose.lower_outer_y.tolist())]
        self.outer = _poly_path(uo + lo[-2:0:-1])
        self.upper_lip = _poly_path(uo + ui[-2:0:-1])
        self.lower_lip = _poly_path(li + lo[-2:0:-1])
        self.upper_teeth = _path(pose.upper_teeth)
        self.lower_teeth = _path(pose.lower_teeth)
        self.tongue = _path(pose.tongue)
        self.jaw = _path(pose.jaw, closed=False)
        # the skin ring only needs to cover what the teeth and the tongue could show outside the lips
        stuff = np.vstack([pose.upper_teeth, pose.lower_teeth, pose.tongue, pose.outer])
        x0, y0 = stuff.min(axis=0) - 0.02
        x1, y1 = stuff.max(axis=0) + 0.02
        skin = QPainterPath()
        skin.setFillRule(Qt.FillRule.OddEvenFill)
        skin.addRect(QRectF(float(x0), float(y0), float(x1 - x0), float(y1 - y0)))
        skin.addPath(self.outer)
        self.skin = skin
        self.closed_line = _poly_path(ui, closed=False)
        # gaps between the incisors (short vertical strokes inside the teeth)
        upper = QPainterPath()
        for x in (-0.25, 0.0, 0.25):
            upper.moveTo(x, -0.30)
            upper.lineTo(x, -0.005)
        lower = QPainterPath()
        top_lt = float(pose.lower_teeth[:, 1].min())
        for x in (-0.22, 0.0, 0.22):
            lower.moveTo(x, top_lt + 0.005)
            lower.lineTo(x, top_lt + 0.25)
        self.upper_lines = upper
        self.lower_lines = lower


def _transform(rect: QRectF) -> QTransform:
    left, top, width, height = view_box()
    scale = min(rect.width() / width, rect.height() / height)
    cx = rect.x() + rect.width() / 2.0
    cy = rect.y() + rect.height() / 2.0
    t = QTransform()
    t.translate(cx, cy)
    t.scale(scale, scale)
    t.translate(-(left + width / 2.0), -(top + height / 2.0))
    return t


def paint_mouth(painter: QPainter, paths: MouthPaths | MouthPose, rect: QRectF, label: str | None = None,
                background: bool = True) -> None:
    """Paint a pose (or its prepared paths) into ``rect`` of ``painter``, keeping the aspect ratio.

    The skin fills ``rect`` and then, inside the view box, everything outside the lips (one
    even-odd fill); ``background=False`` leaves both out (for drawing over an existing face).
    """
    if isinstance(paths, MouthPose):
        paths = MouthPaths(paths)
    c = COLOURS
    painter.save()
    painter.setRenderHint(QPainter.RenderHint.Antialiasing, True)
    t = _transform(rect)
    scale = t.m11()
    if background:
        painter.fillRect(rect, c["skin"])
    painter.setTransform(t, True)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(c["cavity"])
    painter.drawPath(paths.outer)
    painter.setBrush(c["teeth"])
    painter.drawPath(paths.lower_teeth)
    painter.setPen(QPen(c["teeth_line"], 1.0 / scale))
    painter.drawPath(paths.lower_lines)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(c["tongue"])
    painter.drawPath(paths.tongue)
    thin = QPen(c["lip_line"], 1.2 / scale)
    painter.setPen(thin)
    painter.setBrush(c["lip"])
    painter.drawPath(paths.lower_lip)
    painter.setPen(QPen(c["teeth_line"], 1.0 / scale))
    painter.setBrush(c["teeth"])
    painter.drawPath(paths.upper_teeth)
    painter.drawPath(paths.upper_lines)
    painter.setPen(Qt.PenStyle.NoPen)
    if background:
        painter.setBrush(c["skin"])
        painter.drawPath(paths.skin)
    painter.setPen(thin)
    painter.setBrush(c["lip"])
    painter.drawPath(paths.upper_lip)
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.drawPath(paths.closed_line)
    painter.setPen(QPen(c["chin"], 2.0 / scale))
    painter.drawPath(paths.jaw)
    painter.restore()

    if label:
        _paint_label(painter, rect, label)


def _paint_label(painter: QPainter, rect: QRectF, label: str) -> None:
    painter.save()
    painter.setPen(COLOURS["label"])
    font = QFont(painter.font())
    font.setPixelSize(max(10, int(rect.height() * 0.09)))
    font.setBold(True)
    painter.setFont(font)
    painter.drawText(rect.adjusted(8, 6, -8, -6), int(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop), label)
    painter.restore()


def render_image(pose: MouthPose | MouthPaths, width: int = 320, height: int = 240, label: str | None = None,
                 transparent: bool = False) -> QImage:
    """A new ARGB32 image of the pose (a QGuiApplication must exist when a label is drawn).

    ``transparent``: only the mouth is drawn (the lips and what shows between them) on a transparent
    background, for compositing over a character; otherwise the mouth sits on skin."""
    image = QImage(int(width), int(height), QImage.Format.Format_ARGB32_Premultiplied)
    image.fill(COLOURS["skin"])
    painter = QPainter(image)
    try:
        rect = QRectF(0, 0, width, height)
        paint_mouth(painter, pose, rect, label=None if transparent else label)
        if transparent:
            _clear_outside_lips(painter, pose if isinstance(pose, MouthPaths) else MouthPaths(pose), rect)
            if label:
                _paint_label(painter, rect, label)
    finally:
        painter.end()
    return image


def _clear_outside_lips(painter: QPainter, paths: MouthPaths, rect: QRectF) -> None:
    """Make everything outside the outer lip contour transparent, then redraw the contour's line."""
    t = _transform(rect)
    inverse, _ = t.inverted()
    outside = QPainterPath()
    outside.setFillRule(Qt.FillRule.OddEvenFill)
    outside.addRect(inverse.mapRect(rect.adjusted(-2, -2, 2, 2)))
    outside.addPath(paths.outer)
    painter.save()
    painter.setRenderHint(QPainter.RenderHint.Antialiasing, True)
    painter.setTransform(t)
    painter.setCompositionMode(QPainter.CompositionMode.CompositionMode_Clear)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(QColor(0, 0, 0, 255))
    painter.drawPath(outside)
    painter.setCompositionMode(QPainter.CompositionMode.CompositionMode_SourceOver)
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.setPen(QPen(COLOURS["lip_line"], 1.2 / t.m11()))
    painter.drawPath(paths.outer)
    painter.restore()
