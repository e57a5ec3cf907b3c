"""Time as the animator reads it: seconds, frames of the project rate, or SMPTE-style timecode.

Frame k of a project at `fps` frames per second starts at k / fps (NTSC rates are the exact
ratios, 24000/1001 ...). The frame a time lies in is floor(t * fps) (with a little tolerance, so a
key placed on a frame reads as that frame). Timecode counts frames at the nominal integer rate
(non-drop-frame: 29.97 counts 30 frames a "second").
"""

from __future__ import annotations

import math


def frame_of(t: float, fps: float) -> int:
    """The frame that time `t` (s) lies in."""
    return int(math.floor(t * fps + 1e-6))


def frame_time(frame: int, fps: float) -> float:
    return frame / fps


def fps_text(fps: float) -> str:
    """23.976, 29.97, 24 ..."""
    return f"{fps:.3f}".rstrip("0").rstrip(".")


def timecode(t: float, fps: float) -> str:
    """HH:MM:SS:FF at the nominal rate (non-drop-frame)."""
    nominal = max(1, int(round(fps)))
    frame = max(0, frame_of(t, fps))
    ff = frame % nominal
    seconds = frame // nominal
    return f"{seconds // 3600:02d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}:{ff:02d}"


def time_text(t: float, fps: float, time_format: str) -> str:
    """`t` in the chosen format, always with the frame number."""
    frame = frame_of(t, fps)
    if time_format == "frames":
        return f"frame {frame}"
    if time_format == "timecode":
        return f"{timecode(t, fps)} (frame {frame})"
    return f"{t:.3f} s (frame {frame})"


def parse_fps(text: str) -> float:
    """A frame rate typed by the user: "24", "23.976" (taken as 24000/1001), "30000/1001".
    Raises ValueError for anything else or a rate outside 1..1000."""
    text = text.strip().lower().removesuffix("fps").strip()
    if "/" in text:
        num, den = (float(x) for x in text.split("/", 1))
        value = num / den
    else:
        value = float(text)
        for ntsc in (24000 / 1001, 30000 / 1001, 48000 / 1001, 60000 / 1001, 120000 / 1001):
            if abs(value - ntsc) < 0.0015:  # 23.976, 29.97 ... typed: the exact NTSC ratio
                value = ntsc
    if not (math.isfinite(value) and 1.0 <= value <= 1000.0):
        raise ValueError(f"frame rate must be between 1 and 1000, got {text!r}")
    return value
