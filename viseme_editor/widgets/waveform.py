"""Waveform: a min/max pyramid (pure numpy) and a graphics item that draws only the visible range.

The pyramid keeps, for blocks of 16, 32, 64 ... samples, each block's min and max. Painting picks
the coarsest level finer than one pixel, cuts out the visible blocks (clip-to-view), reduces them to
one min/max pair per pixel column and draws vertical segments: the cost per paint is O(width), not
O(samples), so a 10-minute 48 kHz file pans and zooms like a short one.
"""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QRectF
from PySide6.QtGui import QColor, QPen

BASE_BLOCK = 16


class MinMaxPyramid:
    def __init__(self, samples: np.ndarray, rate: int) -> None:
        x = np.ascontiguousarray(samples, dtype=np.float32).reshape(-1)
        self.raw = x
        self.rate = int(rate)
        self.levels: list[tuple[int, np.ndarray, np.ndarray]] = []
        n = len(x)
        if n < BASE_BLOCK:
            return
        m = n // BASE_BLOCK * BASE_BLOCK
        # pairwise halving of strided views is ~5x faster than reshape(-1, 16).min(axis=1)
        lo, hi = np.minimum(x[0:m:2], x[1:m:2]), np.maximum(x[0:m:2], x[1:m:2])
        for _ in range(BASE_BLOCK.bit_length() - 2):
            lo, hi = np.minimum(lo[0::2], lo[1::2]), np.maximum(hi[0::2], hi[1::2])
        if m < n:
            lo = np.append(lo, x[m:].min())
            hi = np.append(hi, x[m:].max())
        block = BASE_BLOCK
        while True:
            self.levels.append((block, lo, hi))
            if len(lo) < 2:
                break
            k = len(lo) // 2 * 2
            nlo = np.minimum(lo[:k:2], lo[1:k:2])
            nhi = np.maximum(hi[:k:2], hi[1:k:2])
            if k < len(lo):
                nlo = np.append(nlo, lo[-1])
                nhi = np.append(nhi, hi[-1])
            lo, hi, block = nlo, nhi, block * 2

    @property
    def duration(self) -> float:
        return len(self.raw) / self.rate

    def envelope(self, t0: float, t1: float, columns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(times, lows, highs, is_line) of [t0, t1] at about `columns` points; is_line: raw samples (zoomed in)."""
        n = len(self.raw)
        columns = max(1, int(columns))
        i0 = max(0, int(np.floor(t0 * self.rate)))
        i1 = min(n, int(np.ceil(t1 * self.rate)) + 1)
        if i1 - i0 < 2:
            e = np.zeros(0)
            return e, e, e, True
        spp = (i1 - i0) / columns
        if spp <= 2 or not self.levels:
            t = np.arange(i0, i1) / self.rate
            y = self.raw[i0:i1]
            return t, y, y, True
        block, lo, hi = self.levels[0]
        for b, l_, h_ in self.levels:
            if b <= spp:
                block, lo, hi = b, l_, h_
            else:
                break
        b0, b1 = i0 // block, min(len(lo), i1 // block + 1)
        lo, hi = lo[b0:b1], hi[b0:b1]
        per = max(1, len(lo) // columns)
        if per > 1:
            edges = np.arange(0, len(lo), per)
            lo = np.minimum.reduceat(lo, edges)
            hi = np.maximum.reduceat(hi, edges)
            starts = b0 + edges
        else:
            starts = b0 + np.arange(len(lo))
        t = (starts * block + 0.5 * block * per) / self.rate
        return t, lo, hi, False


class WaveformItem(pg.GraphicsObject):
    """Draws a MinMaxPyramid in its ViewBox's visible range. y in [-1, 1]."""

    def __init__(self) -> None:
        super().__init__()
        self.pyramid: MinMaxPyramid | None = None
        self.pen = QPen(QColor(70, 130, 180))
        self.pen.setCosmetic(True)
        self.painted = 0  # paint count (first-paint benchmark, tests)
        self._vb_connected = None

    def set_audio(self, samples: np.ndarray | None, rate: int | None) -> None:
        self.prepareGeometryChange()
        self.pyramid = None if samples is None else MinMaxPyramid(samples, rate)
        self.update()

    def boundingRect(self) -> QRectF:  # noqa: N802
        d = self.pyramid.duration if self.pyramid is not None else 1.0
        return QRectF(0.0, -1.0, max(d, 1e-3), 2.0)

    def viewRangeChanged(self) -> None:  # noqa: N802 - pyqtgraph hook
        self.update()

    def paint(self, p, *args) -> None:
        self.painted += 1
        if self.pyramid is None:
            return
        vb = self.getViewBox()
        if vb is None:
            return
        (x0, x1), _ = vb.viewRange()
        width = max(1, int(vb.width()))
        t, lo, hi, line = self.pyramid.envelope(max(0.0, x0), min(self.pyramid.duration, x1), width)
        if len(t) == 0:
            return
        p.setPen(self.pen)
        if line:
            path = pg.arrayToQPath(t, lo.astype(float), connect="all")
        else:
            xs = np.repeat(t, 2)
            ys = np.empty(2 * len(t))
            ys[0::2], ys[1::2] = lo, hi
            path = pg.arrayToQPath(xs, ys, connect="pairs")
        p.drawPath(path)

