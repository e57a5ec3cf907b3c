"""Running the interior point on a stacked system: cold and warm starts, per-parameter convergence."""

from __future__ import annotations

import numpy as np

from . import assemble as asm
from .assemble import Stacked
from .ipm import IpmOutcome, IpmState, Rows, feasible_start, initial_state, interior_point, unconstrained_start
from .result import SolveResult

# A warm start that has not converged by then is not worth more: restart cold.
WARM_ITERATIONS = 30


def run(st: Stacked, warm_start: SolveResult | None, cancel, tol: float, max_iter: int) -> IpmOutcome:
    rows = Rows(st)
    warm = None
    if warm_start is not None:
        frames = slice(st.frame_lo, st.frame_lo + st.n)
        x0 = ((warm_start.trajectory[frames, st.params] - st.offset) / st.scale).T.reshape(-1)
        warm = _match_duals(st, warm_start.warm)
    else:
        x0 = feasible_start(st, rows, unconstrained_start(st))
    state = initial_state(st, rows, x0, warm)
    outcome = _iterate(st, state, tol, max_iter if warm is None else min(max_iter, WARM_ITERATIONS), cancel)
    left = max_iter - outcome.iterations
    if warm is not None and outcome.status not in ("optimal", "cancelled") and left > 0:
        # a poor warm start must never cost the answer: fall back to a cold start (within max_iter)
        state = initial_state(st, rows, feasible_start(st, rows, unconstrained_start(st)))
        cold = _iterate(st, state, tol, left, cancel)
        cold.iterations += outcome.iterations
        outcome = cold
    return outcome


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
