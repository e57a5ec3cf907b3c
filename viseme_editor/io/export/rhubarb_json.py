"""``rhubarb-json``: mouth cues in Rhubarb Lip Sync's JSON layout.

    {"metadata": {"soundFile": "...", "duration": 1.23},
     "mouthCues": [{"start": 0.00, "end": 0.27, "value": "X"}, ...]}

Cues are contiguous, in seconds (3 decimals: frame accuracy up to 1000 fps), and hold the nearest
drawing of the chosen set (Rhubarb A-H, X by default) to the solved pose (see :mod:`.shapes`).
A cue of frames [a, b] covers [a / fps, (b + 1) / fps], the last one ends at the clip's end.
Rhubarb never writes a cue of zero length: a cue that starts at the clip's end (the last frame's
own drawing) or that rounds to nothing is left out, its neighbours still meeting.
"""

from __future__ import annotations

import json

from ._common import ExportData
from .shapes import nearest_shapes

NAME = "rhubarb-json"
EXTENSION = ".json"
DESCRIPTION = "Rhubarb Lip Sync JSON (mouthCues), nearest mouth drawing per frame"


def render(data: ExportData, *, shapes: str = "rhubarb", min_hold: int = 1, on_twos: bool = False,
           **_ignored) -> str:
    cues = nearest_shapes(data, shapes, min_hold=min_hold, on_twos=on_twos)
    end = data.duration
    out = []
    for c in cues:
        a = c.first / data.fps
        b = min(end, (c.last + 1) / data.fps)
        out.append({"start": round(a, 3), "end": round(max(a, b), 3), "value": c.shape})
    out = _without_empty_cues(out)
    doc = {"metadata": {"soundFile": data.sound_file, "duration": round(end, 3)}, "mouthCues": out}
    return json.dumps(doc, indent=2) + "\n"


def _without_empty_cues(cues: list[dict]) -> list[dict]:
    """``cues`` without those of zero length; the cue before one takes its end, so they stay contiguous.
    A clip of one frame keeps its single cue."""
    kept: list[dict] = []
    for cue in cues:
        if cue["end"] > cue["start"]:
            kept.append(cue)
        elif kept:
            kept[-1]["end"] = cue["end"]
    return kept or cues[:1]
