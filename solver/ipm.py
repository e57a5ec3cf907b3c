"""Mehrotra predictor-corrector interior point on the stacked banded system.

Problem (scaled units), for rows j with c_j touching frames idx0_j .. idx0_j + 2:

    min 1/2 x^T Q x + q^T x + sum_soft e_j
    s.t. lo_j - g_j e_j <= c_j^T x <= hi_j + g_j e_j,   e_j >= 0,   g_j = 1 / rho_j
    (e_j == 0 for hard rows). Writing the violation as g_j e_j keeps every dual O(1).

Each row has three one-sided inequalities (lower side, upper side, e >= 0), each with a slack s and a
dual z; they are stored stacked as (3, R) arrays so every vector operation runs once per iteration.
The elastic variables are eliminated row by row, so each iteration factors one pentadiagonal matrix
Q + C^T D C (LAPACK pbtrf) and reuses the factor for predictor and corrector (pbtrs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import lapack

from .assemble import Stacked, add_second_difference_gram

# Cold start: slacks at least this far from their bounds (scaled units).
COLD_SLACK_FLOOR = 1e-2
WARM_SLACK_FLOOR = 1e-4
# A stalled solve whose best iterate is this close counts as converged (reduced accuracy).
ACCEPTABLE_RESIDUAL = 1e-6
STEP_FRACTION = 0.995
FEASIBLE_BELOW = 0.1
# The feasible start keeps hard rows this fraction of their width inside their bounds.
START_MARGIN = 0.05
MU_FLOOR = 0.1
# Stalled: primal and dual residuals below STALL_RESIDUAL, but the best max(residual, mu) has not
# halved in STALL_ITERATIONS iterations. Seen where a range's inside is nearly flat (only the tie-break
# pulls there): the iterates swing between its two sides and mu stays ~1e-3 for 100 iterations, while
# semismooth Newton from that point converges in ~14 steps (the driver hands it over).
STALL_RESIDUAL = 1e-8
STALL_ITERATIONS = 10
STALL_GAIN = 0.5
TRACE = False  # print per-iteration progress (debugging)


@dataclass
class IpmState:
    """Iterate. Hard rows (the regular blocks) have a lower and an upper side: sh, zh are (2, H).
    Soft rows have lower, upper and e >= 0: ss, zs are (3, S), with the elastic variables e (S,)."""

    x: np.ndarray
    e: np.ndarray
    sh: np.ndarray
    zh: np.ndarray
    ss: np.ndarray
    zs: np.ndarray

    def copy(self) -> "IpmState":
        return IpmState(self.x.copy(), self.e.copy(), self.sh.copy(), self.zh.copy(), self.ss.copy(), self.zs.copy())

    @property
    def z_lower(self) -> np.ndarray:
        return np.concatenate([self.zh[0], self.zs[0]])

    @property
    def z_upper(self) -> np.ndarray:
        return np.concatenate([self.zh[1], self.zs[1]])


@dataclass
class IpmOutcome:
    state: IpmState
    status: str  # optimal | max_iterations | cancelled | inaccurate | partial
    iterations: int
    residual: float
    message: str
    converged: np.ndarray | None = None  # "partial": the parameter positions that have converged


class Rows:
    """C x, C^T v and the bands of C^T diag(d) C for the row layout of `Stacked`.

    The regular second- and first-difference blocks use slicing on (n_params, n) views; only the
    irregular rows (targets, bounds, ...) go through bincount.
    """

    def __init__(self, st: Stacked) -> None:
        self.P = len(st.params)
        self.n = st.n
        self.N = self.P * self.n
        self.R = len(st.idx0)
        self.blocks = st.blocks
        g0 = st.n_hard
        self.g0 = g0
        i0 = st.idx0[g0:]
        c = st.c[g0:]
        self.i0, self.i1, self.i2 = i0, i0 + 1, i0 + 2
        self.c0, self.c1, self.c2 = c[:, 0].copy(), c[:, 1].copy(), c[:, 2].copy()
        self.idx3 = np.concatenate([self.i0, self.i1, self.i2])
        self.idx2 = np.concatenate([self.i0, self.i1])
        self.c3 = np.concatenate([self.c0, self.c1, self.c2])
        self.cc_diag = np.concatenate([self.c0 ** 2, self.c1 ** 2, self.c2 ** 2])
        self.cc_off1 = np.concatenate([self.c0 * self.c1, self.c1 * self.c2])
        self.cc_off2 = self.c0 * self.c2
        self.n_generic = len(i0)

    def _block(self, v: np.ndarray, b) -> np.ndarray:
        return v[b.start:b.start + self.P * b.per_param].reshape(self.P, b.per_param)

    def mul(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(self.R)
        X = x.reshape(self.P, self.n)
        for b in self.blocks:
            m = b.per_param
            dst = self._block(out, b)
            first, *rest = b.stencil
            np.multiply(X[:, :m], first, out=dst)
            for a, ca in enumerate(rest, start=1):
                _add_scaled(dst, ca, X[:, a:a + m])
        if self.n_generic:
            xp = np.concatenate([x, [0.0, 0.0]])
            out[self.g0:] = self.c0 * xp[self.i0] + self.c1 * xp[self.i1] + self.c2 * xp[self.i2]
        return out

    def tmul(self, v: np.ndarray) -> np.ndarray:
        Y = np.zeros((self.P, self.n))
        for b in self.blocks:
            V, m = self._block(v, b), b.per_param
            for a, ca in enumerate(b.stencil):
                _add_scaled(Y[:, a:a + m], ca, V)
        y = Y.reshape(-1)
        if self.n_generic:
            vg = v[self.g0:]
            y += np.bincount(self.idx3, weights=self.c3 * np.concatenate((vg, vg, vg)), minlength=self.N + 2)[:self.N]
        return y

    def gram_bands(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lower bands (diagonal, first, second) of C^T diag(d) C."""
        P, n, N = self.P, self.n, self.N
        bands = [np.zeros((P, n)) for _ in range(3)]
        for b in self.blocks:
            D, m, c = self._block(d, b), b.per_param, b.stencil
            for a in range(len(c)):
                for off in range(len(c) - a):
                    bands[off][:, a:a + m] += (c[a] * c[a + off]) * D
        diag, off1, off2 = (band.reshape(-1) for band in bands)
        if self.n_generic:
            dg = d[self.g0:]
            diag += np.bincount(self.idx3, weights=self.cc_diag * np.concatenate((dg, dg, dg)), minlength=N + 2)[:N]
            off1 += np.bincount(self.idx2, weights=self.cc_off1 * np.concatenate((dg, dg)), minlength=N + 2)[:N]
            off2 += np.bincount(self.i0, weights=self.cc_off2 * dg, minlength=N + 2)[:N]
        return diag, off1, off2


def _add_scaled(dst: np.ndarray, coef: float, src: np.ndarray) -> None:
    """dst += coef * src in place, without a temporary for the stencils' +-1 (same rounding as before)."""
    if coef == 1.0:
        np.add(dst, src, out=dst)
    elif coef == -1.0:
        np.subtract(dst, src, out=dst)
    else:
        dst += coef * src


def banded_mul(diag: np.ndarray, off1: np.ndarray, off2: np.ndarray, x: np.ndarray) -> np.ndarray:
    """y = A x for the symmetric pentadiagonal A given by its lower bands."""
    y = diag * x
    y[:-1] += off1[:-1] * x[1:]
    y[1:] += off1[:-1] * x[:-1]
    y[:-2] += off2[:-2] * x[2:]
    y[2:] += off2[:-2] * x[:-2]
    return y


def q_mul(st: Stacked, x: np.ndarray) -> np.ndarray:
    return banded_mul(st.q_diag, st.q_off1, st.q_off2, x)


def band_matrix(st: Stacked, d0: np.ndarray | None = None, d1: np.ndarray | None = None,
                d2: np.ndarray | None = None) -> np.ndarray:
    """Lower band storage of Q (+ extra bands), with pinned variables reduced to identity rows."""
    ab = np.empty((3, len(st.q_diag)))
    np.add(st.q_diag, 0.0 if d0 is None else d0, out=ab[0])
    np.add(st.q_off1, 0.0 if d1 is None else d1, out=ab[1])
    np.add(st.q_off2, 0.0 if d2 is None else d2, out=ab[2])
    if st.fixed.any():
        f = st.fixed
        ab[0][f] = 1.0
        ab[1][f] = 0.0
        ab[2][f] = 0.0
        ab[1][:-1][f[1:]] = 0.0
        ab[2][:-2][f[2:]] = 0.0
    ab[1, -1] = 0.0
    ab[2, -2:] = 0.0
    return ab


def factor_banded(ab: np.ndarray) -> np.ndarray | None:
    """Banded Cholesky; when round-off makes it fail (huge barrier weights on nearly dependent
    acceleration rows), retry with the diagonal scaled up slightly."""
    factor, info = lapack.dpbtrf(ab, lower=1)
    if info == 0:
        return factor
    diag = ab[0].copy()
    for rel in (1e-14, 1e-12, 1e-10, 1e-8, 1e-6):
        ab[0] = diag * (1.0 + rel)
        factor, info = lapack.dpbtrf(ab, lower=1)
        if info == 0:
            return factor
    return None


def unconstrained_start(st: Stacked) -> np.ndarray:
    """Minimiser of the quadratic alone (pinned variables held): a good cold start."""
    held = np.where(st.fixed, st.fixed_values, 0.0)
    rhs = np.where(st.fixed, 0.0, -st.q - q_mul(st, held))
    factor = factor_banded(band_matrix(st))
    if factor is None:
        return held
    x, _ = lapack.dpbtrs(factor, rhs[:, None], lower=1)
    return np.where(st.fixed, st.fixed_values, x[:, 0])


def feasible_start(st: Stacked, rows: "Rows", x_u: np.ndarray) -> np.ndarray:
    """A cold start inside the hard limits where x_u is far outside them: per parameter, the point on
    the segment from the smoothest path through the pinned frames (min |D2 x|^2) toward the
    unconstrained minimiser x_u that keeps every hard row strictly inside its bounds (theta = the
    fraction of the way to x_u). Starting inside the physical limits saves the interior point the
    slow crawl out of a far infeasible start."""
    P, n, H = len(st.params), st.n, st.n_hard
    if H == 0:
        return x_u
    d0, d1, d2 = np.zeros(P * n), np.zeros(P * n), np.zeros(P * n)
    for j in range(P):
        add_second_difference_gram(d0, d1, d2, j * n, n, 1.0)
    ab = band_matrix(st, d0 - st.q_diag + 1e-12, d1 - st.q_off1, d2 - st.q_off2)
    held = np.where(st.fixed, st.fixed_values, 0.0)
    factor = factor_banded(ab)
    if factor is None:
        return x_u
    rhs = np.where(st.fixed, 0.0, -banded_mul(d0, d1, d2, held))
    x_c, _ = lapack.dpbtrs(factor, rhs[:, None], lower=1)
    x_c = np.where(st.fixed, st.fixed_values, x_c[:, 0])
    a, b = rows.mul(x_u)[:H], rows.mul(x_c)[:H]
    lo, hi = st.lo[:H], st.hi[:H]
    with np.errstate(invalid="ignore"):
        width = hi - lo
        lo_m = np.where(np.isfinite(lo), lo + START_MARGIN * np.where(np.isfinite(width), width, 0.0), -np.inf)
        hi_m = np.where(np.isfinite(hi), hi - START_MARGIN * np.where(np.isfinite(width), width, 0.0), np.inf)
        inside = (b > lo_m) & (b < hi_m)
        diff = a - b
        t_hi = np.where(inside & (a > hi_m), (hi_m - b) / np.where(diff != 0, diff, 1.0), 1.0)
        t_lo = np.where(inside & (a < lo_m), (lo_m - b) / np.where(diff != 0, diff, 1.0), 1.0)
    theta_row = np.clip(np.minimum(t_hi, t_lo), 0.0, 1.0)
    theta = np.minimum(1.0, _PerParameter(st).min(theta_row[None]))
    # only where x_u breaks the physical limits by an order of magnitude or more: elsewhere x_u is
    # the better start (measured: 6-18 iterations from x_u against up to 91 from the blend when
    # theta > 0.1; 22-32 from the blend against 44-79 from x_u when theta < 0.05)
    theta = np.where(theta < FEASIBLE_BELOW, theta, 1.0)
    t = np.repeat(theta, n)
    return t * x_u + (1.0 - t) * x_c


class _Constants:
    """Per-solve arrays that do not change between iterations."""

    def __init__(self, st: Stacked) -> None:
        H = st.n_hard
        self.H = H
        if st.soft[:H].any() or not st.soft[H:].all():
            raise AssertionError("row layout: block rows must be hard and the others soft")
        lo, hi = st.lo, st.hi
        has_l, has_u = np.isfinite(lo), np.isfinite(hi)
        self.mh = np.stack([has_l[:H], has_u[:H]]).astype(float)
        self.ms = np.stack([has_l[H:], has_u[H:], np.ones(len(lo) - H, bool)]).astype(float)
        self.loh, self.hih = np.where(has_l[:H], lo[:H], 0.0), np.where(has_u[:H], hi[:H], 0.0)
        self.los, self.his = np.where(has_l[H:], lo[H:], 0.0), np.where(has_u[H:], hi[H:], 0.0)
        self.g = 1.0 / st.rho[H:]
        self.free = (~st.fixed).astype(float)
        self.n_comp = max(1.0, float(self.mh.sum() + self.ms.sum()))
        self.q_scale = 1.0 + (float(np.max(np.abs(st.q))) if st.q.size else 0.0)


def initial_state(st: Stacked, rows: Rows, x0: np.ndarray, warm: dict | None = None) -> IpmState:
    k = _Constants(st)
    H = k.H
    x = np.where(st.fixed, st.fixed_values, x0)
    cx = rows.mul(x)
    ch, cs = cx[:H], cx[H:]
    floor = COLD_SLACK_FLOOR if warm is None else WARM_SLACK_FLOOR
    sh = np.ones((2, H))
    sh[0] = np.where(k.mh[0] > 0, np.maximum(ch - k.loh, floor), 1.0)
    sh[1] = np.where(k.mh[1] > 0, np.maximum(k.hih - ch, floor), 1.0)
    viol = np.maximum(0.0, np.maximum(k.ms[0] * (k.los - cs), k.ms[1] * (cs - k.his)))
    e = viol / k.g + floor
    ss = np.ones((3, len(cs)))
    ss[0] = np.where(k.ms[0] > 0, np.maximum(cs - k.los + k.g * e, floor), 1.0)
    ss[1] = np.where(k.ms[1] > 0, np.maximum(k.his - cs + k.g * e, floor), 1.0)
    ss[2] = e
    zh, zs = k.mh.copy(), k.ms.copy()
    if warm is not None:
        zl, zu = warm["z_l"], warm["z_u"]
        zh[0], zh[1] = k.mh[0] * np.maximum(zl[:H], floor), k.mh[1] * np.maximum(zu[:H], floor)
        zs[0], zs[1] = k.ms[0] * np.maximum(zl[H:], floor), k.ms[1] * np.maximum(zu[H:], floor)
    # dual feasible for e: 1 - g (z_l + z_u) - z_e = 0 where that is positive
    zs[2] = np.maximum(1.0 - k.g * (zs[0] + zs[1]), 0.5)
    return IpmState(x=x, e=e, sh=sh, zh=zh, ss=ss, zs=zs)


class _PerParameter:
    """Reductions over each parameter's rows and expansions back: the parameters are independent
    problems solved in lockstep, so each takes its own step length, centring and convergence test."""

    def __init__(self, st: Stacked) -> None:
        self.P, self.n, self.H = len(st.params), st.n, st.n_hard
        self.blocks = st.blocks
        self.prow = st.param_row[self.H:]

    def _blocks(self, h: np.ndarray):
        """Each regular block of a (k, H) array as (k, P, rows per parameter)."""
        for b in self.blocks:
            yield h[:, b.start:b.start + self.P * b.per_param].reshape(h.shape[0], self.P, b.per_param)

    def sum(self, h: np.ndarray, s: np.ndarray | None = None) -> np.ndarray:
        out = np.zeros(self.P)
        for blk in self._blocks(h):
            out += blk.sum(axis=(0, 2))
        if s is not None and s.shape[1]:
            out += np.bincount(self.prow, weights=s.sum(axis=0), minlength=self.P)
        return out

    def min(self, h: np.ndarray, s: np.ndarray | None = None) -> np.ndarray:
        out = np.full(self.P, np.inf)
        for blk in self._blocks(h):
            out = np.minimum(out, blk.min(axis=(0, 2), initial=np.inf))
        if s is not None and s.shape[1]:
            np.minimum.at(out, self.prow, s.min(axis=0))
        return out

    def max(self, h: np.ndarray, s: np.ndarray | None = None) -> np.ndarray:
        return -self.min(-h, None if s is None else -s)

    def expand(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-parameter values as per-variable, per-hard-row and per-soft-row vectors."""
        h = np.concatenate([np.repeat(v, b.per_param) for b in self.blocks]) if self.blocks else np.zeros(0)
        return np.repeat(v, self.n), h, v[self.prow]


def _ratios(v: np.ndarray, dv: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(dv < 0, -v / dv, np.inf)


def _max_abs(v: np.ndarray) -> float:
    return float(np.abs(v).max(initial=0.0))


def _per_parameter_converged(pp: _PerParameter, rph, rps, r_dx, r_de, szh, szs, dual_scale: float,
                             tol: float) -> np.ndarray:
    """Which parameters meet the convergence test on their own rows and variables."""
    prim = pp.max(np.abs(rph), np.vstack([np.abs(rps), np.abs(r_de)[None]]))
    gap = pp.sum(szh, szs)
    dual = np.abs(r_dx).reshape(pp.P, pp.n).max(axis=1) / dual_scale
    return (prim < tol) & (dual < tol) & (gap < tol)


def interior_point(st: Stacked, state: IpmState, *, tol: float = 1e-9, max_iter: int = 100,
                   cancel: Callable[[], bool] | None = None, split: bool = False) -> IpmOutcome:
    """Iterate to convergence. With split, return early (status "partial") as soon as some but not
    all parameters have converged, so the caller can drop them and go on with a smaller system."""
    rows = Rows(st)
    k = _Constants(st)
    pp = _PerParameter(st)
    n_comp_p = np.maximum(pp.sum(k.mh, k.ms), 1.0)
    H, mh, ms, g, free = k.H, k.mh, k.ms, k.g, k.free
    cur = state.copy()
    residual = np.inf
    # no count here: the driver spends a solve's budget over several calls, and result.iterations totals them
    status, message = "max_iterations", "no convergence within the iteration limit"
    best: tuple = (np.inf, None, np.inf)
    best_anchor: tuple = (np.inf, 0)  # the last best score that halved the one before, and its iteration
    it = 0
    rph, rps = np.empty((2, H)), np.empty_like(cur.ss)
    work = tuple(np.empty((2, H)) if i % 2 == 0 else np.empty_like(cur.ss) for i in range(8))
    v = np.empty(rows.R)
    for it in range(1, max_iter + 1):
        if cancel is not None and cancel():
            status, message, it = "cancelled", "cancelled by the caller", it - 1
            break
        x, e, sh, zh, ss, zs = cur.x, cur.e, cur.sh, cur.zh, cur.ss, cur.zs
        cx = rows.mul(x)
        ch, cs = cx[:H], cx[H:]
        ge = g * e
        np.multiply(mh[0], sh[0] - ch + k.loh, out=rph[0])
        np.multiply(mh[1], sh[1] + ch - k.hih, out=rph[1])
        np.multiply(ms[0], ss[0] - cs - ge + k.los, out=rps[0])
        np.multiply(ms[1], ss[1] + cs - ge - k.his, out=rps[1])
        np.subtract(ss[2], e, out=rps[2])
        qx = q_mul(st, x)
        ctz = rows.tmul(np.concatenate([zh[1] - zh[0], zs[1] - zs[0]]))
        r_dx = free * (qx + st.q + ctz)
        r_de = 1.0 - g * (zs[0] + zs[1]) - zs[2]
        szh, szs = sh * zh, ss * zs  # zero on absent sides (z = 0 there)
        mu = float(szh.sum() + szs.sum()) / k.n_comp
        r_primal = max(_max_abs(rph), _max_abs(rps))
        # relative to the size of the terms that must cancel
        dual_scale = k.q_scale + max(_max_abs(free * qx), _max_abs(free * ctz))
        r_dual = max(_max_abs(r_dx) / dual_scale, _max_abs(r_de))
        residual = max(r_primal, r_dual)
        if TRACE:
            print(f"it {it:3d} mu {mu:.2e} rp {r_primal:.2e} rd {r_dual:.2e}")
        # the duality gap (total complementarity) bounds the objective error: hold it to tol too
        if r_primal < tol and r_dual < tol and mu * k.n_comp < tol:
            status, message, it = "optimal", "converged", it - 1
            break
        # parameters converge at their own pace: one that is done must leave before its barrier
        # weights grow past what the shared factorisation can carry
        if split and len(st.params) > 1:
            done = _per_parameter_converged(pp, rph, rps, r_dx, r_de, szh, szs, dual_scale, tol)
            if done.any():
                return IpmOutcome(state=cur, status="partial", iterations=it - 1, residual=float(residual),
                                  message="some parameters converged", converged=np.flatnonzero(done))
        score = max(residual, mu)
        if score < best[0]:
            best = (score, cur, residual)
            if score < STALL_GAIN * best_anchor[0]:
                best_anchor = (score, it)
        elif residual < STALL_RESIDUAL and it - best_anchor[1] >= STALL_ITERATIONS:
            status, message = "stalled", f"complementarity stalled at mu {mu:.1e} after {it} iterations"
            break
        Wh = zh / sh
        Ws = zs / ss
        E = g * g * (Ws[0] + Ws[1]) + Ws[2]
        dw = Ws[0] - Ws[1]
        # soft rows: (w_l + w_u) - g^2 dw^2 / E, written without cancellation
        d = np.concatenate([Wh[0] + Wh[1], (4.0 * g * g * Ws[0] * Ws[1] + Ws[2] * (Ws[0] + Ws[1])) / E])
        factor = factor_banded(band_matrix(st, *rows.gram_bands(d)))
        if factor is None:
            status, message = "inaccurate", "Newton matrix lost positive definiteness"
            break

        def newton(rch: np.ndarray, rcs: np.ndarray):
            # the (2, H) and (3, S) results go to buffers allocated once per solve (the corrector's
            # right-hand side is formed from the predictor's before this overwrites them)
            th, ts, ah, as_, dsh, dss, dzh, dzs = work
            np.multiply(zh, rph, out=th)
            np.subtract(th, rch, out=th)
            np.divide(th, sh, out=th)
            np.multiply(zs, rps, out=ts)
            np.subtract(ts, rcs, out=ts)
            np.divide(ts, ss, out=ts)
            np.multiply(ts, ms, out=ts)
            rhs_e = -r_de + g * (ts[0] + ts[1]) + ts[2]
            np.subtract(th[1], th[0], out=v[:H])
            np.subtract(ts[1], ts[0], out=v[H:])
            v[H:] += g * dw * rhs_e / E
            rhs_x = rows.tmul(v)
            np.add(rhs_x, r_dx, out=rhs_x)
            np.multiply(rhs_x, free, out=rhs_x)
            np.negative(rhs_x, out=rhs_x)
            dx, _ = lapack.dpbtrs(factor, rhs_x[:, None], lower=1)
            dx = free * dx[:, 0]
            cdx = rows.mul(dx)
            cdh, cds = cdx[:H], cdx[H:]
            de = (rhs_e - g * dw * cds) / E
            gde = g * de
            np.negative(cdh, out=ah[0])
            ah[1] = cdh
            np.negative(cds, out=as_[0])
            np.subtract(as_[0], gde, out=as_[0])
            np.subtract(cds, gde, out=as_[1])
            np.negative(de, out=as_[2])
            for d_s, r_p, a, m_ in ((dsh, rph, ah, mh), (dss, rps, as_, ms)):
                np.add(r_p, a, out=d_s)
                np.negative(d_s, out=d_s)
                np.multiply(d_s, m_, out=d_s)
            for d_z, w_, a, t_ in ((dzh, Wh, ah, th), (dzs, Ws, as_, ts)):
                np.multiply(w_, a, out=d_z)
                np.add(d_z, t_, out=d_z)
            return dx, de, dsh, dzh, dss, dzs

        # predictor (affine scaling); step lengths and centring per parameter
        dx, de, dsh, dzh, dss, dzs = newton(szh, szs)
        alpha = np.minimum(1.0, pp.min(np.minimum(_ratios(sh, dsh), _ratios(zh, dzh)),
                                       np.minimum(_ratios(ss, dss), _ratios(zs, dzs))))
        _, a_h, a_s = pp.expand(alpha)
        mu_p = pp.sum(szh, szs) / n_comp_p
        mu_aff = pp.sum((sh + a_h * dsh) * (zh + a_h * dzh), (ss + a_s * dss) * (zs + a_s * dzs)) / n_comp_p
        with np.errstate(divide="ignore", invalid="ignore"):
            sigma = np.where(mu_p > 0, np.minimum(1.0, (mu_aff / np.where(mu_p > 0, mu_p, 1.0)) ** 3), 0.0)
        # corrector with centring, same factor
        # centring target floored near the tolerance: pushing complementarity far below it only
        # inflates the barrier weights and spoils the dual residual through round-off
        _, sm_h, sm_s = pp.expand(np.maximum(sigma * mu_p, MU_FLOOR * tol / n_comp_p))
        dx, de, dsh, dzh, dss, dzs = newton(szh + dsh * dzh - mh * sm_h, szs + dss * dzs - ms * sm_s)
        if not (np.isfinite(dx).all() and np.isfinite(dzh).all() and np.isfinite(dzs).all()):
            status, message = "inaccurate", "non-finite Newton step"
            break
        alpha = STEP_FRACTION * np.minimum(1.0, pp.min(np.minimum(_ratios(sh, dsh), _ratios(zh, dzh)),
                                                        np.minimum(_ratios(ss, dss), _ratios(zs, dzs))))
        a_x, a_h, a_s = pp.expand(alpha)
        if TRACE:
            print(f"      alpha {alpha.min():.2e}..{alpha.max():.2e} sigma {sigma.max():.2e}")
        cur = IpmState(
            x=x + a_x * dx, e=e + a_s * de,
            sh=np.where(mh > 0, np.maximum(sh + a_h * dsh, 1e-300), 1.0),
            zh=np.where(mh > 0, np.maximum(zh + a_h * dzh, 1e-300), 0.0),
            ss=np.where(ms > 0, np.maximum(ss + a_s * dss, 1e-300), 1.0),
            zs=np.where(ms > 0, np.maximum(zs + a_s * dzs, 1e-300), 0.0),
        )
    if status in ("max_iterations", "inaccurate", "stalled") and best[1] is not None:
        # round-off stalls the last digits: keep the best iterate, and call it converged when close
        cur, residual = best[1], best[2]
        if best[0] < ACCEPTABLE_RESIDUAL:
            status, message = "optimal", f"converged to reduced accuracy ({best[0]:.1e}) after {message}"
    return IpmOutcome(state=cur, status=status, iterations=it, residual=float(residual), message=message)
