"""Mehrotra predictor-corrector interior point on the stacked banded system.

Problem (scaled units), for rows j with c_j touching frames idx0_j .. idx0_j + 2:

    min 1/2 x^T Q x + q^T x + sum_soft e_j
    s.t. lo_j - g_j e_j <= c_j^T x <= hi_j + g_j e_j,   e_j >= 0,   g_j = 1 / rho_j
    (e_j == 0 for hard rows). Writing the violation as g_j e_j keeps every dual O(1).

Each inequality side gets a slack s and a dual z. The elastic variables e are eliminated from the
Newton system row by row, so each iteration factors one pentadiagonal matrix Q + C^T D C (LAPACK
pbtrf) and reuses the factor for predictor and corrector (pbtrs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import lapack

from .assemble import Stacked

# Cold start: slacks at least this far from their bounds (scaled units).
COLD_SLACK_FLOOR = 1e-2
TRACE = False
# A stalled solve whose best iterate is this close counts as converged (reduced accuracy).
ACCEPTABLE_RESIDUAL = 1e-6


@dataclass
class IpmState:
    x: np.ndarray
    e: np.ndarray
    s_l: np.ndarray
    s_u: np.ndarray
    s_e: np.ndarray
    z_l: np.ndarray
    z_u: np.ndarray
    z_e: np.ndarray


@dataclass
class IpmOutcome:
    state: IpmState
    status: str  # optimal | max_iterations | cancelled | inaccurate
    iterations: int
    residual: float
    message: str


class _Rows:
    """Precomputed index and coefficient arrays for C x, C^T v and C^T D C."""

    def __init__(self, st: Stacked) -> None:
        N = st.n * len(st.params)
        self.N = N
        i0 = st.idx0
        self.i0, self.i1, self.i2 = i0, i0 + 1, i0 + 2
        c = st.c
        self.c0, self.c1, self.c2 = c[:, 0].copy(), c[:, 1].copy(), c[:, 2].copy()
        self.idx3 = np.concatenate([self.i0, self.i1, self.i2])
        self.idx2 = np.concatenate([self.i0, self.i1])
        self.cc_diag = np.concatenate([self.c0 ** 2, self.c1 ** 2, self.c2 ** 2])
        self.cc_off1 = np.concatenate([self.c0 * self.c1, self.c1 * self.c2])
        self.cc_off2 = self.c0 * self.c2
        self.c3 = np.concatenate([self.c0, self.c1, self.c2])
        self.R = len(i0)

    def mul(self, x: np.ndarray) -> np.ndarray:
        xp = np.concatenate([x, [0.0, 0.0]])
        return self.c0 * xp[self.i0] + self.c1 * xp[self.i1] + self.c2 * xp[self.i2]

    def tmul(self, v: np.ndarray) -> np.ndarray:
        if self.R == 0:
            return np.zeros(self.N)
        return np.bincount(self.idx3, weights=self.c3 * np.tile(v, 3), minlength=self.N + 2)[:self.N]

    def gram_bands(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        N = self.N
        if self.R == 0:
            return np.zeros(N), np.zeros(N), np.zeros(N)
        diag = np.bincount(self.idx3, weights=self.cc_diag * np.tile(d, 3), minlength=N + 2)[:N]
        off1 = np.bincount(self.idx2, weights=self.cc_off1 * np.tile(d, 2), minlength=N + 2)[:N]
        off2 = np.bincount(self.i0, weights=self.cc_off2 * d, minlength=N + 2)[:N]
        return diag, off1, off2


def _q_mul(st: Stacked, x: np.ndarray) -> np.ndarray:
    y = st.q_diag * x
    y[:-1] += st.q_off1[:-1] * x[1:]
    y[1:] += st.q_off1[:-1] * x[:-1]
    y[:-2] += st.q_off2[:-2] * x[2:]
    y[2:] += st.q_off2[:-2] * x[:-2]
    return y


def objective_value(st: Stacked, x: np.ndarray) -> float:
    return float(0.5 * x @ _q_mul(st, x) + st.q @ x + st.const)


def unconstrained_start(st: Stacked) -> np.ndarray:
    """Minimiser of the quadratic alone (pinned variables held): a good cold start."""
    ab = _band_matrix(st, np.zeros(st.n * len(st.params)), np.zeros(st.n * len(st.params)),
                      np.zeros(st.n * len(st.params)))
    rhs = np.where(st.fixed, 0.0, -st.q - _q_mul(st, np.where(st.fixed, st.fixed_values, 0.0)))
    factor, info = lapack.dpbtrf(ab, lower=1)
    if info != 0:
        return np.where(st.fixed, st.fixed_values, 0.0)
    x, _ = lapack.dpbtrs(factor, rhs[:, None], lower=1)
    return np.where(st.fixed, st.fixed_values, x[:, 0])


def _band_matrix(st: Stacked, d0: np.ndarray, d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Lower band storage of Q + extra bands, with pinned variables reduced to identity rows."""
    N = len(d0)
    ab = np.zeros((3, N))
    ab[0] = st.q_diag + d0
    ab[1] = st.q_off1 + d1
    ab[2] = st.q_off2 + d2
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


def initial_state(st: Stacked, rows: _Rows, x0: np.ndarray, warm: dict | None = None) -> IpmState:
    has_l, has_u = np.isfinite(st.lo), np.isfinite(st.hi)
    x = np.where(st.fixed, st.fixed_values, x0)
    cx = rows.mul(x)
    lo = np.where(has_l, st.lo, 0.0)
    hi = np.where(has_u, st.hi, 0.0)
    viol = np.maximum(np.where(has_l, lo - cx, 0.0), np.where(has_u, cx - hi, 0.0))
    viol = np.maximum(viol, 0.0)
    floor = COLD_SLACK_FLOOR if warm is None else 1e-4
    g = np.where(st.soft, 1.0 / np.where(st.soft, st.rho, 1.0), 0.0)
    e = np.where(st.soft, viol / np.where(g > 0, g, 1.0) + floor, 0.0)
    s_l = np.where(has_l, np.maximum(cx - lo + g * e, floor), 1.0)
    s_u = np.where(has_u, np.maximum(hi - cx + g * e, floor), 1.0)
    s_e = np.where(st.soft, e, 1.0)
    if warm is None:
        z_l = np.where(has_l, 1.0, 0.0)
        z_u = np.where(has_u, 1.0, 0.0)
    else:
        z_l = np.where(has_l, np.maximum(warm["z_l"], floor), 0.0)
        z_u = np.where(has_u, np.maximum(warm["z_u"], floor), 0.0)
    # dual feasible for e: 1 - g (z_l + z_u) - z_e = 0 where that is positive
    z_e = np.where(st.soft, np.maximum(1.0 - g * (z_l + z_u), 0.5), 0.0)
    return IpmState(x=x, e=e, s_l=s_l, s_u=s_u, s_e=s_e, z_l=z_l, z_u=z_u, z_e=z_e)


def _max_step(v: np.ndarray, dv: np.ndarray) -> float:
    neg = dv < 0
    if not neg.any():
        return 1.0
    return float(min(1.0, np.min(-v[neg] / dv[neg])))


def interior_point(st: Stacked, state: IpmState, *, tol: float = 1e-9, max_iter: int = 100,
                   cancel: Callable[[], bool] | None = None) -> IpmOutcome:
    rows = _Rows(st)
    has_l = np.isfinite(st.lo).astype(float)
    has_u = np.isfinite(st.hi).astype(float)
    soft = st.soft.astype(float)
    lo = np.where(has_l > 0, st.lo, 0.0)
    hi = np.where(has_u > 0, st.hi, 0.0)
    free = (~st.fixed).astype(float)
    n_comp = max(1.0, has_l.sum() + has_u.sum() + soft.sum())
    q_scale = 1.0 + float(np.max(np.abs(st.q))) if st.q.size else 1.0
    x, e = state.x.copy(), state.e.copy()
    s_l, s_u, s_e = state.s_l.copy(), state.s_u.copy(), state.s_e.copy()
    z_l, z_u, z_e = state.z_l.copy(), state.z_u.copy(), state.z_e.copy()
    g = np.where(st.soft, 1.0 / np.where(st.soft, st.rho, 1.0), 0.0)
    residual = np.inf
    status, message = "max_iterations", f"no convergence in {max_iter} iterations"
    it = 0
    best: tuple = (np.inf, None, np.inf)
    for it in range(1, max_iter + 1):
        if cancel is not None and cancel():
            status, message, it = "cancelled", "cancelled by the caller", it - 1
            break
        cx = rows.mul(x)
        r_pl = has_l * (-cx - g * e + s_l + lo)
        r_pu = has_u * (cx - g * e + s_u - hi)
        r_pe = soft * (-e + s_e)
        qx = _q_mul(st, x)
        ctz = rows.tmul(has_u * z_u - has_l * z_l)
        r_dx = free * (qx + st.q + ctz)
        r_de = soft * (1.0 - g * (has_l * z_l + has_u * z_u) - z_e)
        mu = float(has_l @ (s_l * z_l) + has_u @ (s_u * z_u) + soft @ (s_e * z_e)) / n_comp
        r_primal = max(_inf_norm(r_pl), _inf_norm(r_pu), _inf_norm(r_pe))
        # relative to the size of the terms that must cancel
        r_dual = max(_inf_norm(r_dx) / (q_scale + max(_inf_norm(free * qx), _inf_norm(free * ctz))),
                     _inf_norm(r_de))
        residual = max(r_primal, r_dual)
        if TRACE:
            print(f"it {it:3d} mu {mu:.2e} rp {r_primal:.2e} rd {r_dual:.2e}")
        if r_primal < tol and r_dual < tol and mu < tol:
            status, message, it = "optimal", "converged", it - 1
            break
        score = max(r_primal, r_dual, mu)
        if score < best[0]:
            best = (score, (x, e, s_l, s_u, s_e, z_l, z_u, z_e), max(r_primal, r_dual))
        w_l, w_u, w_e = has_l * z_l / s_l, has_u * z_u / s_u, soft * z_e / s_e
        E = np.where(soft > 0, g * g * (w_l + w_u) + w_e, 1.0)
        dw = w_l - w_u
        # (w_l + w_u) - g^2 dw^2 / E, written without cancellation
        d = np.where(soft > 0, (4.0 * g * g * w_l * w_u + w_e * (w_l + w_u)) / E, w_l + w_u)
        ab = _band_matrix(st, *rows.gram_bands(d))
        factor = _factor(ab)
        if factor is None:
            status, message = "inaccurate", "Newton matrix lost positive definiteness"
            break

        def newton(rc_l: np.ndarray, rc_u: np.ndarray, rc_e: np.ndarray):
            t_l = has_l * (z_l * r_pl - rc_l) / s_l
            t_u = has_u * (z_u * r_pu - rc_u) / s_u
            t_e = soft * (z_e * r_pe - rc_e) / s_e
            rhs_e = soft * (-r_de + g * (t_l + t_u) + t_e)
            rhs_x = -r_dx - rows.tmul(t_u - t_l + g * dw * rhs_e / E)
            dx, _ = lapack.dpbtrs(factor, (free * rhs_x)[:, None], lower=1)
            dx = free * dx[:, 0]
            cdx = rows.mul(dx)
            de = soft * (rhs_e - g * dw * cdx) / E
            a_l, a_u, a_e = -cdx - g * de, cdx - g * de, -de
            ds_l, ds_u, ds_e = has_l * (-r_pl - a_l), has_u * (-r_pu - a_u), soft * (-r_pe - a_e)
            dz_l, dz_u, dz_e = w_l * a_l + t_l, w_u * a_u + t_u, w_e * a_e + t_e
            return dx, de, ds_l, ds_u, ds_e, dz_l, dz_u, dz_e

        # predictor (affine scaling)
        aff = newton(has_l * s_l * z_l, has_u * s_u * z_u, soft * s_e * z_e)
        alpha = _step_length((s_l, s_u, s_e, z_l, z_u, z_e), aff[2:])
        mu_aff = float(has_l @ ((s_l + alpha * aff[2]) * (z_l + alpha * aff[5]))
                       + has_u @ ((s_u + alpha * aff[3]) * (z_u + alpha * aff[6]))
                       + soft @ ((s_e + alpha * aff[4]) * (z_e + alpha * aff[7]))) / n_comp
        sigma = min(1.0, (mu_aff / mu) ** 3) if mu > 0 else 0.0
        # corrector with centring
        step = newton(has_l * (s_l * z_l + aff[2] * aff[5] - sigma * mu),
                      has_u * (s_u * z_u + aff[3] * aff[6] - sigma * mu),
                      soft * (s_e * z_e + aff[4] * aff[7] - sigma * mu))
        alpha = min(1.0, 0.995 * _step_length((s_l, s_u, s_e, z_l, z_u, z_e), step[2:], scale=1.0))
        if not all(np.all(np.isfinite(v)) for v in step):
            status, message = "inaccurate", "non-finite Newton step"
            break
        dx, de, ds_l, ds_u, ds_e, dz_l, dz_u, dz_e = step
        if TRACE:
            print(f"     alpha {alpha:.3e} sigma {sigma:.2e}")
        x = x + alpha * dx
        e = e + alpha * de
        s_l, s_u, s_e = _keep_positive(s_l + alpha * ds_l, has_l), _keep_positive(s_u + alpha * ds_u, has_u), \
            _keep_positive(s_e + alpha * ds_e, soft)
        z_l, z_u, z_e = _keep_positive(z_l + alpha * dz_l, has_l, 0.0), \
            _keep_positive(z_u + alpha * dz_u, has_u, 0.0), _keep_positive(z_e + alpha * dz_e, soft, 0.0)
    if status in ("max_iterations", "inaccurate") and best[1] is not None:
        # round-off stalls the last digits: keep the best iterate, and call it converged when close
        x, e, s_l, s_u, s_e, z_l, z_u, z_e = best[1]
        residual = best[2]
        if best[0] < ACCEPTABLE_RESIDUAL:
            status, message = "optimal", f"converged to reduced accuracy ({best[0]:.1e}) after {message}"
    state = IpmState(x=x, e=e, s_l=s_l, s_u=s_u, s_e=s_e, z_l=z_l, z_u=z_u, z_e=z_e)
    return IpmOutcome(state=state, status=status, iterations=it, residual=float(residual), message=message)


def _factor(ab: np.ndarray) -> np.ndarray | None:
    """Banded Cholesky; when round-off makes it fail (huge barrier weights on nearly dependent
    acceleration rows), retry with a growing diagonal regularisation, relative to the diagonal."""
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


def _keep_positive(v: np.ndarray, mask: np.ndarray, unused: float = 1.0) -> np.ndarray:
    """Entries of absent sides stay at a neutral value; present ones stay strictly positive."""
    return np.where(mask > 0, np.maximum(v, 1e-300), unused)


def _step_length(values: tuple[np.ndarray, ...], steps: tuple[np.ndarray, ...], scale: float = 1.0) -> float:
    alpha = 1.0
    for v, dv in zip(values, steps):
        alpha = min(alpha, _max_step(v, dv))
    return alpha * scale


def _inf_norm(v: np.ndarray) -> float:
    return float(np.max(np.abs(v))) if v.size else 0.0
