"""An animator's own mouth drawings: a folder of images named by shape, as Papagayo-NG's mouth folders.

    folder = MouthFolder.load("mouths/preston_blair")      # AI.png E.png ... MBP.png rest.png
    folder.shape_set                                         # "preston_blair" (or "rhubarb": A.png ... X.png)
    image = folder.frame_image("MBP", 1920, 1080)           # the drawing fitted into a transparent frame
    frames = FolderFrames(folder, ["rest", "MBP", "AI"], fps=24)
    frames.image_at(0.05)                                    # what a preview draws at a time

A set is the Preston Blair ten (AI E O U etc L WQ MBP FV rest) or Rhubarb Lip Sync's A-F with the
extended G H X; file names match case-insensitively, as ``.png``, ``.svg``, ``.jpg`` or ``.jpeg``.
The set is the one the names fit best. Every drawing of the set must be there, except Rhubarb's
extended shapes, which stand in for each other as Rhubarb itself does when they are left out
(G by B, H by C, X by A). Drawings are scaled to fit the frame (aspect kept) and centred. QtGui
(and QtSvg for SVG) only: a QGuiApplication is not needed to read or draw images.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from PySide6.QtCore import QRectF, QSize, Qt
from PySide6.QtGui import QColor, QImage, QPainter

__all__ = ["EXTENSIONS", "SETS", "FolderFrames", "MouthFolder"]

SETS: dict[str, tuple[str, ...]] = {
    "preston_blair": ("AI", "E", "O", "U", "etc", "L", "WQ", "MBP", "FV", "rest"),
    "rhubarb": ("A", "B", "C", "D", "E", "F", "G", "H", "X"),
}
# Rhubarb's extended shapes and the basic shape each falls back to when a set leaves it out.
STAND_INS = {"rhubarb": {"G": "B", "H": "C", "X": "A"}, "preston_blair": {}}
EXTENSIONS = (".png", ".svg", ".jpg", ".jpeg")


@dataclass
class MouthFolder:
    """The drawings of one folder: shape name -> file, and the set they belong to."""

    path: Path
    shape_set: str
    files: dict[str, Path]
    _cache: dict[tuple[str, int, int, int], QImage] = field(default_factory=dict, repr=False)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "MouthFolder":
        """Read a folder; ValueError naming it and the missing drawings when it is not a mouth set."""
        folder = Path(path)
        if not folder.is_dir():
            raise ValueError(f"{folder}: not a folder of mouth drawings")
        found: dict[str, Path] = {}
        for entry in sorted(folder.iterdir()):
            if entry.is_file() and entry.suffix.lower() in EXTENSIONS:
                found.setdefault(entry.stem.lower(), entry)
        best = max(SETS, key=lambda s: (sum(n.lower() in found for n in SETS[s]), s == "preston_blair"))
        files = {n: found[n.lower()] for n in SETS[best] if n.lower() in found}
        for shape, stand_in in STAND_INS[best].items():
            if shape not in files and stand_in in files:
                files[shape] = files[stand_in]
        missing = [n for n in SETS[best] if n not in files]
        if missing:
            raise ValueError(f"{folder}: no drawing for {', '.join(missing)} (the {best} set needs "
                             f"{' '.join(SETS[best])}; files named by shape, {'/'.join(EXTENSIONS)})")
        return cls(folder, best, files)

    @property
    def shapes(self) -> tuple[str, ...]:
        return SETS[self.shape_set]

    def natural_size(self, default: tuple[int, int] = (320, 240)) -> tuple[int, int]:
        """The size the drawings were made at (the rest drawing's), else `default`."""
        from PySide6.QtGui import QImageReader

        size = QImageReader(str(self.files[self.shapes[-1]])).size()
        return (size.width(), size.height()) if size.isValid() and not size.isEmpty() else default

    def drawing(self, shape: str, width: int, height: int) -> QImage:
        """The drawing of ``shape`` scaled to fit width x height (aspect kept), unpadded."""
        key = (shape, int(width), int(height), 0)
        if key not in self._cache:
            self._cache[key] = _read_scaled(self.files[self._name(shape)], int(width), int(height))
        return self._cache[key]

    def frame_image(self, shape: str, width: int, height: int, background: QColor | None = None) -> QImage:
        """A width x height ARGB image: the drawing centred on ``background`` (None: transparent)."""
        colour = QColor(Qt.GlobalColor.transparent) if background is None else QColor(background)
        key = (shape, int(width), int(height), colour.rgba())
        if key not in self._cache:
            image = QImage(int(width), int(height), QImage.Format.Format_ARGB32)
            image.fill(colour)
            painter = QPainter(image)
            try:
                self.paint(painter, QRectF(0, 0, width, height), shape)
            finally:
                painter.end()
            self._cache[key] = image
        return self._cache[key]

    def paint(self, painter: QPainter, rect: QRectF, shape: str) -> None:
        """Draw ``shape`` fitted and centred into ``rect`` (for a preview widget's paintEvent)."""
        drawing = self.drawing(shape, max(1, int(rect.width())), max(1, int(rect.height())))
        x = rect.x() + (rect.width() - drawing.width()) / 2.0
        y = rect.y() + (rect.height() - drawing.height()) / 2.0
        painter.drawImage(QRectF(x, y, drawing.width(), drawing.height()), drawing)

    def _name(self, shape: str) -> str:
        if shape in self.files:
            return shape
        lower = {n.lower(): n for n in self.files}
        if shape.lower() in lower:
            return lower[shape.lower()]
        raise KeyError(f"{self.path}: the {self.shape_set} set has no drawing {shape!r}")


def _read_scaled(path: Path, width: int, height: int) -> QImage:
    if path.suffix.lower() == ".svg":
        return _render_svg(path, width, height)
    image = QImage(str(path))
    if image.isNull():
        raise ValueError(f"{path}: not a readable image")
    scaled = image.scaled(QSize(width, height), Qt.AspectRatioMode.KeepAspectRatio,
                          Qt.TransformationMode.SmoothTransformation)
    return scaled.convertToFormat(QImage.Format.Format_ARGB32)


def _render_svg(path: Path, width: int, height: int) -> QImage:
    from PySide6.QtSvg import QSvgRenderer

    renderer = QSvgRenderer(str(path))
    if not renderer.isValid():
        raise ValueError(f"{path}: not a readable SVG drawing")
    size = renderer.defaultSize()
    if size.isEmpty():
        size = QSize(width, height)
    size.scale(QSize(width, height), Qt.AspectRatioMode.KeepAspectRatio)
    image = QImage(max(1, size.width()), max(1, size.height()), QImage.Format.Format_ARGB32)
    image.fill(Qt.GlobalColor.transparent)
    painter = QPainter(image)
    try:
        renderer.render(painter, QRectF(0, 0, image.width(), image.height()))
    finally:
        painter.end()
    return image


@dataclass(frozen=True)
class FolderFrames:
    """The drawing per frame (frame k at k / fps) of a folder: what the PNG sequence and a preview show.

    ``shapes``: one shape name per frame, e.g. ``cues_to_frames(nearest_shapes(data, folder.shape_set))``."""

    folder: MouthFolder
    shapes: Sequence[str]
    fps: float

    def shape_at(self, t: float) -> str:
        """The drawing shown at time t: the frame's, held until the next frame (clamped to the clip)."""
        if not self.shapes:
            return SETS[self.folder.shape_set][-1]
        k = int(t * self.fps + 1e-9) if t == t else 0
        return self.shapes[min(max(k, 0), len(self.shapes) - 1)]

    def image_at(self, t: float, width: int = 320, height: int = 240, background: QColor | None = None) -> QImage:
        return self.folder.frame_image(self.shape_at(t), width, height, background)
