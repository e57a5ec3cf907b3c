"""Draw the bundled mouth sets (resources/mouths/preston_blair, resources/mouths/rhubarb) with QPainter.

    QT_QPA_PLATFORM=offscreen python tests/scripts/draw_mouths.py [OUTDIR]

Flat cartoon mouths on a transparent 400 x 300 canvas, one PNG per shape, named as Papagayo-NG's
mouth folders (Preston Blair) and as Rhubarb Lip Sync's shapes (A-H, X). Each drawing is a few
numbers (:data:`SPECS`): the opening's half-width and its height above and below the lips' meeting
line, how round it is, which teeth show, the tongue, and the closed and lip-tuck variants.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QGuiApplication, QImage, QPainter, QPainterPath, QPen

ROOT = Path(__file__).resolve().parents[2]
WIDTH, HEIGHT = 400, 300
CX, CY = WIDTH / 2, HEIGHT / 2 - 10
LIP = QColor("#c2495b")
LINE = QColor("#4a1620")
CAVITY = QColor("#3a0d14")
TEETH = QColor("#fbf8ee")
TONGUE = QColor("#e07a86")


@dataclass(frozen=True)
class Spec:
    half_width: float = 100.0
    top: float = 30.0          # opening above the meeting line
    bottom: float = 40.0       # opening below it
    round: float = 0.2         # 0: almond, 1: an O
    upper_teeth: float = 0.0   # height of the upper teeth shown
    lower_teeth: float = 0.0
    tongue: float = 0.0        # 0 none, >0 the tongue's height at the floor of the mouth
    tongue_up: bool = False    # the tip raised to the upper teeth (L)
    closed: str = ""           # "pressed" (M B P) or "relaxed" (rest)
    tuck: bool = False         # the lower lip under the upper teeth (F V)


SPECS: dict[str, dict[str, Spec]] = {
    "preston_blair": {
        "AI": Spec(115, 40, 90, 0.35, upper_teeth=16, lower_teeth=10, tongue=26),
        "E": Spec(125, 24, 42, 0.1, upper_teeth=18, lower_teeth=14),
        "O": Spec(70, 55, 65, 1.0, upper_teeth=10, tongue=18),
        "U": Spec(42, 26, 30, 1.0, tongue=8),
        "etc": Spec(108, 14, 22, 0.05, upper_teeth=14, lower_teeth=14),
        "L": Spec(100, 34, 52, 0.3, upper_teeth=14, lower_teeth=8, tongue=30, tongue_up=True),
        "WQ": Spec(34, 17, 20, 1.0),
        "MBP": Spec(96, closed="pressed"),
        "FV": Spec(104, 20, 10, 0.1, upper_teeth=18, tuck=True),
        "rest": Spec(88, closed="relaxed"),
    },
}
PB = SPECS["preston_blair"]
SPECS["rhubarb"] = {"A": PB["MBP"], "B": Spec(110, 12, 18, 0.05, upper_teeth=12, lower_teeth=12),
                    "C": PB["E"], "D": PB["AI"], "E": Spec(80, 40, 52, 0.7, upper_teeth=10, tongue=14),
                    "F": PB["U"], "G": PB["FV"], "H": PB["L"], "X": PB["rest"]}


def opening(s: Spec) -> QPainterPath:
    """The opening: corners at the meeting line, cubic arcs above and below."""
    w = s.half_width
    if s.round >= 0.9:  # an O: an ellipse
        path = QPainterPath()
        path.addEllipse(QRectF(CX - w, CY - s.top, 2 * w, s.top + s.bottom))
        return path
    lift = s.round * 0.55  # how far the arc's handles sit from the corners (rounder = more)
    path = QPainterPath(QPointF(CX - w, CY))
    path.cubicTo(QPointF(CX - w * (0.55 - lift * 0.4), CY - s.top * (0.2 + 1.1 * lift + 0.3)),
                 QPointF(CX - w * 0.45, CY - s.top * 1.33), QPointF(CX, CY - s.top * 1.33))
    path.cubicTo(QPointF(CX + w * 0.45, CY - s.top * 1.33),
                 QPointF(CX + w * (0.55 - lift * 0.4), CY - s.top * (0.2 + 1.1 * lift + 0.3)), QPointF(CX + w, CY))
    path.cubicTo(QPointF(CX + w * (0.55 - lift * 0.4), CY + s.bottom * (0.2 + 1.1 * lift + 0.3)),
                 QPointF(CX + w * 0.45, CY + s.bottom * 1.33), QPointF(CX, CY + s.bottom * 1.33))
    path.cubicTo(QPointF(CX - w * 0.45, CY + s.bottom * 1.33),
                 QPointF(CX - w * (0.55 - lift * 0.4), CY + s.bottom * (0.2 + 1.1 * lift + 0.3)), QPointF(CX - w, CY))
    path.closeSubpath()
    return path


def draw_open(p: QPainter, s: Spec) -> None:
    hole = opening(s)
    box = hole.boundingRect()
    lip_pen = QPen(LIP, 20 + 8 * s.round, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap, Qt.PenJoinStyle.RoundJoin)
    p.setPen(lip_pen)
    p.setBrush(CAVITY)
    p.drawPath(hole)
    p.save()
    p.setClipPath(hole)
    p.setPen(Qt.PenStyle.NoPen)
    if s.tongue:
        p.setBrush(TONGUE)
        if s.tongue_up:
            tip = QPainterPath(QPointF(CX - 40, box.bottom()))
            tip.cubicTo(QPointF(CX - 30, CY), QPointF(CX - 12, box.top() + s.upper_teeth),
                        QPointF(CX, box.top() + s.upper_teeth))
            tip.cubicTo(QPointF(CX + 12, box.top() + s.upper_teeth), QPointF(CX + 30, CY),
                        QPointF(CX + 40, box.bottom()))
            p.drawPath(tip)
        else:
            p.drawEllipse(QRectF(CX - box.width() * 0.35, box.bottom() - s.tongue, box.width() * 0.7, s.tongue * 2))
    p.setBrush(TEETH)
    if s.upper_teeth:
        p.drawRoundedRect(QRectF(box.left(), box.top() - 10, box.width(), s.upper_teeth + 10), 6, 6)
    if s.lower_teeth:
        p.drawRoundedRect(QRectF(box.left(), box.bottom() - s.lower_teeth, box.width(), s.lower_teeth + 10), 6, 6)
    p.restore()
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.setPen(QPen(LINE, 3))
    outer = QPainterPath(hole)
    p.drawPath(outer)
    if s.tuck:  # the lower lip drawn up under the upper teeth
        p.setPen(QPen(LINE, 3))
        p.setBrush(LIP)
        lip = QPainterPath(QPointF(CX - s.half_width * 0.8, CY + 4))
        lip.cubicTo(QPointF(CX - 30, CY - 8), QPointF(CX + 30, CY - 8), QPointF(CX + s.half_width * 0.8, CY + 4))
        lip.cubicTo(QPointF(CX + 40, CY + 36), QPointF(CX - 40, CY + 36), QPointF(CX - s.half_width * 0.8, CY + 4))
        p.drawPath(lip)
        p.setBrush(TEETH)
        p.drawRoundedRect(QRectF(CX - s.half_width * 0.55, CY - 22, s.half_width * 1.1, 20), 5, 5)


def draw_closed(p: QPainter, s: Spec) -> None:
    w = s.half_width
    pressed = s.closed == "pressed"
    thick = 16 if pressed else 22
    lips = QPainterPath(QPointF(CX - w, CY))
    lips.cubicTo(QPointF(CX - w * 0.5, CY - thick * 1.6), QPointF(CX + w * 0.5, CY - thick * 1.6), QPointF(CX + w, CY))
    lips.cubicTo(QPointF(CX + w * 0.5, CY + thick * 1.8), QPointF(CX - w * 0.5, CY + thick * 1.8), QPointF(CX - w, CY))
    p.setPen(QPen(LINE, 3))
    p.setBrush(LIP)
    p.drawPath(lips)
    seam = QPainterPath(QPointF(CX - w, CY))
    dip = 6 if pressed else -4  # pressed lips bunch at the middle; relaxed ones rest in a slight smile
    seam.cubicTo(QPointF(CX - w * 0.4, CY + dip), QPointF(CX + w * 0.4, CY + dip), QPointF(CX + w, CY))
    p.setPen(QPen(LINE, 5 if pressed else 3, Qt.PenStyle.SolidLine, Qt.PenCapStyle.RoundCap))
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.drawPath(seam)
    if pressed:  # the corners tucked in
        for x in (CX - w, CX + w):
            p.drawLine(QPointF(x, CY - 8), QPointF(x, CY + 8))


def draw(spec: Spec) -> QImage:
    image = QImage(WIDTH, HEIGHT, QImage.Format.Format_ARGB32)
    image.fill(Qt.GlobalColor.transparent)
    p = QPainter(image)
    p.setRenderHint(QPainter.RenderHint.Antialiasing, True)
    try:
        (draw_closed if spec.closed else draw_open)(p, spec)
    finally:
        p.end()
    return image


def main(argv: list[str]) -> int:
    _app = QGuiApplication.instance() or QGuiApplication([])
    out = Path(argv[0]) if argv else ROOT / "resources" / "mouths"
    for set_name, shapes in SPECS.items():
        folder = out / set_name
        folder.mkdir(parents=True, exist_ok=True)
        for name, spec in shapes.items():
            if not draw(spec).save(str(folder / f"{name}.png"), "PNG"):
                raise OSError(f"{folder / name}.png: could not be written")
        print(f"{folder}: {len(shapes)} drawings")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
