"""Spacetime-constraints solver for viseme-based visual speech (Edge & Maddock).

Pure numpy/scipy; never imports Qt. The mathematics, per parameter (frames k = 0..n-1 at k/fps,
x_k = S(k/fps), sample(t) = (1-f) x_k + f x_{k+1} with k = min(floor(t*fps), n-2), f = t*fps - k):

  minimise   sum_i w_i (sample(t_i) - mean_i)^2  +  smoothing * fps^3 * sum_{k=1}^{n-2} (x_{k-1} - 2 x_k + x_{k+1})^2
             (the second term is smoothing * integral S''(t)^2 dt, discretised; a tie-break, see DEFAULT_SMOOTHING)
  hard       |x_{k-1} - 2 x_k + x_{k+1}| <= accel_limit / fps^2                 k = 1..n-2
             -fall_limit / fps <= x_{k+1} - x_k <= rise_limit / fps             k = 0..n-2
             value_min <= x_k <= value_max                                    k = 0..n-1
  pinned     x_0 = x_1 = rest_start;  x_{n-1} = x_{n-2} = rest_end              (value, zero velocity)
  soft       |sample(t_i) - mean_i| <= range_sigmas * sigma_i                   targets with a sigma
             min/fps <= x_{k+1} - x_k <= max/fps, k = min(floor(t*fps), n-2)    velocity_constraints
             min <= sample(t) <= max                                          value_bounds

Soft limits are elastic: each gets a violation v_j >= 0 with an exact L1 penalty
rho_j = elastic_penalty * scale * importance_j (importance 1 + w_i for a target's range, 2 for the
others; a velocity row's violation is counted per frame, v / fps). scale is half the spread of the
parameter's target means, rest values and value-bound limits (not value_min/value_max), at least
1e-6 * max(1, |lo|, |hi|); when all are equal, max(1, |value|). Internally each parameter is solved in
x~ = (x - midpoint) / scale, with a ridge 1e-10 * x~^2 (far below the tolerance) that keeps the
matrix positive definite when a parameter has fewer than two weighted targets. Rest poses are held exactly (their
frames are pinned); only when they conflict with the physical limits (say, two different rest values
too close for the acceleration bound) are they re-solved as soft rows too. When the soft limits can be met
together with the hard ones, the penalty is exact and the result is the solution of the hard
problem (status "optimal"); otherwise the result minimises the weighted violation, keeps the hard
(physical) limits and reports status "relaxed" with the violations.

A clip of more than pieces.PIECE_THRESHOLD frames is solved in overlapping pieces joined at pinned
frame pairs (solver/pieces.py): memory and time linear in its length, the whole-clip answer at the
targets to the solver's accuracy.
"""

from .problem import (
    DEFAULT_RANGE_SIGMAS,
    DEFAULT_SMOOTHING,
    Parameter,
    Problem,
    Target,
    ValueBound,
    VelocityConstraint,
)
from .result import CANCELLED, INACCURATE, MAX_ITERATIONS, OPTIMAL, RELAXED, SolveResult, Violation
from .api import changed_region, solve, solve_window, window_frames

_BASELINES = ("MODELS", "cohen_massaro", "cubic_spline", "solve_model")


def __getattr__(name: str):
    # the baselines pull in scipy.interpolate (~0.3 s): load them on first use only
    if name in _BASELINES:
        from . import baselines

        return getattr(baselines, name)
    raise AttributeError(f"module 'solver' has no attribute {name!r}")

__all__ = [
    "DEFAULT_RANGE_SIGMAS", "DEFAULT_SMOOTHING", "Parameter", "Problem", "Target", "ValueBound",
    "VelocityConstraint", "SolveResult", "Violation", "OPTIMAL", "RELAXED", "CANCELLED",
    "MAX_ITERATIONS", "INACCURATE", "solve", "solve_window", "changed_region", "window_frames",
    "MODELS", "cohen_massaro", "cubic_spline", "solve_model",
]
