"""``keys-json``: sparse keyframes per parameter, fitted to the solved curve within a tolerance.

Per parameter the keys are chosen greedily: start with the first and last frame, interpolate between
keys with cubic Hermite segments whose tangents are the curve's own slope at the keys (central
differences; one-sided at the ends), and add a key at the frame of largest error until every frame is
within ``tolerance`` (parameter units). A key on every frame reproduces the curve exactly, so this
always ends.

Document::

    {"format": "viseme-editor-keys", "version": 1, "fps": 30.0, "n_frames": 65, "tolerance": 0.01,
     "parameters": {"jaw_open": [{"frame": 0, "time": 0.0, "value": 0.08, "slope": 0.0,
                                  "handle_left": [-1.2, 0.08], "handle_right": [1.2, 0.08]}, ...]}}

``frame`` is 0-based (frame k is at k / fps); ``slope`` is in units per second. The handles are the
Bezier control points, in (frame, value), a third of the way to the neighbouring key: a cubic Bezier
with these handles (Blender's F-curve "FREE" handles) is exactly the Hermite segment the fit checked.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ._common import ExportData

NAME = "keys-json"
EXTENSION = ".json"
DESCRIPTION = "Sparse keyframes per parameter (value and tangents) within a tolerance"
FORMAT_ID = "viseme-editor-keys"
DEFAULT_TOLERANCE = 0.01


def slopes(y: np.ndarray) -> np.ndarray:
    """Per-frame slope of a sampled curve (central differences, one-sided at the ends)."""
    n = len(y)
    if n < 2:
        return np.zeros(n)
    return np.gradient(y)


def hermite(y0: float, y1: float, m0: float, m1: float, h: int, s: np.ndarray) -> np.ndarray:
    """Cubic Hermite on [0, h] frames at fractions ``s``; m0, m1 are slopes per frame."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * y1
            + (s3 - s2) * h * m1)


def fit_keys(y: np.ndarray, tolerance: float) -> list[int]:
    """The key frames (sorted) of a curve within ``tolerance``."""
    y = np.asarray(y, dtype=float)
    n = len(y)
    if n <= 2:
        return list(range(n))
    m = slopes(y)
    keys = {0, n - 1}
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        h = b - a
        s = np.arange(1, h) / h
        err = np.abs(hermite(y[a], y[b], m[a], m[b], h, s) - y[a + 1:b])
        i = int(np.argmax(err))
        if err[i] > tolerance:
            k = a + 1 + i
            keys.add(k)
            stack += [(a, k), (k, b)]
    return sorted(keys)


def _check_tolerance(tolerance) -> float:
    try:
        tol = float(tolerance)
    except (TypeError, ValueError):
        tol = math.nan
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tolerance: expected a number > 0 (parameter units), got {tolerance!r}")
    return tol


def keys_document(data: ExportData, tolerance: float = DEFAULT_TOLERANCE) -> dict:
    tol = _check_tolerance(tolerance)
    params = {}
    for j, name in enumerate(data.parameter_names):
        y = data.trajectory[:, j]
        m = slopes(y)
        frames = fit_keys(y, tol)
        out = []
        for i, f in enumerate(frames):
            hl = (f - frames[i - 1]) if i > 0 else (frames[i + 1] - f if len(frames) > 1 else 1)
            hr = (frames[i + 1] - f) if i + 1 < len(frames) else hl
            v, mf = float(y[f]), float(m[f])
            out.append({"frame": int(f), "time": f / data.fps, "value": v, "slope": mf * data.fps,
                        "handle_left": [f - hl / 3.0, v - mf * hl / 3.0],
                        "handle_right": [f + hr / 3.0, v + mf * hr / 3.0]})
        params[name] = out
    return {"format": FORMAT_ID, "version": 1, "fps": data.fps, "n_frames": data.n_frames, "tolerance": tol,
            "source": data.source, "parameters": params}


def render(data: ExportData, *, tolerance: float = DEFAULT_TOLERANCE, **_ignored) -> str:
    return json.dumps(keys_document(data, tolerance), separators=(",", ":"), allow_nan=False) + "\n"
