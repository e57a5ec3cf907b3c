"""``keys-json``: sparse keyframes per parameter, fitted to the solved curve within a tolerance.

A curve-fitting decimation: per parameter the curve is cut into cubic Hermite segments, each as long
as it can be. Keys sit on the curve (value = the solved value at the key frame); each segment fits
its two end slopes by least squares to the frames in between, so a key has a slope on each side
(``slope_left``, ``slope_right``: Blender's "FREE" handles; they differ by little where the curve is
smooth, and break where the solver's curve turns sharply, at a closure). Walking from the first
frame, the next key is the farthest frame whose segment stays within ``tolerance`` (parameter units)
of every frame in between (a few frames past the first failure are tried, as a longer segment can fit
where a shorter one did not). A key on every frame reproduces the curve exactly, so the walk always
ends; a flat stretch is one segment whatever its length. Typically there is about one key per phone
per parameter or fewer (the README's export section has the counts).

Document::

    {"format": "viseme-editor-keys", "version": 1, "fps": 30.0, "n_frames": 65, "tolerance": 0.01,
     "parameters": {"jaw_open": [{"frame": 0, "time": 0.0, "value": 0.08, "slope": 0.0,
                                  "handle_left": [-1.2, 0.08], "handle_right": [1.2, 0.08]}, ...]}}

``frame`` is 0-based (frame k is at k / fps); the slopes are in units per second (``slope`` is the
right-hand one, as before ``slope_left`` was written). The handles are the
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


def _fit_segment(y: np.ndarray, a: int, b: int, m_a: float | None) -> tuple[float, float, float]:
    """Least-squares slopes of the Hermite segment [a, b] through y[a], y[b]: (m_a, m_b, max error).

    ``m_a`` given: only the end slope is fitted (the curve stays C1 through a)."""
    h = b - a
    if h < 2:
        m = float(y[b] - y[a]) / max(h, 1)
        return (m if m_a is None else m_a), m, 0.0
    s = np.arange(1, h) / h
    s2, s3 = s * s, s * s * s
    target = y[a + 1:b] - ((2 * s3 - 3 * s2 + 1) * y[a] + (-2 * s3 + 3 * s2) * y[b])
    col_a, col_b = (s3 - 2 * s2 + s) * h, (s3 - s2) * h
    if m_a is None:
        # the 2 x 2 normal equations (one interior frame: the minimum-norm solution)
        aa, ab, bb = float(col_a @ col_a), float(col_a @ col_b), float(col_b @ col_b)
        ta, tb = float(col_a @ target), float(col_b @ target)
        det = aa * bb - ab * ab
        if det > 1e-12 * max(aa * bb, 1e-300):
            fa, fb = (bb * ta - ab * tb) / det, (aa * tb - ab * ta) / det
        else:  # one interior frame: the slopes along (col_a, col_b) that meet it exactly
            norm = max(aa + bb, 1e-300)
            fa, fb = ta / norm, tb / norm
    else:
        fa = m_a
        rest = target - col_a * m_a
        fb = float(col_b @ rest / (col_b @ col_b))
    err = float(np.abs(target - col_a * fa - col_b * fb).max())
    return float(fa), float(fb), err


LOOK_PAST = 3  # frames tried past a failing segment end
WINDOW = 8  # segment ends tried at once (doubled while the walk goes on)


def _segment_errors(y: np.ndarray, a: int, ends: np.ndarray) -> np.ndarray:
    """Max error of the least-squares Hermite segment [a, b] for every b of ``ends`` (each > a + 1), at once."""
    h = (ends - a).astype(float)[:, None]  # one row per candidate end
    i = np.arange(1, int(h.max()))[None, :]
    inside = i < h
    s = np.where(inside, i / h, 0.0)
    s2, s3 = s * s, s * s * s
    frames = np.minimum(a + i, len(y) - 1)
    y_end = y[ends][:, None]
    target = np.where(inside, y[frames] - ((2 * s3 - 3 * s2 + 1) * y[a] + (-2 * s3 + 3 * s2) * y_end), 0.0)
    col_a, col_b = (s3 - 2 * s2 + s) * h, (s3 - s2) * h
    aa, ab, bb = (col_a * col_a).sum(1), (col_a * col_b).sum(1), (col_b * col_b).sum(1)
    ta, tb = (col_a * target).sum(1), (col_b * target).sum(1)
    det = aa * bb - ab * ab
    ok = det > 1e-12 * np.maximum(aa * bb, 1e-300)
    safe = np.where(ok, det, 1.0)
    fa = np.where(ok, (bb * ta - ab * tb) / safe, 0.0)
    fb = np.where(ok, (aa * tb - ab * ta) / safe, 0.0)
    err = np.where(inside, np.abs(target - col_a * fa[:, None] - col_b * fb[:, None]), 0.0).max(1)
    return np.where(ok, err, 0.0)  # one interior frame (the only degenerate case) is met exactly


def _farthest_end(y: np.ndarray, a: int, tolerance: float) -> int:
    """The farthest segment end from ``a`` within tolerance, trying ends until LOOK_PAST fail in a row."""
    n = len(y)
    good = a + 1
    window = WINDOW
    start = a + 2
    while start < n:
        ends = np.arange(start, min(n, a + window + 1))
        errors = _segment_errors(y, a, ends)
        for b, e in zip(ends.tolist(), errors.tolist()):
            if b - good > LOOK_PAST:
                return good
            if e <= tolerance:
                good = b
        start = int(ends[-1]) + 1
        window *= 2
    return good


def fit_curve(y: np.ndarray, tolerance: float) -> tuple[list[int], list[tuple[float, float]]]:
    """The key frames of a curve within ``tolerance`` and their (left, right) slopes, per frame."""
    y = np.asarray(y, dtype=float)
    n = len(y)
    if n == 0:
        return [], []
    if n == 1:
        return [0], [(0.0, 0.0)]
    frames, left, right = [0], [0.0], []
    a = 0
    while a < n - 1:
        good = _farthest_end(y, a, tolerance)
        fit = _fit_segment(y, a, good, None)
        right.append(fit[0])
        left.append(fit[1])
        frames.append(good)
        a = good
    right.append(left[-1])
    left[0] = right[0]
    return frames, list(zip(left, right))


def fit_keys(y: np.ndarray, tolerance: float) -> list[int]:
    """The key frames (sorted) of a curve within ``tolerance``."""
    return fit_curve(y, tolerance)[0]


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
        frames, key_slopes = fit_curve(y, tol)
        out = []
        for i, (f, (ml, mr)) in enumerate(zip(frames, key_slopes)):
            hl = (f - frames[i - 1]) if i > 0 else (frames[i + 1] - f if len(frames) > 1 else 1)
            hr = (frames[i + 1] - f) if i + 1 < len(frames) else hl
            v = float(y[f])
            out.append({"frame": int(f), "time": f / data.fps, "value": v, "slope": mr * data.fps,
                        "slope_left": ml * data.fps,
                        "handle_left": [f - hl / 3.0, v - ml * hl / 3.0],
                        "handle_right": [f + hr / 3.0, v + mr * hr / 3.0]})
        params[name] = out
    return {"format": FORMAT_ID, "version": 1, "fps": data.fps, "n_frames": data.n_frames, "tolerance": tol,
            "source": data.source, "parameters": params}


def render(data: ExportData, *, tolerance: float = DEFAULT_TOLERANCE, **_ignored) -> str:
    return json.dumps(keys_document(data, tolerance), separators=(",", ":"), allow_nan=False) + "\n"
