"""``csv`` and ``json``: the per-frame curves (the editor's File > Export; the command line writes its
own richer JSON with the track through viseme_editor.pipeline).

csv: a header ``frame,time,<parameter names>`` and one row per frame. json: ``{"fps", "n_frames",
"parameters", "curves": {name: [value per frame]}, "track": [{"start", "end", "phoneme"}]}``.
"""

from __future__ import annotations

import io
import json

import numpy as np

from ._common import ExportData


class _Format:
    def __init__(self, name: str, extension: str, description: str, render) -> None:
        self.NAME, self.EXTENSION, self.DESCRIPTION, self.render = name, extension, description, render


def render_csv(data: ExportData, **_: object) -> str:
    out = io.StringIO()
    out.write(",".join(("frame", "time") + tuple(data.parameter_names)) + "\n")
    for k, row in enumerate(np.asarray(data.trajectory, float)):
        out.write(f"{k},{k / data.fps:.6f}," + ",".join(f"{v:.6f}" for v in row) + "\n")
    return out.getvalue()


def render_json(data: ExportData, **_: object) -> str:
    traj = np.asarray(data.trajectory, float)
    doc = {
        "fps": data.fps,
        "n_frames": int(traj.shape[0]),
        "parameters": list(data.parameter_names),
        "curves": {name: [round(float(v), 6) for v in traj[:, j]] for j, name in enumerate(data.parameter_names)},
        "track": [{"start": p.start, "end": p.end, "phoneme": p.text} for p in data.phones],
    }
    return json.dumps(doc, allow_nan=False, separators=(",", ":")) + "\n"


CSV = _Format("csv", ".csv", "per-frame curves, one column per parameter (CSV)", render_csv)
JSON = _Format("json", ".json", "per-frame curves and the track (JSON)", render_json)
