"""Solving a stacked system: semismooth Newton first where it pays (warm starts, exact targets), the
interior point for what it leaves; cold and warm starts, per-parameter convergence."""

from __future__ import annotations

import numpy as np

from . import assemble as asm
from .assemble import Stacked
from .ipm import IpmOutcome, IpmState, Rows, feasible_start, initial_state, interior_point, unconstrained_start
from .result import RELAXED, SolveResult
from .ssn import solve_ssn

# A warm start that has not converged by then is not worth more: restart cold.
WARM_ITERATIONS = 30
# Semismooth Newton budgets (factorizations) before the unfinished parameters go to the interior point.
COLD_NEWTON = 0  # measured: a cold Newton attempt costs more than it saves; 0 still catches parameters whose limits are all inactive
WARM_NEWTON = 40
# ... and at most this many of them counted by the share of parameters they ran on: about what the
# warm interior point needs (10-20 iterations), beyond which handing over is cheaper.
WARM_WORK = 12.0
# ... and after a change of the whole-clip limits (the constraint slider): the warm start is off in every
# frame, and with several parameters Newton rarely finished them all (measured, 600-3600 frames x 12,
# acceleration limits x0.8 / x1.5: warm took 35-49 steps where a cold solve took 14-23 iterations); a
# single parameter still finishes in about 3 steps (cold: 8-15).
LIMITS_WORK = 3.0
# With exact soft rows (sigma 0 targets) semismooth Newton gets this budget, cold or warm: the interior
# point stalls on them (measured: 100 iterations, then "converged to reduced accuracy" 4e-4 to 2e-3 of
# the range off Clarabel/PIQP; Newton matched them in 26-57 steps on 4 of 5 such problems).
EXACT_NEWTON = 60
# Newton steps allowed for polishing the interior point's answer where soft rows are exact.
POLISH_NEWTON = 10
# Newton steps for finishing a stalled interior point (measured: 13-14 where it stalls).
STALLED_NEWTON = 30
# A previous result that missed more than this share of the soft rows skips semismooth Newton.
WIDELY_RELAXED = 0.02


def run(st: Stacked, warm_start: SolveResult | None, cancel, tol: float, max_iter: int, *,
        limits_changed: bool = False) -> IpmOutcome:
    """Semismooth Newton first (fast where few limits are active, and from a warm start); the
    parameters it has not finished within its budget go to the interior point. A warm start from a
    result that missed many soft limits goes straight to the interior point: there the elastic rows'
    linear pieces leave Newton little curvature, and it rarely finished (measured: random conflicting
    problems missing 40% of their ranges); a few misses, as in real utterances, are no trouble."""
    warm = None
    if warm_start is not None:
        frames = slice(st.frame_lo, st.frame_lo + st.n)
        x0 = ((warm_start.trajectory[frames, st.params] - st.offset) / st.scale).T.reshape(-1)
        warm = _match_duals(st, warm_start.warm)
    else:
        x0 = unconstrained_start(st)
    if warm is not None and _widely_relaxed(warm_start, st):
        return _polish_exact_rows(st, _run_ipm(st, x0, warm, cancel, tol, max_iter), tol, max_iter, cancel)
    y0 = None if warm is None else warm["z_u"] - warm["z_l"]
    budget, work = _newton_budget(st, warm is not None, max_iter, limits_changed)
    fast = solve_ssn(st, x0, y0, tol=tol, max_newton=budget, max_work=work, cancel=cancel)
    state = state_from_multipliers(st, fast.x, fast.y)
    if fast.status == "cancelled":
        return IpmOutcome(state=state, status="cancelled", iterations=fast.iterations, residual=np.inf,
                          message="cancelled")
    if fast.status == "optimal":
        return IpmOutcome(state=state, status="optimal", iterations=fast.iterations, residual=fast.residual,
                          message=f"semismooth Newton: {fast.message}")
    return _hand_over(st, fast, state, x0, warm, cancel, tol, max_iter)


def _newton_budget(st: Stacked, warm: bool, max_iter: int, limits_changed: bool = False) -> tuple[int, float]:
    """Factorizations semismooth Newton may use, and the same counted by the share of parameters
    they ran on. Exact soft rows (sigma 0) stall the interior point, so there Newton gets a real try."""
    if np.any(st.soft & (st.lo == st.hi)):
        budget = min(max_iter, EXACT_NEWTON)
        return budget, float(budget)
    if warm:
        return min(max_iter, WARM_NEWTON), LIMITS_WORK if limits_changed else WARM_WORK
    budget = min(max_iter, COLD_NEWTON)
    return budget, float(budget)


def _hand_over(st: Stacked, fast, state: IpmState, x0: np.ndarray, warm: dict | None, cancel, tol: float,
               max_iter: int) -> IpmOutcome:
    """The interior point for the parameters semismooth Newton did not finish (from the original
    start: Newton's unfinished iterate is no better a start), merged into Newton's state."""
    left = max_iter - fast.iterations
    if left <= 0:
        return IpmOutcome(state=state, status="max_iterations", iterations=fast.iterations,
                          residual=fast.residual, message=f"iteration limit reached: {fast.message}")
    rest = np.flatnonzero(~fast.converged)
    if len(rest) == len(st.params):
        outcome = _run_ipm(st, x0, warm, cancel, tol, left)
        outcome.iterations += fast.iterations
        return _polish_exact_rows(st, outcome, tol, max_iter, cancel)
    sub, vi, ri = asm.subset(st, rest)
    sub_warm = None if warm is None else {k: warm[k][ri] for k in ("z_l", "z_u")}
    outcome = _run_ipm(sub, x0[vi], sub_warm, cancel, tol, left)
    outcome.iterations += fast.iterations
    _scatter(state, outcome.state, sub, vi, ri, st.n_hard)
    outcome.state = state
    outcome.residual = max(outcome.residual, fast.residual if np.isfinite(fast.residual) else 0.0)
    return _polish_exact_rows(st, outcome, tol, max_iter, cancel)


def _polish_exact_rows(st: Stacked, outcome: IpmOutcome, tol: float, max_iter: int, cancel) -> IpmOutcome:
    """Semismooth Newton from the interior point's answer for the parameters with exact soft rows
    (sigma 0: lo == hi). There the interior point stops "converged" but measurably off (values 4e-4
    of the range, objective 5e-2 relative, against Clarabel and PIQP), while Newton, started from its
    point and duals, lands on the vertex in a few steps. Kept only when every such parameter converges."""
    exact = st.soft & (st.lo == st.hi)
    left = max_iter - outcome.iterations
    if outcome.status != "optimal" or not exact.any() or left <= 0:
        return outcome
    params = np.unique(st.param_row[exact])
    if len(params) < len(st.params):
        sub, vi, ri = asm.subset(st, params)
    else:
        sub, vi, ri = st, np.arange(len(outcome.state.x)), np.arange(len(st.lo))
    y = (outcome.state.z_upper - outcome.state.z_lower)[ri]
    fast = solve_ssn(sub, outcome.state.x[vi], y, tol=tol, max_newton=min(POLISH_NEWTON, left),
                     max_work=POLISH_NEWTON, cancel=cancel)
    outcome.iterations += fast.iterations
    if fast.status == "optimal":
        _scatter(outcome.state, state_from_multipliers(sub, fast.x, fast.y), sub, vi, ri, st.n_hard)
        outcome.message += f"; polished by semismooth Newton ({fast.iterations} steps)"
    return outcome


def _widely_relaxed(previous: SolveResult, st: Stacked) -> bool:
    if previous.status != RELAXED:
        return False
    n_soft = int(st.soft.sum())
    return len(previous.violations) > max(3, WIDELY_RELAXED * n_soft)


def _run_ipm(st: Stacked, x0: np.ndarray, warm: dict | None, cancel, tol: float, max_iter: int) -> IpmOutcome:
    rows = Rows(st)
    if warm is None:
        x0 = feasible_start(st, rows, x0)
    state = initial_state(st, rows, x0, warm)
    outcome = _iterate(st, state, tol, max_iter if warm is None else min(max_iter, WARM_ITERATIONS), cancel)
    outcome = _finish_stalled(st, outcome, tol, max_iter, cancel)
    left = max_iter - outcome.iterations
    if warm is not None and outcome.status not in ("optimal", "cancelled") and left > 0:
        # a poor warm start must never cost the answer: fall back to a cold start (within max_iter)
        state = initial_state(st, rows, feasible_start(st, rows, unconstrained_start(st)))
        cold = _finish_stalled(st, _iterate(st, state, tol, left, cancel), tol, left, cancel)
        cold.iterations += outcome.iterations
        outcome = cold
    return outcome


def _finish_stalled(st: Stacked, outcome: IpmOutcome, tol: float, max_iter: int, cancel) -> IpmOutcome:
    """Semismooth Newton from a stalled interior point (residuals tiny, complementarity stuck)."""
    if outcome.status != "stalled":
        return outcome
    left = max_iter - outcome.iterations
    if left > 0:
        y = outcome.state.z_upper - outcome.state.z_lower
        fast = solve_ssn(st, outcome.state.x, y, tol=tol, max_newton=min(left, STALLED_NEWTON),
                         max_work=STALLED_NEWTON, cancel=cancel)
        outcome.iterations += fast.iterations
        if fast.status == "optimal":
            return IpmOutcome(state=state_from_multipliers(st, fast.x, fast.y), status="optimal",
                              iterations=outcome.iterations, residual=fast.residual,
                              message=f"{outcome.message}; finished by semismooth Newton ({fast.iterations} steps)")
    outcome.status = "max_iterations"
    return outcome


def state_from_multipliers(st: Stacked, x: np.ndarray, y: np.ndarray) -> IpmState:
    """The interior point's view of a semismooth Newton solution: duals z_upper - z_lower = y, and
    the slacks and elastic variables measured at x (a violated soft row has e = miss / g and a zero
    slack on its violated side), so the state satisfies the interior point's equality constraints."""
    H = st.n_hard
    cx = Rows(st).mul(x)
    lo, hi = st.lo, st.hi
    has_l, has_u = np.isfinite(lo), np.isfinite(hi)
    d_lo = np.where(has_l, cx - np.where(has_l, lo, 0.0), 1.0)  # signed distance above lo
    d_hi = np.where(has_u, np.where(has_u, hi, 0.0) - cx, 1.0)
    z_l, z_u = np.maximum(-y, 0.0), np.maximum(y, 0.0)
    g = 1.0 / st.rho[H:]
    e = np.maximum(0.0, np.maximum(-d_lo[H:], -d_hi[H:])) / g
    ss = np.stack([d_lo[H:] + g * e, d_hi[H:] + g * e, e])
    zs = np.stack([z_l[H:], z_u[H:], np.maximum(1.0 - g * (z_l[H:] + z_u[H:]), 0.0)])
    sh = np.stack([np.maximum(d_lo[:H], 0.0), np.maximum(d_hi[:H], 0.0)])
    return IpmState(x=x, e=e, sh=sh, zh=np.stack([z_l[:H], z_u[:H]]), ss=ss, zs=zs)


def _iterate(st: Stacked, state: IpmState, tol: float, max_iter: int, cancel) -> IpmOutcome:
    """Interior point with per-parameter convergence: parameters that have converged leave the
    stacked system, so each iteration costs only what the unfinished ones need."""
    full = state.copy()
    H_full = st.n_hard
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
        cur = _gather(out.state, vi, ri, cur_st.n_hard, sub.n_hard)
        cur_st, var_map, row_map = sub, var_map[vi], row_map[ri]


def _scatter(full: IpmState, part: IpmState, part_st: Stacked, var_map: np.ndarray, row_map: np.ndarray,
             H_full: int) -> None:
    H = part_st.n_hard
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


def row_keys(st: Stacked) -> np.ndarray:
    """A key per row that survives re-solves: (parameter, kind, frame, item) packed in an int64."""
    param = np.asarray(st.params, np.int64)[st.param_row]
    frame = st.idx0 - st.param_row * st.n + st.frame_lo
    return ((param * 8 + st.kind) * (1 << 40) + frame * 4 + st.item % 4).astype(np.int64)


def _match_duals(st: Stacked, warm: dict | None) -> dict | None:
    if not warm:
        return None
    keys = row_keys(st)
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


def unscale(st: Stacked, x: np.ndarray) -> np.ndarray:
    return x.reshape(len(st.params), st.n).T * st.scale + st.offset
