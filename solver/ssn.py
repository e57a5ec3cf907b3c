"""Proximal augmented Lagrangian with semismooth Newton inner solves (the fast path).

Same stacked, scaled system as the interior point (`assemble.Stacked`):

    min 1/2 x^T Q x + q^T x + sum_soft rho_j dist(c_j x, [lo_j, hi_j])
    s.t. lo_j <= c_j x <= hi_j for the hard rows, pinned variables held.

Each outer step minimises the augmented Lagrangian

    phi(x) = 1/2 x^T Q x + q^T x + eps/2 |x - xbar|^2 + sum_j psi_j(c_j x + y_j / r_j)

where psi_j is r_j/2 dist^2 to [lo_j, hi_j] for a hard row and its Moreau envelope of rho_j dist
(a Huber function) for a soft row. phi is piecewise quadratic: its generalised Hessian
Q + eps I + C^T diag(r_j active_j) C is pentadiagonal like the interior point's, and an exact line
search on the piecewise linear phi' makes Newton finish in a few steps once the active set settles.
Unlike the interior point it needs factorizations only while the active set changes, and a warm
start (previous x and multipliers y) is usually one or two Newton steps from the answer.

The multipliers y_j = z_upper - z_lower of the interior point, so both methods share warm starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from .assemble import Stacked, subset
from .ipm import Rows, _PerParameter, band_matrix, factor_banded, q_mul

# Proximal weight eps (scaled units): keeps phi strongly convex where Q is only semidefinite (frames
# without targets). Measured: 1e-5 doubled the outer steps, 1e-3 stopped convergence within 40.
PROXIMAL = 1e-7
# Penalty r per row: start, growth where a row's residual fell less than 4x in an outer step, cap.
# Measured on warm edits: starting at 1e2 took 30 steps where 1e4 took 18 (1e5 17, 1e6 22).
PENALTY_START = 1e4
PENALTY_MAX = 1e8
PENALTY_GROWTH = 10.0
# A row whose residual fell by less than this factor in an outer step gets a higher penalty.
PENALTY_SLOW = 0.25
MAX_OUTER = 40
MAX_NEWTON = 60
# Longest step along a Newton direction (the exact line search may go past t = 1 where rows switch off).
MAX_STEP = 10.0
# Relative step below which a parameter has stalled (round-off) in an inner solve.
STALL_STEP = 1e-14
# Step length below which a row's state change counts as at t = 0+ (ties at kinks).
TIE_STEP = 1e-12


@dataclass
class SsnOutcome:
    x: np.ndarray
    y: np.ndarray  # multiplier per row (positive: pushing against the upper bound)
    status: str  # optimal | max_iterations | cancelled | failed
    iterations: int  # Newton steps (factorizations)
    residual: float
    message: str
    converged: np.ndarray  # bool per parameter position


class _Limits:
    """Per row: the bounds (+-inf where there is none), the soft rows and their penalty caps."""

    def __init__(self, st: Stacked) -> None:
        self.lo, self.hi = st.lo, st.hi
        self.soft = st.soft
        self.cap = np.where(st.soft, st.rho, np.inf)
        self.neg_cap = -self.cap
        self.param_row = st.param_row
        self.P = len(st.params)


def _project(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(u, lo), hi)


def _row_derivative(u: np.ndarray, r: np.ndarray, lim: _Limits) -> tuple[np.ndarray, np.ndarray]:
    """g = psi'(u) and the generalised second derivative (r where the row is active, else 0)."""
    d = u - _project(u, lim.lo, lim.hi)
    raw = r * d
    g = np.minimum(np.maximum(raw, lim.neg_cap), lim.cap)
    gp = np.where((raw != 0.0) & (np.abs(raw) < lim.cap), r, 0.0)
    return g, gp


def _line_search(D0: np.ndarray, S0: np.ndarray, u: np.ndarray, delta: np.ndarray, r: np.ndarray,
                 lim: _Limits) -> np.ndarray:
    """Per parameter, the root of the piecewise linear, increasing phi_p'(t) along the Newton direction
    (the parameters are independent problems, so each takes its own exact step).

    D0 = phi_p'(0) < 0, S0 = phi_p''(0+). A row's slope r delta^2 switches on or off where u + t delta
    crosses one of its breakpoints (lo, hi; for soft rows also lo - cap/r and hi + cap/r)."""
    t_newton = -D0 / S0
    # the step never exceeds `bound` (twice the Newton step, at most MAX_STEP): phi' < 0 up to the
    # root, so stopping there is still a decrease, and breakpoints beyond it do not matter
    bound = np.minimum(2.0 * t_newton, MAX_STEP)
    # rows whose path u .. u + bound delta contains a breakpoint: the hard limits' bounds, and for soft
    # rows the whole elastic band [lo - w, hi + w] (a cheap superset, refined below)
    end = u + bound[lim.param_row] * delta
    a, b = np.minimum(u, end), np.maximum(u, end)
    w_all = lim.cap / r
    near = (b > lim.lo - w_all) & (a < lim.hi + w_all) & ((a < lim.lo) | (b > lim.hi) | lim.soft)
    cand = np.flatnonzero(near & (delta != 0.0))
    if len(cand) == 0:
        return np.minimum(t_newton, bound)
    um, dm, rm = u[cand], delta[cand], r[cand]
    lo, hi = lim.lo[cand], lim.hi[cand]
    pid = lim.param_row[cand]
    w = w_all[cand]  # inf for hard rows
    limit = bound[pid]
    ts, dslope, owner = [], [], []
    sign_d2 = np.sign(dm) * dm * dm
    # breakpoints and the jump of psi'' (right minus left) at each
    for bp, jump in ((lo - w, rm), (lo, -rm), (hi, rm), (hi + w, -rm)):
        with np.errstate(invalid="ignore"):
            t = (bp - um) / dm
        # rows crossing within TIE_STEP are counted in S0 already (their state at 0+)
        ok = np.flatnonzero((t > TIE_STEP) & (t < limit))  # nan fails both tests
        if len(ok):
            ts.append(t[ok])
            dslope.append((sign_d2 * jump)[ok])
            owner.append(pid[ok])
    if not ts:
        return np.minimum(t_newton, bound)
    t, ds, own = np.concatenate(ts), np.concatenate(dslope), np.concatenate(owner)
    # only parameters with a breakpoint before their Newton point need the root search: for the
    # others no row changes state on the way, and the Newton step is exact
    cut = np.zeros(len(D0), bool)
    cut[own[t < t_newton[own]]] = True
    if not cut.any():
        return np.minimum(t_newton, bound)
    keep = cut[own]
    out = t_newton.copy()
    params = np.flatnonzero(cut)
    out[params] = _roots(D0[params], S0[params], t[keep], ds[keep], np.searchsorted(params, own[keep]))
    return np.minimum(out, bound)


def _roots(D0: np.ndarray, S0: np.ndarray, t: np.ndarray, ds: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Per group g, the root of phi_g'(t) = D0[g] + the integral of a slope that starts at S0[g] and
    jumps by ds[k] at t[k] (the k with group[k] == g, in any order). Each group is a row of a padded
    table, so its cumulative sums never run into another group's (their magnitudes differ by orders,
    and the round-off of one would swamp another)."""
    order = np.lexsort((t, group))
    t, ds, group = t[order], ds[order], group[order]
    G = len(D0)
    counts = np.bincount(group, minlength=G)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    col = np.arange(len(t)) - first[group]
    K = int(counts.max())
    # padding: a breakpoint at the group's last time with no jump (a segment of length 0)
    T = np.repeat(t[first + counts - 1][:, None], K, axis=1)
    T[group, col] = t
    DS = np.zeros((G, K))
    DS[group, col] = ds
    before = S0[:, None] + np.cumsum(DS, axis=1) - DS  # the slope on the segment ending at T[:, k]
    seg = np.diff(T, axis=1, prepend=0.0)
    values = D0[:, None] + np.cumsum(before * seg, axis=1)  # phi' at each breakpoint
    crossed = values >= 0.0
    k = np.where(crossed.any(axis=1), crossed.argmax(axis=1), K)
    rows = np.arange(G)
    inside = k < K
    kk = np.minimum(k, K - 1)
    t_prev = np.where(kk > 0, T[rows, kk - 1], 0.0)
    v_prev = np.where(kk > 0, values[rows, kk - 1], D0)
    slope = before[rows, kk]
    # past the last breakpoint: from there on the slope is the final one
    t_prev = np.where(inside, t_prev, T[:, -1])
    v_prev = np.where(inside, v_prev, values[:, -1])
    slope = np.where(inside, slope, before[:, -1] + DS[:, -1])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(slope > 0, t_prev - v_prev / slope, t_prev)


class _System:
    """A stacked system with the helpers every Newton step needs."""

    def __init__(self, st: Stacked) -> None:
        self.st, self.rows, self.lim, self.pp = st, Rows(st), _Limits(st), _PerParameter(st)
        self.free = (~st.fixed).astype(float)

    def per_row(self, v: np.ndarray) -> np.ndarray:
        """A per-parameter value on every row of that parameter."""
        return v[self.lim.param_row]


@dataclass
class _Inner:
    x: np.ndarray
    steps: int
    work: float  # steps weighted by the share of the parameters they ran on
    status: str  # done | budget | cancelled | failed


def _minimise(sy: _System, x: np.ndarray, y: np.ndarray, r: np.ndarray, xbar: np.ndarray, frozen: np.ndarray,
              eps: float, g_tol: np.ndarray, budget: int, work_budget: float, weight: float, cancel) -> _Inner:
    """Minimise phi by semismooth Newton with an exact line search per parameter. When at most half
    of the parameters still move, the rest of the work goes to the subsystem of those (parameters
    are independent), so one slow parameter does not cost the price of all. A parameter whose step
    no longer changes its curve (round-off: the gradient of r * dist terms cannot fall below about
    r * 1e-16 * |u|) stops for this inner solve; the outer update takes over."""
    st, rows, lim = sy.st, sy.rows, sy.lim
    P, n = lim.P, st.n
    cx, qx = rows.mul(x), q_mul(st, x)
    still = frozen.copy()
    steps, work = 0, 0.0
    while True:
        u = cx + y / r
        g, gp = _row_derivative(u, r, lim)
        grad = (qx + st.q + eps * (x - xbar) + rows.tmul(g)) * sy.free
        moving = ~still & (np.abs(grad).reshape(P, n).max(axis=1) > g_tol)
        if not moving.any():
            return _Inner(x, steps, work, "done")
        if steps >= budget or work + weight > work_budget + 1e-12:
            return _Inner(x, steps, work, "budget")
        if P > 1 and 2 * moving.sum() <= P:
            keep = np.flatnonzero(moving)
            sub, vi, ri = subset(st, keep)
            inner = _minimise(_System(sub), x[vi], y[ri], r[ri], xbar[vi], np.zeros(len(keep), bool), eps,
                              g_tol[keep], budget - steps, work_budget - work, weight * len(keep) / P, cancel)
            x = x.copy()
            x[vi] = inner.x
            return _Inner(x, steps + inner.steps, work + inner.work, inner.status)
        if cancel is not None and cancel():
            return _Inner(x, steps, work, "cancelled")
        d0, d1, d2 = rows.gram_bands(gp)
        factor = factor_banded(band_matrix(st, d0 + eps, d1, d2))
        steps, work = steps + 1, work + weight
        if factor is None:
            return _Inner(x, steps, work, "failed")
        dx = -lapack.dpbtrs(factor, grad[:, None], lower=1)[0][:, 0] * np.repeat(moving, n) * sy.free
        delta = rows.mul(dx)
        qdx = q_mul(st, dx)
        D0 = (grad * dx).reshape(P, n).sum(axis=1)
        S0 = (dx * qdx + eps * dx * dx).reshape(P, n).sum(axis=1)
        up = u + TIE_STEP * delta  # the rows' state just after t = 0
        raw_up = r * (up - _project(up, lim.lo, lim.hi))
        act = (raw_up != 0.0) & (np.abs(raw_up) < lim.cap)
        S0 += np.bincount(lim.param_row, r * act * delta * delta, P)
        moving &= D0 < 0
        still |= ~moving  # no descent left along Newton's direction
        if not moving.any():
            return _Inner(x, steps, work, "done")
        S0 = np.where(moving, S0, 1.0)
        D0 = np.where(moving, D0, 0.0)
        t = _line_search(D0, S0, u, delta, r, lim)
        tv = np.repeat(t, n)
        move = np.abs(tv * dx).reshape(P, n).max(axis=1)
        still |= moving & (move <= STALL_STEP * (1.0 + np.abs(x).reshape(P, n).max(axis=1)))
        x = x + tv * dx
        cx = cx + sy.per_row(t) * delta
        qx = qx + tv * qdx


def _residuals(sy: _System, x: np.ndarray, y: np.ndarray, r: np.ndarray, scale: np.ndarray):
    """The multiplier update and the residuals after an inner solve: per row the primal residual
    |c x - proj(c x + y / r)| = |y_new - y| / r (feasibility and complementarity: a multiplier on a
    row that has come off its bound shows here; hard rows also by their distance to the bounds), and
    per parameter the largest primal and dual (|Q x + q + C^T y_new| relative to scale + |Q x| + |C^T y|)
    residuals."""
    st, rows, lim, pp = sy.st, sy.rows, sy.lim, sy.pp
    P, n, H = lim.P, st.n, st.n_hard
    cx = rows.mul(x)
    y_new, _ = _row_derivative(cx + y / r, r, lim)
    viol = np.abs(cx - _project(cx, lim.lo, lim.hi))
    pr_rows = np.maximum(np.abs(y_new - y) / r, np.where(lim.soft, 0.0, viol))
    qx, cty = q_mul(st, x) * sy.free, rows.tmul(y_new) * sy.free
    dual = np.abs(qx + st.q * sy.free + cty).reshape(P, n).max(axis=1)
    pr_p = pp.max(pr_rows[None, :H], pr_rows[None, H:])
    # relative to the size of the terms that cancel, as the interior point measures it
    size = scale + np.abs(qx).reshape(P, n).max(axis=1) + np.abs(cty).reshape(P, n).max(axis=1)
    return y_new, pr_rows, pr_p, dual / size


def dual_scale(st: Stacked) -> np.ndarray:
    """Per parameter: what the stationarity residual is measured against (its own linear term, so a
    parameter's answer does not depend on the others solved with it)."""
    return np.maximum(1.0, np.abs(st.q).reshape(len(st.params), st.n).max(axis=1, initial=0.0))


def solve_ssn(st: Stacked, x0: np.ndarray, y0: np.ndarray | None, *, tol: float = 1e-9,
              max_newton: int = MAX_NEWTON, max_work: float = np.inf, cancel=None) -> SsnOutcome:
    """Solve from x0 (and multipliers y0, when warm) within max_newton factorizations, and within
    max_work of them counted by the share of the parameters they ran on (a step on 3 of 12
    parameters costs a quarter: what an interior-point iteration on all costs is the yardstick). Parameters are
    tested for convergence one by one after every outer step; converged ones leave the system (they
    are independent problems), and `converged` says which finished, so a caller can hand only the
    others to the interior point. A cancelled solve returns the start (x0, y0): the previous curve
    keeps the physical limits, a half-done iterate need not."""
    P, R = len(st.params), len(st.lo)
    x = np.where(st.fixed, st.fixed_values, x0)
    cap = np.where(st.soft, st.rho, np.inf)
    y = np.zeros(R) if y0 is None else np.clip(np.where(np.isfinite(y0), y0, 0.0), -cap, cap)
    x_start, y_start = x.copy(), y.copy()
    r = np.full(R, PENALTY_START)
    scale = dual_scale(st)
    done = np.zeros(P, bool)
    left = np.arange(P)  # parameter positions still in the system
    cur, vi, ri = st, np.arange(len(x)), np.arange(R)
    newton, work, outer, residual, residual_left = 0, 0.0, 0, 0.0, np.inf
    prev_pr = np.full(R, np.inf)
    while outer < MAX_OUTER:
        part = _outer_steps(_System(cur), x[vi], y[ri], r[ri], prev_pr[ri], tol, scale[left],
                            max_newton - newton, max_work - work, len(left) / P, MAX_OUTER - outer, cancel)
        if part.status == "cancelled":
            return SsnOutcome(x_start, y_start, "cancelled", newton + part.steps, np.inf, "cancelled", done)
        x[vi], y[ri], r[ri], prev_pr[ri] = part.x, part.y, part.r, part.prev_pr
        newton, work, outer = newton + part.steps, work + part.work, outer + part.outers
        done[left[part.done]] = True
        residual, residual_left = max(residual, part.residual_done), part.residual_left
        if part.status == "failed":
            return SsnOutcome(x, y, "failed", newton, np.inf, "a Newton matrix could not be factored", done)
        if done.all():
            return SsnOutcome(x, y, "optimal", newton, residual,
                              f"converged in {outer} outer, {newton} Newton steps", done)
        if part.status != "shrink":
            break
        left = np.flatnonzero(~done)
        cur, vi, ri = subset(st, left)
    return SsnOutcome(x, y, "max_iterations", newton, residual_left,
                      f"{int((~done).sum())} parameter(s) not converged in {newton} Newton steps", done)


@dataclass
class _Part:
    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    prev_pr: np.ndarray
    done: np.ndarray
    status: str  # done | shrink (some finished: continue without them) | budget | cancelled | failed
    steps: int
    work: float
    outers: int
    residual_done: float
    residual_left: float


def _outer_steps(sy: _System, x: np.ndarray, y: np.ndarray, r: np.ndarray, prev_pr: np.ndarray, tol: float,
                 scale: np.ndarray, budget: int, work_budget: float, weight: float, max_outer: int,
                 cancel) -> _Part:
    """Augmented Lagrangian outer steps on one system until every parameter has converged, or a
    quarter of them has (the caller continues with the rest), or the budget is spent. (Capping the
    Newton steps of one inner solve, so that a slow parameter would not hold back the others'
    multiplier updates, was tried: inner solves cut short made the outer steps worse - a warm edit
    that converged in 26 steps did not in 40.)"""
    P = sy.lim.P
    done = np.zeros(P, bool)
    steps, work, res_done, res_left = 0, 0.0, 0.0, np.inf
    _, pr_rows, pr_p, du_p = _residuals(sy, x, y, r, scale)
    for outer in range(1, max_outer + 1):
        # inexact inner solves: a tenth of the current residual is enough until the end is near
        g_tol = np.maximum(0.1 * tol, 0.1 * np.minimum(pr_p, du_p)) * scale
        inner = _minimise(sy, x, y, r, x.copy(), done, PROXIMAL, g_tol, budget - steps, work_budget - work,
                          weight, cancel)
        x, steps, work = inner.x, steps + inner.steps, work + inner.work
        if inner.status in ("cancelled", "failed"):
            return _Part(x, y, r, pr_rows, done, inner.status, steps, work, outer, np.inf, np.inf)
        y_new, pr_rows, pr_p, du_p = _residuals(sy, x, y, r, scale)
        y = np.where(sy.per_row(done.astype(float)) > 0, y, y_new)  # finished parameters keep theirs
        done |= (pr_p <= tol) & (du_p <= tol)
        res_done = float(np.maximum(pr_p, du_p)[done].max(initial=0.0))
        res_left = float(np.maximum(pr_p, du_p)[~done].max(initial=0.0))
        if done.all():
            return _Part(x, y, r, pr_rows, done, "done", steps, work, outer, res_done, 0.0)
        if inner.status == "budget":
            return _Part(x, y, r, pr_rows, done, "budget", steps, work, outer, res_done, res_left)
        # raise the penalty where the residual did not fall fast enough
        slow = (pr_rows > PENALTY_SLOW * prev_pr) & (pr_rows > tol)
        r = np.where(slow, np.minimum(r * PENALTY_GROWTH, PENALTY_MAX), r)
        prev_pr = pr_rows
        if 4 * done.sum() >= P:
            return _Part(x, y, r, prev_pr, done, "shrink", steps, work, outer, res_done, res_left)
    return _Part(x, y, r, pr_rows, done, "budget", steps, work, max_outer, res_done, res_left)
