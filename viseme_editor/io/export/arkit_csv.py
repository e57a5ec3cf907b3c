"""``arkit-csv``: ARKit blendshape weights in the column layout of Unreal's Live Link Face CSV.

Columns: ``Timecode`` (``HH:MM:SS:FF.mmm``: frame FF of the second at the curves' frame rate, mmm the
sub-frame in thousandths), ``BlendShapeCount`` (61: the 52 blendshapes and the 9 head and eye
rotations), the 52 ARKit blendshapes in Live Link Face's order, then ``HeadYaw`` ... ``RightEyeRoll``.

The column order is the one Live Link Face writes, as recorded in the ``LIVE_LINK_FACE_HEADER`` of the
public Blender Live Link Face importer built on JimWest/PyLiveLinkFace (found by code search; note
the exported CSV's own order puts JawRight before JawLeft and MouthRight before MouthLeft). The names
are facts of the format; this code is ours.

Our parameters drive the mouth and jaw blendshapes through the editable mapping
``resources/export/arkit_mapping.json`` (offset + weighted sum, clipped to 0..1); every other column is 0.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from viseme_editor.core.errors import InputError

from ._common import ExportData

NAME = "arkit-csv"
EXTENSION = ".csv"
DESCRIPTION = "ARKit blendshapes, Unreal Live Link Face CSV layout"

BLENDSHAPES = (
    "EyeBlinkLeft", "EyeLookDownLeft", "EyeLookInLeft", "EyeLookOutLeft", "EyeLookUpLeft", "EyeSquintLeft",
    "EyeWideLeft", "EyeBlinkRight", "EyeLookDownRight", "EyeLookInRight", "EyeLookOutRight", "EyeLookUpRight",
    "EyeSquintRight", "EyeWideRight", "JawForward", "JawRight", "JawLeft", "JawOpen", "MouthClose", "MouthFunnel",
    "MouthPucker", "MouthRight", "MouthLeft", "MouthSmileLeft", "MouthSmileRight", "MouthFrownLeft",
    "MouthFrownRight", "MouthDimpleLeft", "MouthDimpleRight", "MouthStretchLeft", "MouthStretchRight",
    "MouthRollLower", "MouthRollUpper", "MouthShrugLower", "MouthShrugUpper", "MouthPressLeft", "MouthPressRight",
    "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft", "MouthUpperUpRight", "BrowDownLeft",
    "BrowDownRight", "BrowInnerUp", "BrowOuterUpLeft", "BrowOuterUpRight", "CheekPuff", "CheekSquintLeft",
    "CheekSquintRight", "NoseSneerLeft", "NoseSneerRight", "TongueOut",
)
HEAD_AND_EYES = ("HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll",
                 "RightEyeYaw", "RightEyePitch", "RightEyeRoll")
HEADER = ("Timecode", "BlendShapeCount") + BLENDSHAPES + HEAD_AND_EYES
assert len(BLENDSHAPES) == 52 and len(HEAD_AND_EYES) == 9


def default_mapping_path() -> Path:
    from viseme_editor.core.bundled import resource_path

    return resource_path("export", "arkit_mapping.json")


def load_mapping(path: str | os.PathLike[str] | None = None) -> dict[str, tuple[float, dict[str, float]]]:
    """{blendshape: (offset, {parameter: weight})} from a mapping file; InputError naming the file."""
    p = os.fspath(path) if path is not None else str(default_mapping_path())
    try:
        with open(p, encoding="utf-8-sig") as fh:
            doc = json.load(fh)
    except FileNotFoundError:
        raise InputError(p, "ARKit mapping file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(p, f"cannot read the ARKit mapping ({e})") from None
    except json.JSONDecodeError as e:
        raise InputError(p, f"the ARKit mapping is not valid JSON (line {e.lineno}: {e.msg})") from None
    shapes = doc.get("blendshapes") if isinstance(doc, dict) else None
    if not isinstance(shapes, dict):
        raise InputError(p, 'the ARKit mapping needs an object "blendshapes"')
    out = {}
    for name, entry in shapes.items():
        if name not in BLENDSHAPES:
            raise InputError(p, f"blendshapes.{name}: not an ARKit blendshape of the Live Link Face layout")
        if not isinstance(entry, dict) or not isinstance(entry.get("weights", {}), dict):
            raise InputError(p, f"blendshapes.{name}: expected an object with \"weights\"")
        offset = entry.get("offset", 0.0)
        weights = entry.get("weights", {})
        for key, value in [("offset", offset)] + [(f"weights.{k}", v) for k, v in weights.items()]:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InputError(p, f"blendshapes.{name}.{key}: expected a number, got {value!r}")
        out[name] = (float(offset), {str(k): float(v) for k, v in weights.items()})
    return out


def timecode(frame: int, fps: float) -> str:
    t = frame / fps
    whole = math.floor(t + 1e-9)
    sub = (t - whole) * fps  # frames into the second
    ff = math.floor(sub + 1e-6)
    milli = min(999, max(0, int(round((sub - ff) * 1000))))
    h, rem = divmod(int(whole), 3600)
    m, s = divmod(rem, 60)
    return f"{h:02d}:{m:02d}:{s:02d}:{ff:02d}.{milli:03d}"


def weights(data: ExportData, mapping: dict[str, tuple[float, dict[str, float]]]) -> np.ndarray:
    """n_frames x 52 blendshape weights in 0..1."""
    out = np.zeros((data.n_frames, len(BLENDSHAPES)))
    for name, (offset, terms) in mapping.items():
        col = np.full(data.n_frames, offset)
        for par, w in terms.items():
            if par not in data.parameter_names:
                raise ValueError(f"ARKit mapping: {name} uses the parameter {par!r}, which the curves do not "
                                 f"have ({', '.join(data.parameter_names)})")
            col = col + w * data.curve(par)
        out[:, BLENDSHAPES.index(name)] = np.clip(col, 0.0, 1.0)
    return out


def render(data: ExportData, *, arkit_mapping: str | os.PathLike[str] | None = None, **_ignored: Any) -> str:
    values = weights(data, load_mapping(arkit_mapping))
    rows = [",".join(HEADER)]
    tail = ",".join(["0"] * len(HEAD_AND_EYES))
    count = str(len(BLENDSHAPES) + len(HEAD_AND_EYES))
    for k in range(data.n_frames):
        rows.append(f"{timecode(k, data.fps)},{count}," + ",".join(f"{v:.6f}" for v in values[k]) + "," + tail)
    return "\n".join(rows) + "\n"
