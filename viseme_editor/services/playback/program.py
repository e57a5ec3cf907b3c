"""A play request in frames of the device (or of the clip on the wall clock): where it starts, ends
and loops, and what part of the clip frame ``d`` of the request is."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Program"]


@dataclass(frozen=True)
class Program:
    """One play request in frames: from ``start`` to ``end``, then (``loop``) ``loop_start``..``end`` again."""

    start: int
    end: int
    loop_start: int
    loop: bool = False

    def clip_frame(self, d: float) -> tuple[float, bool]:
        """Where ``d`` frames after the start are in the clip, and whether a non-looping request is done."""
        d = max(0.0, d)
        first = self.end - self.start
        if d < first:
            return self.start + d, False
        span = self.end - self.loop_start
        if not self.loop or span <= 0:
            return float(self.end), True
        return self.loop_start + math.fmod(d - first, span), False

    def chunks(self, d: int, n: int) -> list[tuple[int, int]]:
        """(clip frame, count) pieces for frames d .. d+n of the request (fewer at a non-looping end)."""
        out: list[tuple[int, int]] = []
        first = self.end - self.start
        span = self.end - self.loop_start
        while n > 0:
            if d < first:
                c = min(n, first - d)
                out.append((self.start + d, c))
            elif self.loop and span > 0:
                off = (d - first) % span
                c = min(n, span - off)
                out.append((self.loop_start + off, c))
            else:
                break
            d += c
            n -= c
        return out

    def scaled(self, factor: float) -> Program:
        """The same request in frames of another rate (``factor`` = new rate / old rate)."""
        return Program(int(round(self.start * factor)), int(round(self.end * factor)),
                       int(round(self.loop_start * factor)), self.loop)
