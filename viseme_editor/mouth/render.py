"""Drawing a :class:`~viseme_editor.mouth.pose.MouthPose` with QPainter (QtGui only, no widgets).

    paths = MouthPaths(pose)              # QPainterPaths built once per pose
    paint_mouth(painter, paths, rect, label="AA")
    image = render_image(pose, 320, 240, label="AA")   # a QImage (needs a QGuiApplication for text)

Layer order (what makes the shapes read as a mouth): skin and chin line; the dark cavity (the inner
contour); the lower teeth and the tongue, clipped to the cavity; the lower lip; the upper teeth,
clipped to the region below the upper lip's inner edge (so with the lower lip tucked they are drawn
over it: F V); the upper lip.
"""

from __future__ import annotations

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
    poly = QPolygonF([QPointF(float(x), float(y)) for x, y in points])
    path = QPainterPath()
    path.addPolygon(poly)
    if closed:
        path.closeSubpath()
    return path


class MouthPaths:
    """The QPainterPaths of one pose, in mouth units (build once, paint many times)."""

    __slots__ = ("pose", "upper_lip", "lower_lip", "inner", "upper_teeth", "lower_teeth", "tongue", "jaw",
                 "below_upper", "closed_line", "upper_lines", "lower_lines")

    def __init__(self, pose: MouthPose) -> None:
        self.pose = pose
        self.upper_lip = _path(pose.upper_lip)
        self.lower_lip = _path(pose.lower_lip)
        self.inner = _path(pose.inner)
        self.upper_teeth = _path(pose.upper_teeth)
        self.lower_teeth = _path(pose.lower_teeth)
        self.tongue = _path(pose.tongue)
        self.jaw = _path(pose.jaw, closed=False)
        # the region below the upper lip's inner edge and above the lower lip's outer edge
        below = list(zip(pose.xs, pose.upper_inner_y)) + list(zip(pose.xs[::-1], pose.lower_outer_y[::-1]))
        self.below_upper = _path(below)
        self.closed_line = _path(zip(pose.xs, pose.upper_inner_y), closed=False)
        # gaps between the incisors (short vertical strokes)
        upper = QPainterPath()
        for x in (-0.25, 0.0, 0.25):
            upper.moveTo(x, -0.30)
            upper.lineTo(x, -0.005)
        lower = QPainterPath()
        top = float(pose.lower_teeth[:, 1].min())
        for x in (-0.22, 0.0, 0.22):
            lower.moveTo(x, top + 0.005)
            lower.lineTo(x, top + 0.25)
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
    """Paint a pose (or its prepared paths) into ``rect`` of ``painter``, keeping the aspect ratio."""
    if isinstance(paths, MouthPose):
        paths = MouthPaths(paths)
    c = COLOURS
    painter.save()
    painter.setRenderHint(QPainter.RenderHint.Antialiasing, True)
    if background:
        painter.fillRect(rect, c["skin"])
    t = _transform(rect)
    painter.setTransform(t, True)
    scale = t.m11()
    thin = QPen(c["lip_line"], 1.2 / scale)
    painter.setPen(QPen(c["chin"], 2.0 / scale))
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.drawPath(paths.jaw)

    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(QBrush(c["cavity"]))
    painter.drawPath(paths.inner)
    painter.save()
    painter.setClipPath(paths.inner)
    painter.setBrush(QBrush(c["teeth"]))
    painter.drawPath(paths.lower_teeth)
    painter.setPen(QPen(c["teeth_line"], 1.0 / scale))
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.drawPath(paths.lower_lines)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(QBrush(c["tongue"]))
    painter.drawPath(paths.tongue)
    painter.restore()

    painter.setPen(thin)
    painter.setBrush(QBrush(c["lip"]))
    painter.drawPath(paths.lower_lip)

    painter.save()
    painter.setClipPath(paths.below_upper)
    painter.setPen(QPen(c["teeth_line"], 1.0 / scale))
    painter.setBrush(QBrush(c["teeth"]))
    painter.drawPath(paths.upper_teeth)
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.setClipPath(paths.upper_teeth, Qt.ClipOperation.IntersectClip)
    painter.drawPath(paths.upper_lines)
    painter.restore()

    painter.setPen(thin)
    painter.setBrush(QBrush(c["lip"]))
    painter.drawPath(paths.upper_lip)
    painter.setBrush(Qt.BrushStyle.NoBrush)
    painter.drawPath(paths.closed_line)
    painter.restore()

    if label:
        painter.save()
        painter.setPen(c["label"])
        font = QFont(painter.font())
        font.setPixelSize(max(10, int(rect.height() * 0.09)))
        font.setBold(True)
        painter.setFont(font)
        painter.drawText(rect.adjusted(8, 6, -8, -6), int(Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop), label)
        painter.restore()


def render_image(pose: MouthPose | MouthPaths, width: int = 320, height: int = 240, label: str | None = None) -> QImage:
    """A new ARGB32 image of the pose (a QGuiApplication must exist when a label is drawn)."""
    image = QImage(int(width), int(height), QImage.Format.Format_ARGB32_Premultiplied)
    image.fill(COLOURS["skin"])
    painter = QPainter(image)
    try:
        paint_mouth(painter, pose, QRectF(0, 0, width, height), label=label)
    finally:
        painter.end()
    return image
