"""Measuring a trajectory against its problem, and packing the frozen result."""

from __future__ import annotations

import numpy as np

from . import assemble as asm
from .assemble import Stacked
from .driver import row_keys
from .ipm import IpmOutcome
from .problem import Problem
from .result import CANCELLED, INACCURATE, OPTIMAL, RELAXED, SolveResult, Violation

# A soft limit missed by more than this (relative to the parameter's scale) makes the result "relaxed".
VIOLATION_TOLERANCE = 1e-6
# A hard limit missed by more than this (per frame, relative to the scale) means the result is not a solution.
HARD_TOLERANCE = 1e-6
DEFAULT_ELASTIC_PENALTY = 1e3


def _samples(x: np.ndarray, times: np.ndarray, fps: float) -> np.ndarray:
    k, f = asm.sample_positions(times, fps, len(x))
    return (1 - f) * x[k] + f * x[k + 1]


def _miss(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How far each value lies outside [lo, hi] (NaN: no bound on that side)."""
    below = np.where(np.isnan(lo), 0.0, lo - values)
    above = np.where(np.isnan(hi), 0.0, values - hi)
    return np.maximum(0.0, np.maximum(below, above))


def evaluate(problem: Problem, trajectory: np.ndarray) -> tuple[float, float, list[np.ndarray], list[Violation]]:
    """Objective, smoothing term and every soft-limit miss, measured on the unscaled trajectory."""
    fps = problem.fps
    objective = 0.0
    smoothing = 0.0
    target_viol: list[np.ndarray] = []
    violations: list[Violation] = []
    for j, par in enumerate(problem.parameters):
        x = trajectory[:, j]
        _, scale = asm.parameter_scale(par)
        tol = VIOLATION_TOLERANCE * scale
        d2 = x[:-2] - 2 * x[1:-1] + x[2:]
        smoothing += problem.smoothing * fps ** 3 * float(d2 @ d2)
        times, means, weights, sigmas = asm.target_arrays(par)
        values = _samples(x, times, fps)
        objective += float(weights @ (values - means) ** 2)
        tv = np.zeros(len(times))
        if par.range_sigmas is not None:
            has = ~np.isnan(sigmas)
            tv[has] = np.maximum(0.0, np.abs(values[has] - means[has]) - par.range_sigmas * sigmas[has])
            for i in np.flatnonzero(tv > tol):
                violations.append(Violation(par.name, "range", int(i), float(times[i]), float(tv[i])))
        target_viol.append(tv)
        for kind, rest, frames in (("rest_start", par.rest_start, (0, 1)),
                                   ("rest_end", par.rest_end, (-1, -2))):
            if rest is not None:
                miss = max(abs(x[frames[0]] - rest), abs(x[frames[1]] - rest))
                if miss > tol:
                    violations.append(Violation(par.name, kind, 0, 0.0 if kind == "rest_start" else
                                                problem.duration, float(miss)))
        (v_times, v_min, v_max), (b_times, b_min, b_max) = asm.limit_arrays(par)
        if len(v_times):
            k, _ = asm.sample_positions(v_times, fps, len(x))
            miss = _miss((x[k + 1] - x[k]) * fps, v_min, v_max)
            for i in np.flatnonzero(miss > tol * fps):
                violations.append(Violation(par.name, "velocity", int(i), float(v_times[i]), float(miss[i])))
        if len(b_times):
            miss = _miss(_samples(x, b_times, fps), b_min, b_max)
            for i in np.flatnonzero(miss > tol):
                violations.append(Violation(par.name, "value_bound", int(i), float(b_times[i]), float(miss[i])))
    return objective, smoothing, target_viol, violations


def hard_violation(problem: Problem, params: list[int], trajectory: np.ndarray) -> float:
    """Largest violation of a hard limit (acceleration, velocity, value limits) by the columns of
    `trajectory` (one per parameter in `params`), relative to each parameter's scale."""
    fps, worst = problem.fps, 0.0
    for col, pi in enumerate(params):
        par, x = problem.parameters[pi], trajectory[:, col]
        _, scale = asm.parameter_scale(par)
        misses = []  # (amount by which the limit is exceeded, divisor to one frame's change in value)
        if par.accel_limit is not None:
            misses.append((np.abs(x[:-2] - 2 * x[1:-1] + x[2:]) * fps ** 2 - par.accel_limit, fps ** 2))
        v = np.diff(x) * fps
        if par.rise_limit is not None:
            misses.append((v - par.rise_limit, fps))
        if par.fall_limit is not None:
            misses.append((-v - par.fall_limit, fps))
        if par.value_min is not None:
            misses.append((par.value_min - x, 1.0))
        if par.value_max is not None:
            misses.append((x - par.value_max, 1.0))
        for miss, per_frame in misses:
            worst = max(worst, miss.max(initial=0.0) / per_frame / scale)
    return float(worst)


def make_result(problem: Problem, trajectory: np.ndarray, outcome: IpmOutcome, st: Stacked | None,
                elapsed: float, previous: SolveResult | None = None,
                elastic_penalty: float = DEFAULT_ELASTIC_PENALTY, exact: bool = True,
                tol: float = 1e-9, duals: tuple | None = None) -> SolveResult:
    """duals: (params, keys, z_l, z_u) of a solve in pieces (st is None then), for the warm memo."""
    status, message = outcome.status, outcome.message
    if not np.all(np.isfinite(trajectory)):
        status, message = INACCURATE, f"the iterate left the finite numbers ({message}); they were set to 0"
        trajectory = np.where(np.isfinite(trajectory), trajectory, 0.0)
    objective, smoothing, target_viol, violations = evaluate(problem, trajectory)
    broken = hard_violation(problem, list(range(len(problem.parameters))), trajectory)
    if status == OPTIMAL and broken > HARD_TOLERANCE:
        status, message = INACCURATE, f"a physical limit is missed by {broken:.2g} of the parameter's scale"
    if status == OPTIMAL and violations:
        status = RELAXED
        message = (f"the limits conflict: {len(violations)} soft limit(s) could not be met; "
                   "the physical limits were kept and the total violation minimised")
    warm = None
    if status != CANCELLED:
        warm = _warm_memo(problem, st, outcome, previous, elastic_penalty, exact and status in (OPTIMAL, RELAXED),
                          duals)
        warm["tol"] = tol if status in (OPTIMAL, RELAXED) else np.inf
    return SolveResult(
        trajectory=trajectory, parameter_names=tuple(problem.parameter_names), fps=problem.fps,
        status=status, message=message, iterations=outcome.iterations, objective=float(objective),
        smoothing_objective=float(smoothing), residual=outcome.residual,
        target_violations=tuple(target_viol), violations=tuple(violations), solve_time=elapsed, warm=warm,
    )


MIXED_LIMITS = "mixed"  # a window solved with other whole-clip limits than the rest of the column


def _warm_memo(problem: Problem, st: Stacked | None, outcome: IpmOutcome, previous: SolveResult | None,
               elastic_penalty: float, exact: bool = True, duals: tuple | None = None) -> dict:
    """What a later warm start needs: the problem's parameters and the duals of every row."""
    parts = []
    solved_params = st.params if st is not None else ([] if duals is None else duals[0])
    if previous is not None and previous.warm and len(previous.warm.get("keys", ())):
        keys = previous.warm["keys"]
        # keep the previous duals of the parameters that were not re-solved here
        keep = ~np.isin(keys // (8 << 40), np.asarray(solved_params, np.int64))
        parts.append((keys[keep], previous.warm["z_l"][keep], previous.warm["z_u"][keep]))
    if st is not None:
        parts.append((row_keys(st), outcome.state.z_lower, outcome.state.z_upper))
    elif duals is not None:
        parts.append(tuple(duals[1:]))
    keys = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    z_l = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0)
    z_u = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
    if len(parts) > 1:  # newest duals win for re-solved rows
        keys, first = np.unique(keys[::-1], return_index=True)
        z_l, z_u = z_l[::-1][first], z_u[::-1][first]
    # "parameters": the trajectory's column j is the exact solution of parameters[j] (None: it is not,
    # after a window solve re-solved it)
    if exact:
        solved = problem.parameters
    elif previous is None and st is not None:
        solved = None
    else:
        old = (previous.warm or {}).get("parameters") if previous is not None else None
        redone = set(solved_params)
        solved = tuple(None if (old is None or j in redone) else old[j] for j in range(len(problem.parameters)))
    # "limits": per column the whole-clip limits it was solved with; MIXED_LIMITS after a window solve
    # with other limits than the frames outside it; None: not known
    old_limits = (previous.warm or {}).get("limits") if previous is not None else None
    if old_limits is not None and len(old_limits) != len(problem.parameters):
        old_limits = None
    redone = set(solved_params)

    def solved_with(j: int, par) -> object:
        before = None if old_limits is None else old_limits[j]
        if exact:
            return par.limits
        if j not in redone:
            return before
        return par.limits if before == par.limits else MIXED_LIMITS

    limits = tuple(solved_with(j, par) for j, par in enumerate(problem.parameters))
    return {"keys": keys, "z_l": z_l, "z_u": z_u, "parameters": solved, "limits": limits,
            "grid": (problem.fps, problem.n_frames, problem.smoothing, elastic_penalty)}


def window_result(problem: Problem, previous: SolveResult, trajectory: np.ndarray, iterations: int,
                   residual: float, elapsed: float) -> SolveResult:
    objective, smoothing, target_viol, violations = evaluate(problem, trajectory)
    return SolveResult(trajectory=trajectory, parameter_names=previous.parameter_names, fps=problem.fps,
                       status=RELAXED if violations else OPTIMAL, message="nothing to re-solve",
                       iterations=iterations, objective=objective, smoothing_objective=smoothing,
                       residual=residual, target_violations=tuple(target_viol), violations=tuple(violations),
                       solve_time=elapsed, warm=previous.warm)
