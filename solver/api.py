"""Public entry points: solve, solve_window, changed_region."""

from __future__ import annotations

import dataclasses
import time as _time
from collections import Counter
from typing import Callable, Sequence

import numpy as np

from . import pieces
from .assemble import Stacked, assemble, rest_pins, target_arrays
from .driver import run, unscale
from .hard_limits import keep_hard_limits
from .evaluate import DEFAULT_ELASTIC_PENALTY, HARD_TOLERANCE, hard_violation, make_result, window_result
from .ipm import IpmOutcome
from .problem import Parameter, Problem
from .result import OPTIMAL, SolveResult

DEFAULT_TOL = 1e-9
DEFAULT_MAX_ITER = 100
# Windowed solves: how many viseme times beyond the edit on each side, and at least how many seconds.
# Under tight acceleration limits an edit reaches far: in the middle half of the window the curve
# differed from the full solve by 1.3e-3 of the range with 8, 1.1e-4 with 12 (tests/test_solver_reference.py).
DEFAULT_MARGIN_TARGETS = 12
DEFAULT_MARGIN_SECONDS = 0.3


def solve(problem: Problem, *, warm_start: SolveResult | None = None, cancel: Callable[[], bool] | None = None,
          tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER,
          elastic_penalty: float = DEFAULT_ELASTIC_PENALTY, piece_threshold: int | None = None,
          piece_frames: int = pieces.PIECE_FRAMES) -> SolveResult:
    """Solve the spacetime-constraints problem for all parameters.

    warm_start: a previous result of a similar problem (same frames and parameter names) to start from.
    cancel: called once per iteration; returning True abandons the solve (status "cancelled",
    the current iterate is returned).
    piece_threshold: a clip of more frames than this (default pieces.PIECE_THRESHOLD) is solved in
    overlapping pieces of about `piece_frames` frames, joined at pinned frames (solver/pieces.py):
    memory and time grow linearly with its length; max_iter then applies to each piece, and
    `iterations` is their sum.
    Raises ValueError for bad options; never for a conflicting set of limits (status "relaxed").
    """
    _check_options(problem, tol, max_iter, elastic_penalty)
    for value, where in ((piece_threshold, "piece_threshold"), (piece_frames, "piece_frames")):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 8):
            raise ValueError(f"{where}: must be an integer >= 8, got {value!r}")
    start = _time.perf_counter()
    params = list(range(len(problem.parameters)))
    trajectory = np.zeros((problem.n_frames, len(params)))
    if warm_start is not None:
        _check_previous(problem, warm_start)
        # parameters are independent problems: an unchanged one keeps its previous solution exactly
        unchanged = set(_unchanged_parameters(problem, warm_start, elastic_penalty, tol))
        if unchanged:
            trajectory[:, sorted(unchanged)] = warm_start.trajectory[:, sorted(unchanged)]
            params = [j for j in params if j not in unchanged]
    duals = None
    if not params:
        outcome, st = _no_work(warm_start), None
    elif pieces.needs_pieces(problem, piece_threshold):
        limits_changed = _limits_changed(problem, warm_start, params)
        pin_rest = not _rests_conflict(problem, params)

        def solve_range(lo: int, hi: int, pins: dict) -> tuple[Stacked, IpmOutcome]:
            return _solve_stacked(problem, params, warm_start, cancel, tol, max_iter, elastic_penalty, limits_changed,
                                  frame_lo=lo, frame_hi=hi, pins=pins, pin_rest=pin_rest)

        joined = pieces.solve_pieces(problem, params, solve_range, piece_frames=piece_frames)
        outcome, st, duals = joined.outcome, None, (params, *joined.duals)
        trajectory[:, params] = joined.trajectory
    else:
        limits_changed = _limits_changed(problem, warm_start, params)
        st, outcome = _solve_stacked(problem, params, warm_start, cancel, tol, max_iter, elastic_penalty,
                                     limits_changed)
        trajectory[:, params] = unscale(st, outcome.state.x)
    return make_result(problem, trajectory, outcome, st, _time.perf_counter() - start,
                       previous=warm_start, elastic_penalty=elastic_penalty, tol=tol, duals=duals)


def _solve_stacked(problem: Problem, params: list[int], warm_start: SolveResult | None, cancel, tol: float,
                   max_iter: int, elastic_penalty: float, limits_changed: bool = False, *, frame_lo: int = 0,
                   frame_hi: int | None = None, pins: dict | None = None,
                   pin_rest: bool | None = None) -> tuple[Stacked, IpmOutcome]:
    """The whole clip, or frames frame_lo..frame_hi with `pins` held (a piece of a long clip)."""
    pin_rest = not _rests_conflict(problem, params) if pin_rest is None else pin_rest
    frames = dict(frame_lo=frame_lo, frame_hi=frame_hi, pins=pins)
    st = assemble(problem, params=params, elastic_penalty=elastic_penalty, pin_rest=pin_rest, **frames)
    outcome = run(st, warm_start, cancel, tol, max_iter, limits_changed=limits_changed)
    # (on the whole clip the only pins are the rest poses; a piece's also hold its join)
    rests_pinned = pin_rest and bool(rest_pins(problem, params, frame_lo, st.frame_lo + st.n - 1))
    pinned_conflict = rests_pinned and hard_violation(problem, params, unscale(st, outcome.state.x)) > HARD_TOLERANCE
    left = max_iter - outcome.iterations
    if rests_pinned and outcome.status != "cancelled" and left > 0 and \
            (outcome.status != "optimal" or pinned_conflict):
        # the rest poses conflict with the physical limits: let them give way elastically
        soft = assemble(problem, params=params, elastic_penalty=elastic_penalty, pin_rest=False, **frames)
        retry = run(soft, None, cancel, tol, left)
        retry.iterations += outcome.iterations
        if retry.status in ("optimal", "cancelled") or outcome.status != "optimal":
            st, outcome, pin_rest = soft, retry, False
    return st, keep_hard_limits(problem, st, outcome, pins=pins, pin_rest=pin_rest, cancel=cancel, tol=tol)


def _limits_changed(problem: Problem, previous: SolveResult | None, params) -> bool:
    """Whether a parameter to solve has other whole-clip limits than the previous result was solved
    with (the constraint slider): a warm start is then far from the answer in every frame."""
    if previous is None:
        return False
    old = (previous.warm or {}).get("limits")
    if old is None or len(old) != len(problem.parameters):
        return False
    return any(old[j] is not None and old[j] != problem.parameters[j].limits for j in params)


def _rests_conflict(problem: Problem, params: list[int]) -> bool:
    """True when two rest values cannot both be held within the physical limits: going from rest to
    rest over the clip covers at most accel_limit * T^2 / 4 (accelerate, then brake), and with a
    velocity limit v at most v * (T - v / accel_limit) (accelerate to v, cruise, brake). Pinning them
    would leave the interior point nothing feasible to find."""
    T = max(problem.duration - 3.0 / problem.fps, 1.0 / problem.fps)
    for pi in params:
        par = problem.parameters[pi]
        if par.rest_start is None or par.rest_end is None:
            continue
        gap = par.rest_end - par.rest_start
        vel = par.rise_limit if gap > 0 else par.fall_limit
        if abs(gap) > _longest_travel(par.accel_limit, vel, T):
            return True
    return False


def _longest_travel(accel: float | None, vel: float | None, T: float) -> float:
    """How far a curve at rest at both ends of T seconds can go within |S''| <= accel and |S'| <= vel."""
    if accel is None:
        return np.inf if vel is None else vel * T
    if accel <= 0:
        return 0.0
    if vel is None or T < 2.0 * vel / accel:  # the peak velocity accel * T / 2 stays below vel
        return accel * T * T / 4
    return vel * (T - vel / accel)


def _unchanged_parameters(problem: Problem, previous: SolveResult, elastic_penalty: float, tol: float) -> list[int]:
    memo = previous.warm or {}
    old = memo.get("parameters")
    if old is None or memo.get("grid") != (problem.fps, problem.n_frames, problem.smoothing, elastic_penalty) \
            or memo.get("tol", np.inf) > tol:
        return []
    return [j for j, (a, b) in enumerate(zip(old, problem.parameters)) if a is b or a == b]


def _no_work(previous: SolveResult) -> IpmOutcome:
    # only converged results are ever reused (see _warm_memo), so the previous status carries over
    return IpmOutcome(state=None, status=OPTIMAL, iterations=0, residual=previous.residual,
                      message="nothing changed since the warm start")


def solve_window(problem: Problem, previous: SolveResult, start: float, end: float, *,
                 parameters: Sequence[str] | None = None, margin_targets: int = DEFAULT_MARGIN_TARGETS,
                 margin_seconds: float = DEFAULT_MARGIN_SECONDS, cancel: Callable[[], bool] | None = None,
                 tol: float = DEFAULT_TOL, max_iter: int = DEFAULT_MAX_ITER,
                 elastic_penalty: float = DEFAULT_ELASTIC_PENALTY) -> SolveResult:
    """Re-solve only frames near [start, end] s of the named parameters; everything else is `previous`.

    The window grows by `margin_targets` distinct viseme times (and at least `margin_seconds`) on each
    side; its first two and last two frames are pinned to `previous` (unless they are the clip's ends),
    so the curve joins it with matching value and slope. Use it while a drag is under way, then solve()
    the whole problem when the gesture ends. The status is the window's, or the previous result's
    when that one had not converged; `cancel` may raise, and its exception propagates.
    """
    _check_options(problem, tol, max_iter, elastic_penalty)
    _check_previous(problem, previous)
    start, end = _finite(start, "start"), _finite(end, "end")
    if not end >= start:
        raise ValueError(f"end: must be >= start, got start={start!r}, end={end!r}")
    if isinstance(margin_targets, bool) or not isinstance(margin_targets, (int, np.integer)) or margin_targets < 1:
        raise ValueError(f"margin_targets: must be an integer >= 1, got {margin_targets!r}")
    if _finite(margin_seconds, "margin_seconds") < 0:
        raise ValueError(f"margin_seconds: must be >= 0, got {margin_seconds!r}")
    if isinstance(parameters, str):
        raise ValueError("parameters: expected a list of parameter names, got a string")
    names = problem.parameter_names if parameters is None else list(parameters)
    unknown = [n for n in names if n not in problem.parameter_names]
    if unknown:
        raise ValueError(f"parameters: unknown parameter(s) {', '.join(unknown)}")
    t0 = _time.perf_counter()
    params = [problem.parameter_names.index(n) for n in names]
    trajectory = previous.trajectory.copy()
    if not params:
        return window_result(problem, previous, trajectory, 0, 0.0, _time.perf_counter() - t0)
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
    # warm: the previous curve with its duals (a start from the curve alone, duals not centred, made
    # the interior point cycle); run() restarts cold when that does not converge quickly
    outcome = run(st, previous, cancel, tol, max_iter, limits_changed=_limits_changed(problem, previous, params))
    outcome = keep_hard_limits(problem, st, outcome, pins=pins, cancel=cancel, tol=tol,
                               anchor=previous.trajectory[lo:hi + 1, params])
    if outcome.status not in ("cancelled",):
        trajectory[lo:hi + 1, params] = unscale(st, outcome.state.x)
    result = make_result(problem, trajectory, outcome, st, _time.perf_counter() - t0, previous=previous,
                         elastic_penalty=elastic_penalty, exact=False, tol=tol)
    if result.success and not previous.success:
        result = dataclasses.replace(result, status=previous.status,
                                     message=f"window solved, but the previous result was {previous.status}")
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
        if a is b:
            continue
        if a.limits != b.limits:
            return None
        times = _differing_target_times(a, b) + _differing_times(a.velocity_constraints,
                                                                           b.velocity_constraints) \
            + _differing_times(a.value_bounds, b.value_bounds)
        if not times:
            continue
        names.append(a.name)
        lo, hi = min(lo, min(times)), max(hi, max(times))
    if not names:
        return [], 0.0, 0.0
    return names, float(lo), float(hi)


def _differing_target_times(a: Parameter, b: Parameter) -> list[float]:
    """Times of the targets that differ: on the cached target arrays when the counts agree (a drag
    moves targets, it does not add them; hashing thousands of Targets per drag cost ~15 ms)."""
    if len(a.targets) != len(b.targets):
        return _differing_times(a.targets, b.targets)
    ta, tb = target_arrays(a), target_arrays(b)
    differ = np.zeros(len(a.targets), bool)
    for x, y in zip(ta, tb):
        differ |= ~((x == y) | (np.isnan(x) & np.isnan(y)))
    return [float(t) for t in np.concatenate([ta[0][differ], tb[0][differ]])]


def _differing_times(a: Sequence, b: Sequence) -> list[float]:
    """Times of the items that differ, counting duplicates and order (indices matter for violations)."""
    if list(a) == list(b):
        return []
    diff = (Counter(a) - Counter(b)) + (Counter(b) - Counter(a))
    times = [x.time for x in diff]
    if not times:  # same items in another order
        times = [x.time for x, y in zip(a, b) if x != y]
    return times


def _finite(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _check_options(problem: Problem, tol: float, max_iter: int, elastic_penalty: float) -> None:
    if not isinstance(problem, Problem):
        raise ValueError(f"problem: expected a solver.Problem, got {type(problem).__name__}")
    if not _finite(tol, "tol") > 0:
        raise ValueError(f"tol: must be a positive number, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter: must be an integer >= 1, got {max_iter!r}")
    if not _finite(elastic_penalty, "elastic_penalty") > 0:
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
