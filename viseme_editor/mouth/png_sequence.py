"""Export the 2D mouth as a PNG image sequence at the project frame rate (for 2D animators).

    from viseme_editor.mouth.png_sequence import export_png_sequence, export_folder_sequence
    paths = export_png_sequence(track, "out/", fps=24, size=(480, 360))
    # out/mouth_00000.png ... one image per frame k at time k / fps, from 0 to the track's end
    paths = export_png_sequence(track, "out/", size=(1920, 1080), transparent=True)   # the mouth alone
    paths = export_folder_sequence(FolderFrames(folder, shapes, fps), "out/", size=(1920, 1080))
    # the animator's drawings (viseme_editor.mouth.folder), one per frame, on transparency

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

__all__ = ["export_folder_sequence", "export_png_sequence", "frame_times", "parse_size"]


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
                        progress: Callable[[int, int], bool | None] | None = None,
                        transparent: bool = False) -> list[Path]:
    """Write one PNG per frame; returns the paths in order.

    ``track``: a :class:`viseme_editor.mouth.MouthTrack`. ``fps``: the project frame rate (default:
    the track's). ``progress(done, total)`` is called after each image; returning False stops.
    ``transparent``: the mouth alone on a transparent background (else on skin).
    """
    from PySide6.QtGui import QGuiApplication

    from viseme_editor.mouth.render import render_image

    fps = float(track.fps if fps is None else fps)
    width, height = _size(size)
    if show_label and QGuiApplication.instance() is None:
        raise RuntimeError("export_png_sequence(show_label=True) needs a QGuiApplication for fonts")
    times = frame_times(track.duration if end is None else min(end, track.duration), fps, start)
    return _write_all(directory, times, fps, prefix, progress,
                      lambda t: render_image(track.pose_at(t), width, height,
                                             track.label_at(t) if show_label else None, transparent=transparent))


def export_folder_sequence(frames, directory: str | os.PathLike[str], size: tuple[int, int] = (320, 240), *,
                           prefix: str = "mouth_", background=None,
                           progress: Callable[[int, int], bool | None] | None = None) -> list[Path]:
    """One PNG per frame of a :class:`viseme_editor.mouth.folder.FolderFrames`: frame k is the
    drawing of its k-th shape, fitted and centred, on ``background`` (a QColor; None: transparent)."""
    width, height = _size(size)
    times = [k / frames.fps for k in range(len(frames.shapes))]
    return _write_all(directory, times, frames.fps, prefix, progress,
                      lambda t: frames.image_at(t, width, height, background))


def parse_size(text: str) -> tuple[int, int]:
    """"WxH" (e.g. 1920x1080) as two positive integers; ValueError naming the text otherwise."""
    parts = str(text).lower().replace("*", "x").split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise ValueError(f"size: expected WIDTHxHEIGHT in pixels (e.g. 1920x1080), got {text!r}") from None
    return _size((width, height))


MAX_SIDE = 16384  # QImage's practical limit per side


def _size(size) -> tuple[int, int]:
    width, height = (int(size[0]), int(size[1]))
    if width <= 0 or height <= 0 or width > MAX_SIDE or height > MAX_SIDE:
        raise ValueError(f"size must be two positive integers up to {MAX_SIDE}, got {size!r}")
    return width, height


def _write_all(directory, times: list[float], fps: float, prefix: str, progress, draw) -> list[Path]:
    """Write draw(t) for every time as prefix<frame>.png; temporary names renamed into place."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    digits = max(5, len(str(len(times))))
    paths: list[Path] = []
    for i, t in enumerate(times):
        k = int(round(t * fps))
        path = out / f"{prefix}{k:0{digits}d}.png"
        tmp = out / f".{prefix}{k:0{digits}d}.tmp.png"
        if not draw(t).save(str(tmp), "PNG"):
            raise OSError(f"{tmp}: the image could not be written")
        os.replace(tmp, path)
        paths.append(path)
        if progress is not None and progress(i + 1, len(times)) is False:
            break
    return paths
