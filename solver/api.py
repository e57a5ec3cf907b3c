"""Public entry points: solve, solve_window, changed_region."""

from __future__ import annotations

import dataclasses
import time as _time
from typing import Callable, Sequence

import numpy as np

from . import assemble as asm
from .assemble import Stacked, assemble, sample_position
from .ipm import IpmOutcome, IpmState, Rows, feasible_start, initial_state, interior_point, unconstrained_start
from .problem import Problem
from .result import CANCELLED, OPTIMAL, RELAXED, SolveResult, Violation

# A soft limit missed by more than this (relative to the parameter's scale) makes the result "relaxed".
VIOLATION_TOLERANCE = 1e-6
DEFAULT_TOL = 1e-9
DEFAULT_MAX_ITER = 100
DEFAULT_ELASTIC_PENALTY = 1e3
# Windowed solves: how many viseme times beyond the edit on each side, and at least how many seconds.
# Under tight acceleration limits an edit reaches far: in the middle half of the window the curve
# differed from the full solve by 1.3e-3 of the range with 8, 1.1e-4 with 12 (tests/test_solver_reference.py).
DEFAULT_MARGIN_TARGETS = 12
DEFAULT_MARGIN_SECONDS = 0.3
WARM_ITERATIONS = 30


def solve(problem: Problem, *, warm_start: SolveResult | None = None, cancel: Callable[[], bool] | None = None,
          tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER,
          elastic_penalty: float = DEFAULT_ELASTIC_PENALTY) -> SolveResult:
    """Solve the spacetime-constraints problem for all parameters.

    warm_start: a previous result of a similar problem (same frames and parameter names) to start from.
    cancel: called once per iteration; returning True abandons the solve (status "cancelled",
    the current iterate is returned).
    Raises ValueError for bad options; never for a conflicting set of limits (status "relaxed").
    """
    _check_options(problem, tol, max_iter, elastic_penalty)
    start = _time.perf_counter()
    params = list(range(len(problem.parameters)))
    trajectory = np.zeros((problem.n_frames, len(params)))
    if warm_start is not None:
        _check_previous(problem, warm_start)
        # parameters are independent problems: an unchanged one keeps its previous solution exactly
        unchanged = _unchanged_parameters(problem, warm_start, elastic_penalty)
        if unchanged:
            trajectory[:, unchanged] = warm_start.trajectory[:, unchanged]
            params = [j for j in params if j not in set(unchanged)]
    if not params:
        outcome, st = _no_work(warm_start), None
    else:
        st, outcome = _solve_stacked(problem, params, warm_start, cancel, tol, max_iter, elastic_penalty)
        trajectory[:, params] = _unscale(st, outcome.state.x)
    result = _make_result(problem, trajectory, outcome, st, _time.perf_counter() - start,
                          previous=warm_start, elastic_penalty=elastic_penalty)
    return result


def _solve_stacked(problem: Problem, params: list[int], warm_start: SolveResult | None, cancel, tol: float,
                   max_iter: int, elastic_penalty: float) -> tuple[Stacked, IpmOutcome]:
    st = assemble(problem, params=params, elastic_penalty=elastic_penalty)
    outcome = _run(st, warm_start, cancel, tol, max_iter)
    if outcome.status not in ("optimal", "cancelled") and st.fixed.any():
        # the rest poses may conflict with the physical limits: let them give way elastically
        st = assemble(problem, params=params, elastic_penalty=elastic_penalty, pin_rest=False)
        retry = _run(st, None, cancel, tol, max_iter)
        retry.iterations += outcome.iterations
        outcome = retry
    return st, outcome


def _unchanged_parameters(problem: Problem, previous: SolveResult, elastic_penalty: float) -> list[int]:
    memo = previous.warm or {}
    old = memo.get("parameters")
    if old is None or memo.get("grid") != (problem.fps, problem.n_frames, problem.smoothing, elastic_penalty):
        return []
    return [j for j, (a, b) in enumerate(zip(old, problem.parameters)) if a is b or a == b]


def _no_work(previous: SolveResult) -> IpmOutcome:
    return IpmOutcome(state=None, status=previous.status if previous.status in (OPTIMAL, RELAXED) else OPTIMAL,
                      iterations=0, residual=previous.residual, message="nothing changed since the warm start")


def solve_window(problem: Problem, previous: SolveResult, start: float, end: float, *,
                 parameters: Sequence[str] | None = None, margin_targets: int = DEFAULT_MARGIN_TARGETS,
                 margin_seconds: float = DEFAULT_MARGIN_SECONDS, cancel: Callable[[], bool] | None = None,
                 tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER,
                 elastic_penalty: float = DEFAULT_ELASTIC_PENALTY) -> SolveResult:
    """Re-solve only frames near [start, end] s of the named parameters; everything else is `previous`.

    The window grows by `margin_targets` targets (and at least `margin_seconds`) on each side; the two
    frames beyond each edge are pinned to `previous`, so the curve joins it with matching value and
    slope. Use it while a drag is under way, then solve() the whole problem when the gesture ends.
    """
    _check_options(problem, tol, max_iter, elastic_penalty)
    _check_previous(problem, previous)
    if not end >= start:
        raise ValueError(f"end: must be >= start, got start={start!r}, end={end!r}")
    names = problem.parameter_names if parameters is None else list(parameters)
    unknown = [n for n in names if n not in problem.parameter_names]
    if unknown:
        raise ValueError(f"parameters: unknown parameter(s) {', '.join(unknown)}")
    t0 = _time.perf_counter()
    params = [problem.parameter_names.index(n) for n in names]
    trajectory = previous.trajectory.copy()
    if not params:
        return _window_result(problem, previous, trajectory, 0, 0.0, _time.perf_counter() - t0)
    lo, hi = window_frames(problem, params, start, end, margin_targets, margin_seconds)
    pins = {}
    for pi in params:
        for frame in (lo, lo + 1):
            if lo > 0:
                pins[(pi, frame)] = float(previous.trajectory[frame, pi])
        for frame in (hi - 1, hi):
            if hi < problem.n_frames - 1:
                pins[(pi, frame)] = float(previous.trajectory[frame, pi])
    st = assemble(problem, params=params, frame_lo=lo, frame_hi=hi, pins=pins, elastic_penalty=elastic_penalty)
    # a cold start: starting from the previous curve (slacks and duals not centred for the edit) can
    # make the interior point cycle, and a window is small
    outcome = _run(st, None, cancel, tol, max_iter)
    if outcome.status not in ("cancelled",):
        trajectory[lo:hi + 1, params] = _unscale(st, outcome.state.x)
    result = _make_result(problem, trajectory, outcome, st, _time.perf_counter() - t0, previous=previous,
                          elastic_penalty=elastic_penalty, exact=False)
    return dataclasses.replace(result, window=(lo, hi))


def changed_region(old: Problem, new: Problem) -> tuple[list[str], float, float] | None:
    """What an edit changed: (parameter names, start, end) in seconds, or None when a full solve is needed.

    None when the frame grid, the parameter list, or any per-parameter limit changed; an empty
    name list when nothing changed.
    """
    if (old.fps, old.n_frames, old.smoothing) != (new.fps, new.n_frames, new.smoothing):
        return None
    if old.parameter_names != new.parameter_names:
        return None
    names: list[str] = []
    lo, hi = np.inf, -np.inf
    for a, b in zip(old.parameters, new.parameters):
        if a == b:
            continue
        same_limits = all(getattr(a, k) == getattr(b, k) for k in
                          ("accel_limit", "range_sigmas", "rise_limit", "fall_limit", "rest_start", "rest_end"))
        if not same_limits:
            return None
        times = _differing_times(a.targets, b.targets) + _differing_times(a.velocity_constraints,
                                                                           b.velocity_constraints) \
            + _differing_times(a.value_bounds, b.value_bounds)
        if not times:
            continue
        names.append(a.name)
        lo, hi = min(lo, min(times)), max(hi, max(times))
    if not names:
        return [], 0.0, 0.0
    return names, float(lo), float(hi)


# ----------------------------------------------------------------------------- internals


def _differing_times(a: Sequence, b: Sequence) -> list[float]:
    sa, sb = set(a), set(b)
    return [x.time for x in sa ^ sb]


def _check_options(problem: Problem, tol: float, max_iter: int, elastic_penalty: float) -> None:
    if not isinstance(problem, Problem):
        raise ValueError(f"problem: expected a solver.Problem, got {type(problem).__name__}")
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol: must be a positive number, got {tol!r}")
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise ValueError(f"max_iter: must be an integer >= 1, got {max_iter!r}")
    if not (np.isfinite(elastic_penalty) and elastic_penalty > 0):
        raise ValueError(f"elastic_penalty: must be a positive number, got {elastic_penalty!r}")


def _check_previous(problem: Problem, previous: SolveResult) -> None:
    if not isinstance(previous, SolveResult):
        raise ValueError("previous: expected a SolveResult")
    if previous.trajectory.shape != (problem.n_frames, len(problem.parameters)) \
            or list(previous.parameter_names) != problem.parameter_names:
        raise ValueError("previous: result has other frames or parameters than the problem")


def window_frames(problem: Problem, params: Sequence[int], start: float, end: float,
                  margin_targets: int = DEFAULT_MARGIN_TARGETS,
                  margin_seconds: float = DEFAULT_MARGIN_SECONDS) -> tuple[int, int]:
    """First and last frame solve_window re-solves for an edit in [start, end] of parameters `params`
    (indices): `margin_targets` distinct viseme times beyond each side and at least `margin_seconds`,
    plus two frames; to the clip's end where fewer visemes remain."""
    # distinct viseme times: parameters share them, so count each instant once
    times = np.unique(np.round(np.concatenate([[t.time for t in problem.parameters[p].targets] for p in params] + [[]]),
                               9))
    before = times[times < start]
    after = times[times > end]
    t_lo = start - margin_seconds
    t_hi = end + margin_seconds
    if len(before) >= margin_targets:
        t_lo = min(t_lo, before[-margin_targets])
    else:
        t_lo = -np.inf
    if len(after) >= margin_targets:
        t_hi = max(t_hi, after[margin_targets - 1])
    else:
        t_hi = np.inf
    lo = max(0, int(np.floor(t_lo * problem.fps)) - 2) if np.isfinite(t_lo) else 0
    hi = min(problem.n_frames - 1, int(np.ceil(t_hi * problem.fps)) + 2) if np.isfinite(t_hi) else problem.n_frames - 1
    if hi - lo < 6:
        lo, hi = max(0, lo - 3), min(problem.n_frames - 1, hi + 3)
    return lo, hi


def _run(st: Stacked, warm_start: SolveResult | None, cancel, tol: float, max_iter: int) -> IpmOutcome:
    rows = Rows(st)
    warm = None
    if warm_start is not None:
        x0 = ((warm_start.trajectory[:, st.params] - st.offset) / st.scale).T.reshape(-1)
        warm = _match_duals(st, warm_start.warm)
    else:
        x0 = feasible_start(st, rows, unconstrained_start(st))
    state = initial_state(st, rows, x0, warm)
    # a warm start that has not converged by WARM_ITERATIONS is not worth more: restart cold
    outcome = _iterate(st, state, tol, max_iter if warm is None else min(max_iter, WARM_ITERATIONS), cancel)
    if warm is not None and outcome.status not in ("optimal", "cancelled"):
        # a poor warm start must never cost the answer: fall back to a cold start
        state = initial_state(st, rows, unconstrained_start(st))
        cold = _iterate(st, state, tol, max_iter, cancel)
        cold.iterations += outcome.iterations
        outcome = cold
    return outcome


def _iterate(st: Stacked, state: IpmState, tol: float, max_iter: int, cancel) -> IpmOutcome:
    """Interior point with per-parameter convergence: parameters that have converged leave the
    stacked system, so each iteration costs only what the unfinished ones need."""
    full = state.copy()
    H_full = st.n_d2 + st.n_d1
    cur_st, cur = st, state
    var_map, row_map = np.arange(len(state.x)), np.arange(len(st.idx0))
    used = 0
    while True:
        out = interior_point(cur_st, cur, tol=tol, max_iter=max_iter - used, cancel=cancel, split=True)
        used += out.iterations
        _scatter(full, out.state, cur_st, var_map, row_map, H_full)
        if out.status != "partial":
            return IpmOutcome(state=full, status=out.status, iterations=used, residual=out.residual,
                              message=out.message)
        remaining = np.setdiff1d(np.arange(len(cur_st.params)), out.converged)
        sub, vi, ri = asm.subset(cur_st, remaining)
        cur = _gather(out.state, vi, ri, cur_st.n_d2 + cur_st.n_d1, sub.n_d2 + sub.n_d1)
        cur_st, var_map, row_map = sub, var_map[vi], row_map[ri]


def _scatter(full: IpmState, part: IpmState, part_st: Stacked, var_map: np.ndarray, row_map: np.ndarray,
             H_full: int) -> None:
    H = part_st.n_d2 + part_st.n_d1
    full.x[var_map] = part.x
    full.sh[:, row_map[:H]] = part.sh
    full.zh[:, row_map[:H]] = part.zh
    g = row_map[H:] - H_full
    full.ss[:, g] = part.ss
    full.zs[:, g] = part.zs
    full.e[g] = part.e


def _gather(state: IpmState, vi: np.ndarray, ri: np.ndarray, H_old: int, H_new: int) -> IpmState:
    g = ri[H_new:] - H_old
    return IpmState(x=state.x[vi], e=state.e[g], sh=state.sh[:, ri[:H_new]], zh=state.zh[:, ri[:H_new]],
                    ss=state.ss[:, g], zs=state.zs[:, g])


def _row_keys(st: Stacked) -> np.ndarray:
    """A key per row that survives re-solves: (parameter, kind, frame, item) packed in an int64."""
    param = np.asarray(st.params, np.int64)[st.param_row]
    frame = st.idx0 - st.param_row * st.n + st.frame_lo
    return ((param * 8 + st.kind) * (1 << 40) + frame * 4 + st.item % 4).astype(np.int64)


def _match_duals(st: Stacked, warm: dict | None) -> dict | None:
    if not warm:
        return None
    keys = _row_keys(st)
    order = np.argsort(warm["keys"], kind="stable")
    sorted_keys = warm["keys"][order]
    pos = np.clip(np.searchsorted(sorted_keys, keys), 0, max(len(sorted_keys) - 1, 0))
    if len(sorted_keys) == 0:
        return None
    hit = sorted_keys[pos] == keys
    out = {}
    for name in ("z_l", "z_u"):
        values = warm[name][order][pos]
        out[name] = np.where(hit, values, 1e-2)
    return out


def _unscale(st: Stacked, x: np.ndarray) -> np.ndarray:
    return x.reshape(len(st.params), st.n).T * st.scale + st.offset


def _samples(x: np.ndarray, times: np.ndarray, fps: float) -> np.ndarray:
    k, f = asm.sample_positions(times, fps, len(x))
    return (1 - f) * x[k] + f * x[k + 1]


def _sample(traj: np.ndarray, time: float, fps: float) -> float:
    k, f = sample_position(time, fps, traj.shape[0])
    return float((1 - f) * traj[k] + f * traj[k + 1])


def _evaluate(problem: Problem, trajectory: np.ndarray) -> tuple[float, float, list[np.ndarray], list[Violation]]:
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
        for i, v in enumerate(par.velocity_constraints):
            k, _ = sample_position(v.time, fps, len(x))
            vel = (x[k + 1] - x[k]) * fps
            miss = max(0.0, (v.min - vel) if v.min is not None else 0.0, (vel - v.max) if v.max is not None else 0.0)
            if miss > tol * fps:
                violations.append(Violation(par.name, "velocity", i, v.time, float(miss)))
        for i, b in enumerate(par.value_bounds):
            value = _sample(x, b.time, fps)
            miss = max(0.0, (b.min - value) if b.min is not None else 0.0,
                       (value - b.max) if b.max is not None else 0.0)
            if miss > tol:
                violations.append(Violation(par.name, "value_bound", i, b.time, float(miss)))
    return objective, smoothing, target_viol, violations


def _make_result(problem: Problem, trajectory: np.ndarray, outcome: IpmOutcome, st: Stacked | None,
                 elapsed: float, previous: SolveResult | None = None,
                 elastic_penalty: float = DEFAULT_ELASTIC_PENALTY, exact: bool = True) -> SolveResult:
    trajectory = np.where(np.isfinite(trajectory), trajectory, 0.0)
    objective, smoothing, target_viol, violations = _evaluate(problem, trajectory)
    status, message = outcome.status, outcome.message
    if status == "optimal" and violations:
        status = RELAXED
        message = (f"the limits conflict: {len(violations)} soft limit(s) could not be met; "
                   "the physical limits were kept and the total violation minimised")
    warm = None
    if status != CANCELLED:
        warm = _warm_memo(problem, st, outcome, previous, elastic_penalty, exact)
    return SolveResult(
        trajectory=trajectory, parameter_names=tuple(problem.parameter_names), fps=problem.fps,
        status=status, message=message, iterations=outcome.iterations, objective=float(objective),
        smoothing_objective=float(smoothing), residual=outcome.residual,
        target_violations=tuple(target_viol), violations=tuple(violations), solve_time=elapsed, warm=warm,
    )


def _warm_memo(problem: Problem, st: Stacked | None, outcome: IpmOutcome, previous: SolveResult | None,
               elastic_penalty: float, exact: bool = True) -> dict:
    """What a later warm start needs: the problem's parameters and the duals of every row."""
    parts = []
    if previous is not None and previous.warm and len(previous.warm.get("keys", ())):
        keys = previous.warm["keys"]
        # keep the previous duals of the parameters that were not re-solved here
        keep = ~np.isin(keys // (8 << 40), np.asarray(st.params if st is not None else [], np.int64))
        parts.append((keys[keep], previous.warm["z_l"][keep], previous.warm["z_u"][keep]))
    if st is not None:
        parts.append((_row_keys(st), outcome.state.z_lower, outcome.state.z_upper))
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
    else:
        old = (previous.warm or {}).get("parameters") if previous is not None else None
        redone = set(st.params) if st is not None else set()
        solved = tuple(None if (old is None or j in redone) else old[j] for j in range(len(problem.parameters)))
    return {"keys": keys, "z_l": z_l, "z_u": z_u, "parameters": solved,
            "grid": (problem.fps, problem.n_frames, problem.smoothing, elastic_penalty)}


def _window_result(problem: Problem, previous: SolveResult, trajectory: np.ndarray, iterations: int,
                   residual: float, elapsed: float) -> SolveResult:
    objective, smoothing, target_viol, violations = _evaluate(problem, trajectory)
    return SolveResult(trajectory=trajectory, parameter_names=previous.parameter_names, fps=problem.fps,
                       status=RELAXED if violations else OPTIMAL, message="nothing to re-solve",
                       iterations=iterations, objective=objective, smoothing_objective=smoothing,
                       residual=residual, target_violations=tuple(target_viol), violations=tuple(violations),
                       solve_time=elapsed, warm=previous.warm)
