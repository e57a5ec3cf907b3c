"""Baseline coarticulation models to compare against the spacetime solver.

Both take the same `Problem` as `solver.solve` and return a `SolveResult`, so the editor and the
figure script can switch models by name. They ignore every hard and soft limit (acceleration,
velocity, value bounds, sigma ranges); they only report how far the result misses the ranges.

- `cohen_massaro`: the dominance blend of Cohen & Massaro (1993).
- `cubic_spline`: a natural cubic spline through the targets (what the spacetime solution tends to
  with no active limits: see solver/__init__.py).

Pure numpy/scipy: never imports Qt or matplotlib.
"""

from __future__ import annotations

import math
import time as _time
from typing import Any, Callable

import numpy as np
from scipy.interpolate import CubicSpline

from .problem import Parameter, Problem
from .result import OPTIMAL, SolveResult, Violation

# Default Cohen-Massaro decay rates, 1/s. Visemes arrive roughly every 80-150 ms in running
# speech; with c = 1 a rate of 20/s leaves a neighbour 100 ms away exp(-2) ~ 0.14 of a segment's
# dominance, so each viseme rules its own instant but still blends with its neighbours.
# Anticipatory coarticulation (e.g. lip rounding starting several segments early) reaches further
# than carry-over, so the anticipatory rate is lower: dominance reaches 1/e at ~83 ms before the
# target and ~50 ms after it.
DEFAULT_ANTICIPATORY_RATE = 12.0
DEFAULT_CARRYOVER_RATE = 20.0

# Bound on frames x targets per block of the dominance matrix (~8 MB per float64 array).
_MAX_BLOCK = 1 << 20
# Frames per block of the truncated blend, and the truncation: a dominance below exp(-50) of a
# frame's strongest adds less than 2e-22 relative, under round-off (exact to rounding, and linear in
# the length: a 60 s x 12 blend went from 595 ms dense to tens of ms).
_CM_BLOCK_FRAMES = 128
_CM_CUT = 50.0


# ----------------------------------------------------------------------------- shared helpers


def sample(x: np.ndarray, t: np.ndarray, fps: float) -> np.ndarray:
    """S(t) by linear interpolation between frames, exactly as the solver samples (solver/__init__.py)."""
    n = x.shape[0]
    pos = np.asarray(t, dtype=float) * fps
    k = np.minimum(np.floor(pos).astype(int), n - 2)
    k = np.maximum(k, 0)
    f = pos - k
    return (1.0 - f) * x[k] + f * x[k + 1]


def _rest_fallback(par: Parameter, times: np.ndarray) -> np.ndarray:
    """Curve for a parameter nothing pulls on: the rest pose(s), else the mean of the means, else 0."""
    start, end = par.rest_start, par.rest_end
    if start is not None and end is not None:
        # Blend linearly so both ends are met; constant when they agree.
        u = times / times[-1] if times[-1] > 0 else np.zeros_like(times)
        return (1.0 - u) * start + u * end
    if start is not None or end is not None:
        return np.full(times.shape, start if start is not None else end, dtype=float)
    means = [t.mean for t in par.targets]
    return np.full(times.shape, float(np.mean(means)) if means else 0.0)


def _result(problem: Problem, trajectory: np.ndarray, message: str, started: float) -> SolveResult:
    """Wrap a trajectory (n_frames x n_params) with the paper's objective and the range misses."""
    objective = 0.0
    target_violations: list[np.ndarray] = []
    violations: list[Violation] = []
    for j, par in enumerate(problem.parameters):
        x = trajectory[:, j]
        if not par.targets:
            target_violations.append(np.zeros(0))
            continue
        t = np.array([tg.time for tg in par.targets])
        mu = np.array([tg.mean for tg in par.targets])
        w = np.array([tg.weight for tg in par.targets])
        err = sample(x, t, problem.fps) - mu
        objective += float(np.sum(w * err * err))
        miss = np.zeros(len(par.targets))
        if par.range_sigmas is not None:
            for i, tg in enumerate(par.targets):
                if tg.sigma is not None:
                    miss[i] = max(0.0, abs(err[i]) - par.range_sigmas * tg.sigma)
                    if miss[i] > 0:
                        violations.append(Violation(par.name, "range", i, tg.time, float(miss[i])))
        target_violations.append(miss)
    return SolveResult(
        trajectory=trajectory,
        parameter_names=tuple(problem.parameter_names),
        fps=problem.fps,
        status=OPTIMAL,
        message=message,
        iterations=0,
        objective=objective,
        smoothing_objective=0.0,
        residual=0.0,
        target_violations=tuple(target_violations),
        violations=tuple(violations),
        solve_time=_time.perf_counter() - started,
    )


def _positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    value = float(value)
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ValueError(f"{name}: must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return value


# ----------------------------------------------------------------------------- Cohen & Massaro


def cohen_massaro(
    problem: Problem,
    *,
    alpha: float = 1.0,
    anticipatory_rate: float = DEFAULT_ANTICIPATORY_RATE,
    carryover_rate: float = DEFAULT_CARRYOVER_RATE,
    exponent: float = 1.0,
    use_weights: bool = True,
) -> SolveResult:
    """Cohen & Massaro (1993) dominance blend.

    Target i has dominance D_i(t) = alpha_i exp(-theta |t - t_i|^c), theta = anticipatory_rate
    before t_i and carryover_rate from t_i on (1/s), c = exponent, alpha_i = alpha * weight_i when
    use_weights (else alpha). S(t) = sum_i D_i mean_i / sum_i D_i. Rest poses, when given, join as
    targets of dominance alpha at t = 0 and t = duration, so the curve starts and ends near them.
    """
    started = _time.perf_counter()
    _positive(alpha, "alpha")
    rates = (_positive(anticipatory_rate, "anticipatory_rate", allow_zero=True),
             _positive(carryover_rate, "carryover_rate", allow_zero=True))
    _positive(exponent, "exponent")
    times = problem.times
    curves = [_cm_curve(par, times, problem.duration, alpha, rates, exponent, use_weights)
              for par in problem.parameters]
    message = (f"Cohen-Massaro dominance model (anticipatory {rates[0]:g}/s, carry-over {rates[1]:g}/s, "
               f"exponent {exponent:g}{', weights as dominance' if use_weights else ''})")
    return _result(problem, np.column_stack(curves), message, started)


def _cm_curve(par: Parameter, times: np.ndarray, duration: float, alpha: float,
              rates: tuple[float, float], exponent: float, use_weights: bool) -> np.ndarray:
    t, mu, a = _cm_targets(par, duration, alpha, use_weights)
    if t.size == 0:
        return _rest_fallback(par, times)
    log_a = np.log(a)
    out = np.empty(times.shape)
    if min(rates) == 0.0:  # a dominance that never decays: every target reaches every frame
        step = max(1, _MAX_BLOCK // t.size)
        for lo in range(0, times.size, step):
            out[lo:lo + step] = _cm_block(times[lo:lo + step], t, mu, log_a, rates, exponent)
        return out
    starts = np.arange(0, times.size, _CM_BLOCK_FRAMES)
    ends = np.minimum(starts + _CM_BLOCK_FRAMES, times.size)
    reach = _cm_reach(times[starts], times[ends - 1], t, log_a, rates, exponent)
    for lo, hi, row in zip(starts, ends, reach):
        idx = np.flatnonzero(row)
        out[lo:hi] = _cm_block(times[lo:hi], t[idx], mu[idx], log_a[idx], rates, exponent)
    return out


def _cm_reach(b0: np.ndarray, b1: np.ndarray, t: np.ndarray, log_a: np.ndarray, rates: tuple[float, float],
              exponent: float) -> np.ndarray:
    """Per block of frames [b0, b1] (rows) the targets (columns) whose dominance can come within
    exp(-_CM_CUT) of the strongest one at some frame of the block; the others add less than round-off.

    A target's best in the block is at the block's nearest frame; every frame's strongest dominance
    is at least the best over targets of their worst in the block (at its farthest frame)."""
    after, before = t[None, :] - b0[:, None], b1[:, None] - t[None, :]  # > 0: frames before / after t
    near_gap = np.maximum(np.maximum(t[None, :] - b1[:, None], b0[:, None] - t[None, :]), 0.0)
    near_rate = np.where(t[None, :] > b1[:, None], rates[0], rates[1])
    best = log_a[None, :] - near_rate * near_gap ** exponent
    worst = log_a[None, :] - np.maximum(rates[0] * np.maximum(after, 0.0) ** exponent,
                                        rates[1] * np.maximum(before, 0.0) ** exponent)
    floor = worst.max(axis=1, keepdims=True) - _CM_CUT
    return best >= floor


def _cm_targets(par: Parameter, duration: float, alpha: float,
                use_weights: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, means and dominance magnitudes of everything with positive dominance."""
    rows = [(tg.time, tg.mean, alpha * tg.weight if use_weights else alpha) for tg in par.targets]
    if par.rest_start is not None:
        rows.append((0.0, par.rest_start, alpha))
    if par.rest_end is not None:
        rows.append((duration, par.rest_end, alpha))
    rows = [r for r in rows if r[2] > 0]  # zero dominance has no pull (and no log)
    if not rows:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    t, mu, a = (np.array(c, dtype=float) for c in zip(*rows))
    return t, mu, a


def _cm_block(frames: np.ndarray, t: np.ndarray, mu: np.ndarray, log_a: np.ndarray,
              rates: tuple[float, float], exponent: float) -> np.ndarray:
    tau = frames[:, None] - t[None, :]
    theta = np.where(tau < 0, rates[0], rates[1])
    dist = np.abs(tau) if exponent == 1.0 else np.abs(tau) ** exponent
    log_d = log_a[None, :] - theta * dist
    # Work relative to each frame's strongest dominance: far from every target exp() would
    # underflow to 0/0; after the shift the largest term is exactly 1, so the sum is >= 1.
    d = np.exp(log_d - log_d.max(axis=1, keepdims=True))
    return (d @ mu) / d.sum(axis=1)


# ----------------------------------------------------------------------------- natural cubic spline


def cubic_spline(problem: Problem) -> SolveResult:
    """Natural cubic spline through the targets of positive weight (and the rest poses at the ends).

    Targets closer than 1% of a frame are merged into one knot at their weighted mean (the frame
    grid cannot tell them apart, and near-coincident knots would make the spline explode). A rest
    pose replaces a knot already at its end. Outside the first/last knot the end value is held.
    """
    started = _time.perf_counter()
    times = problem.times
    curves = [_spline_curve(par, times, problem.duration, 0.01 / problem.fps) for par in problem.parameters]
    return _result(problem, np.column_stack(curves), "natural cubic spline through the targets", started)


def _spline_curve(par: Parameter, times: np.ndarray, duration: float, tol: float) -> np.ndarray:
    kt, kv = _spline_knots(par, duration, tol)
    if kt.size == 0:
        return _rest_fallback(par, times)
    if kt.size == 1:
        return np.full(times.shape, kv[0])
    spline = CubicSpline(kt, kv, bc_type="natural")
    return spline(np.clip(times, kt[0], kt[-1]))


def _spline_knots(par: Parameter, duration: float, tol: float) -> tuple[np.ndarray, np.ndarray]:
    pts = sorted((tg.time, tg.mean, tg.weight) for tg in par.targets if tg.weight > 0)
    knots: list[list[float]] = []  # [time sum*w, value sum*w, weight sum] per merged group
    last_t = -math.inf
    for t, m, w in pts:
        if knots and t - last_t < tol:
            g = knots[-1]
            g[0] += w * t
            g[1] += w * m
            g[2] += w
        else:
            knots.append([w * t, w * m, w])
        last_t = t
    pairs = [(g[0] / g[2], g[1] / g[2]) for g in knots]
    # Rest poses are pinned in the spacetime model, stronger than a weighted pull: they win.
    if par.rest_start is not None:
        pairs = [(t, v) for t, v in pairs if t >= tol] + [(0.0, par.rest_start)]
    if par.rest_end is not None:
        pairs = [(t, v) for t, v in pairs if t <= duration - tol] + [(duration, par.rest_end)]
    pairs.sort()
    kt = [t for t, _ in pairs]
    kv = [v for _, v in pairs]
    return np.array(kt, dtype=float), np.array(kv, dtype=float)


# ----------------------------------------------------------------------------- dispatch


def _spacetime(problem: Problem, **options: Any) -> SolveResult:
    # Imported on call: solver/__init__ imports this module, so a top-level import would be circular.
    from . import solve

    return solve(problem, **options)


MODELS: dict[str, Callable[..., SolveResult]] = {
    "spacetime": _spacetime,
    "cohen_massaro": cohen_massaro,
    "spline": cubic_spline,
}


def solve_model(problem: Problem, model: str = "spacetime", **options: Any) -> SolveResult:
    """Solve `problem` with the named model ("spacetime", "cohen_massaro" or "spline")."""
    try:
        fn = MODELS[model]
    except (KeyError, TypeError):
        raise ValueError(f"model: unknown model {model!r}; choose one of {', '.join(sorted(MODELS))}") from None
    return fn(problem, **options)
