"""Export the 2D mouth as a PNG image sequence at the project frame rate (for 2D animators).

    from viseme_editor.mouth.png_sequence import export_png_sequence
    paths = export_png_sequence(track, "out/", fps=24, size=(480, 360))
    # out/mouth_00000.png ... one image per frame k at time k / fps, from 0 to the track's end

Frame k shows ``track.pose_at(k / fps)`` (the solver's own sampling of the curves, so at the
solve's frame rate each image is exactly one row of the trajectory). Needs a QGuiApplication (or
QApplication) when labels are drawn (fonts); the images are painted on QImage, no window is shown.
Files are written under temporary names and renamed, so a failed export never leaves a half-written
image under a final name. Raises ``OSError`` / ``ValueError`` with the path or argument named.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Callable

__all__ = ["export_png_sequence", "frame_times"]


def frame_times(duration: float, fps: float, start: float = 0.0) -> list[float]:
    """k / fps for every frame from ``start`` to ``duration`` inclusive (within a microsecond)."""
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    first = int(math.ceil(start * fps - 1e-6))
    last = int(math.floor(duration * fps + 1e-6))
    return [k / fps for k in range(max(0, first), last + 1)]


def export_png_sequence(track, directory: str | os.PathLike[str], fps: float | None = None,
                        size: tuple[int, int] = (320, 240), *, prefix: str = "mouth_", show_label: bool = False,
                        start: float = 0.0, end: float | None = None,
                        progress: Callable[[int, int], bool | None] | None = None) -> list[Path]:
    """Write one PNG per frame; returns the paths in order.

    ``track``: a :class:`viseme_editor.mouth.MouthTrack`. ``fps``: the project frame rate (default:
    the track's). ``progress(done, total)`` is called after each image; returning False stops.
    """
    from PySide6.QtGui import QGuiApplication

    from viseme_editor.mouth.render import render_image

    fps = float(track.fps if fps is None else fps)
    width, height = (int(size[0]), int(size[1]))
    if width <= 0 or height <= 0:
        raise ValueError(f"size must be two positive integers, got {size!r}")
    if show_label and QGuiApplication.instance() is None:
        raise RuntimeError("export_png_sequence(show_label=True) needs a QGuiApplication for fonts")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    times = frame_times(track.duration if end is None else min(end, track.duration), fps, start)
    digits = max(5, len(str(len(times))))
    paths: list[Path] = []
    for i, t in enumerate(times):
        k = int(round(t * fps))
        path = out / f"{prefix}{k:0{digits}d}.png"
        tmp = out / f".{prefix}{k:0{digits}d}.tmp.png"
        image = render_image(track.pose_at(t), width, height, track.label_at(t) if show_label else None)
        if not image.save(str(tmp), "PNG"):
            raise OSError(f"{tmp}: the image could not be written")
        os.replace(tmp, path)
        paths.append(path)
        if progress is not None and progress(i + 1, len(times)) is False:
            break
    return paths
