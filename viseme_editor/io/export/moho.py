"""``moho-dat``: Moho (Anime Studio) / OpenToonz switch data.

Layout (plain text): the line ``MohoSwitch1``, then one line per change ``<frame> <shape>``, frames
1-based at the curves' frame rate, the shape held until the next line. Shapes are the nearest drawing
of the chosen set to the solved pose (see :mod:`.shapes`).
"""

from __future__ import annotations

from ._common import ExportData
from .shapes import nearest_shapes

NAME = "moho-dat"
EXTENSION = ".dat"
DESCRIPTION = "Moho / OpenToonz switch data (MohoSwitch1), nearest mouth drawing per frame"


def render(data: ExportData, *, shapes: str = "preston_blair", min_hold: int = 1, on_twos: bool = False,
           **_ignored) -> str:
    cues = nearest_shapes(data, shapes, min_hold=min_hold, on_twos=on_twos)
    lines = ["MohoSwitch1"] + [f"{c.first + 1} {c.shape}" for c in cues]
    return "\n".join(lines) + "\n"
