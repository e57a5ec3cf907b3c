"""``rhubarb-json``: mouth cues in Rhubarb Lip Sync's JSON layout.

    {"metadata": {"soundFile": "...", "duration": 1.23},
     "mouthCues": [{"start": 0.00, "end": 0.27, "value": "X"}, ...]}

Cues are contiguous, in seconds (3 decimals: frame accuracy up to 1000 fps), and hold the nearest
drawing of the chosen set (Rhubarb A-H, X by default) to the solved pose (see :mod:`.shapes`).
A cue of frames [a, b] covers [a / fps, (b + 1) / fps], the last one ends at the clip's end.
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
    doc = {"metadata": {"soundFile": data.sound_file, "duration": round(end, 3)}, "mouthCues": out}
    return json.dumps(doc, indent=2) + "\n"
