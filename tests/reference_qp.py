"""Reference solutions of the spacetime problem by general sparse QP solvers (Clarabel, OSQP, PIQP).

This builds the exact problem of solver/__init__.py's docstring as one sparse QP, independently of
the solver package (only the `Problem` data class is shared):

  variables  x (n_frames per parameter, stacked parameter-major) and v >= 0 (one per soft row)
  minimise   sum_i w_i (sample(t_i) - mean_i)^2 + smoothing fps^3 sum_k (D2 x)_k^2 + sum_j rho_j v_j
  hard       |D2 x| <= accel/fps^2,   -fall/fps <= D1 x <= rise/fps,   value_min <= x <= value_max
  soft       lo_j - v_j <= g_j x <= hi_j + v_j

with rho_j = elastic_penalty * scale * importance_j (importance 1 + w_i for a target's range,
2 for the other soft rows), violations in the row's own units (units per frame for velocity rows).

Internally every parameter is mapped to x~ = (x - offset) / scale (`parameter_scale`), which only
conditions the QP: the objective is divided by scale^2 and the penalty becomes elastic_penalty *
importance per unit of scaled violation, the same optimum.

Choices where the docstring leaves room (resolved as the implementation in solver/assemble.py does,
checked by tests/test_solver_reference.py::test_reference_conventions_match_solver):
  * scale = half the spread of the parameter's values, "values" being target means, rest values
    and value-bound limits (not the hard value_min/value_max, as solver/assemble.py); if they are all equal, max(1, |value|) (1 for no values / value 0).
  * rest poses: since commit cc027eb the docstring pins them (x_0 = x_1 = rest_start, x_{n-1} = x_{n-2} =
    rest_end as hard rows, REST_ROWS = "pinned"), and re-solves them as soft rows only when they conflict
    with the physical limits. The soft form is "value_velocity": x_0 = rest (value) and x_1 - x_0 = 0
    (zero velocity), each with its own violation and importance 1.1, likewise at the end, as
    solver/assemble.py does with pin_rest=False ("value_value", x_0 = rest and x_1 = rest, is the other
    reading of the original docstring). `rest_mode(problem)` picks pinned or soft like the docstring.
  * a two-sided soft row (range, velocity or value bound with min and max) has ONE violation variable.
  * sample(t) uses k = min(floor(t fps), n-2), f = t fps - k exactly as documented.

Solvers and what to trust: a tight Clarabel solve sometimes stops with
insufficient progress and is then far off; OSQP at default tolerances is far off between targets.
Compare only unique quantities (objective, feasibility, values at targets of positive weight), and
against two independent solvers (`consensus`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from solver import Problem
from solver.problem import Parameter

DEFAULT_ELASTIC_PENALTY = 1e3
TARGET_IMPORTANCE_FLOOR = 1.0
OTHER_IMPORTANCE = 2.0
REST_ROWS = "pinned"

# row kinds
ACCEL, VELOCITY, RANGE, REST_START, REST_END, VELOCITY_AT, VALUE_BOUND, VALUE_LIMIT = (
    "accel", "velocity", "range", "rest_start", "rest_end", "velocity_at", "value_bound", "value_limit")
SOFT_KINDS = (RANGE, REST_START, REST_END, VELOCITY_AT, VALUE_BOUND)


def soft_kinds(rest_rows: str = REST_ROWS) -> tuple[str, ...]:
    if rest_rows not in ("value_velocity", "value_value", "pinned"):
        raise ValueError(f"rest_rows: expected 'value_velocity', 'value_value' or 'pinned', got {rest_rows!r}")
    return (RANGE, VELOCITY_AT, VALUE_BOUND) if rest_rows == "pinned" else SOFT_KINDS


def rest_mode(problem) -> str:
    """"pinned" when the pinned rest poses are compatible with the physical (hard) limits, else the
    soft form "value_velocity" (the documented rule). Decided by a feasibility LP (Clarabel)."""
    if not any(p.rest_start is not None or p.rest_end is not None for p in problem.parameters):
        return "pinned"
    qp = build_qp(problem, elastic=False, phase1=True, rest_rows="pinned")
    # keep only the hard rows (soft rows of the non-elastic QP are the targets' etc.: drop them)
    n_hard = qp.A.shape[0] - qp.n_soft_rows
    sub = QP(P=sp.csc_matrix((qp.nx, qp.nx)), q=np.zeros(qp.nx), const=0.0, A=qp.A[:n_hard], l=qp.l[:n_hard],
             u=qp.u[:n_hard], n=qp.n, p=qp.p, n_soft=0, offset=qp.offset, scale=qp.scale,
             soft_param=qp.soft_param, soft_kind=qp.soft_kind, soft_item=qp.soft_item, soft_rho=qp.soft_rho,
             P_smooth=qp.P_smooth, elastic=False)
    # default tolerances: a pure feasibility LP at tight ones can stop with InsufficientProgress
    for settings in ({}, CLARABEL_TIGHT):
        status = str(setup_clarabel(sub, dict(settings)).solve().status)
        if "Infeasible" in status:
            return "value_velocity"
        if status.endswith("Solved"):
            return "pinned"
    raise RuntimeError(f"rest_mode: the feasibility LP did not decide ({status})")


# ----------------------------------------------------------------------------- conventions


def parameter_scale(par: Parameter) -> tuple[float, float]:
    """(offset, scale): offset the middle, scale half the spread of the parameter's values."""
    values = [t.mean for t in par.targets]
    values += [v for v in (par.rest_start, par.rest_end) if v is not None]
    for b in par.value_bounds:
        values += [v for v in (b.min, b.max) if v is not None]
    if not values:
        return 0.0, 1.0
    lo, hi = min(values), max(values)
    if hi == lo:
        return 0.5 * (lo + hi), (max(1.0, abs(lo)) if lo != 0 else 1.0)
    return 0.5 * (lo + hi), max(0.5 * (hi - lo), 1e-6 * max(1.0, abs(lo), abs(hi)))


def sample_weights(times, fps: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """k, f with sample(t) = (1-f) x_k + f x_{k+1}, k = min(floor(t fps), n-2)."""
    pos = np.asarray(times, float) * fps
    k = np.minimum(np.floor(pos).astype(np.int64), n - 2)
    k = np.maximum(k, 0)
    return k, pos - k


def sample(x: np.ndarray, times, fps: float) -> np.ndarray:
    k, f = sample_weights(times, fps, x.shape[0])
    return (1.0 - f) * x[k] + f * x[k + 1]


# ----------------------------------------------------------------------------- rows


@dataclass
class Rows:
    """Constraint rows of one parameter in scaled units: g x~ in [lo, hi], g on frames k0, k0+1, k0+2."""

    k0: list = field(default_factory=list)
    c: list = field(default_factory=list)
    lo: list = field(default_factory=list)
    hi: list = field(default_factory=list)
    kind: list = field(default_factory=list)
    item: list = field(default_factory=list)
    importance: list = field(default_factory=list)

    def add(self, k0, c, lo, hi, kind, item, importance=0.0):
        k0 = np.atleast_1d(np.asarray(k0, np.int64))
        m = k0.size
        self.k0.append(k0)
        self.c.append(np.broadcast_to(np.asarray(c, float), (m, 3)).copy())
        self.lo.append(np.broadcast_to(np.asarray(lo, float), (m,)).copy())
        self.hi.append(np.broadcast_to(np.asarray(hi, float), (m,)).copy())
        self.kind += [kind] * m
        self.item.append(np.broadcast_to(np.asarray(item, np.int64), (m,)).copy())
        self.importance.append(np.broadcast_to(np.asarray(importance, float), (m,)).copy())

    def arrays(self):
        if not self.k0:
            return (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.array([], object),
                    np.zeros(0, np.int64), np.zeros(0))
        return (np.concatenate(self.k0), np.concatenate(self.c), np.concatenate(self.lo), np.concatenate(self.hi),
                np.array(self.kind, object), np.concatenate(self.item), np.concatenate(self.importance))


def parameter_rows(par: Parameter, fps: float, n: int, offset: float, scale: float,
                   rest_rows: str = REST_ROWS) -> Rows:
    rows = Rows()
    o, s = offset, scale
    if par.accel_limit is not None:
        a = par.accel_limit / fps ** 2 / s
        rows.add(np.arange(0, n - 2), (1.0, -2.0, 1.0), -a, a, ACCEL, 0)
    if par.rise_limit is not None or par.fall_limit is not None:
        hi = math.inf if par.rise_limit is None else par.rise_limit / fps / s
        lo = -math.inf if par.fall_limit is None else -par.fall_limit / fps / s
        rows.add(np.arange(0, n - 1), (-1.0, 1.0, 0.0), lo, hi, VELOCITY, 0)
    vmin, vmax = getattr(par, "value_min", None), getattr(par, "value_max", None)
    if vmin is not None or vmax is not None:  # hard value limits at every frame (Parameter.value_min/max)
        lo = -math.inf if vmin is None else (vmin - o) / s
        hi = math.inf if vmax is None else (vmax - o) / s
        rows.add(np.arange(0, n), (1.0, 0.0, 0.0), lo, hi, VALUE_LIMIT, 0)
    if par.range_sigmas is not None:
        for i, t in enumerate(par.targets):
            if t.sigma is None:
                continue
            k, f = sample_weights([t.time], fps, n)
            m = (t.mean - o) / s
            half = par.range_sigmas * t.sigma / s
            rows.add(k, (1.0 - f[0], f[0], 0.0), m - half, m + half, RANGE, i, TARGET_IMPORTANCE_FLOOR + t.weight)
    for kind, value, first in ((REST_START, par.rest_start, True), (REST_END, par.rest_end, False)):
        if value is None:
            continue
        r = (value - o) / s
        if first:
            rows.add(0, (1.0, 0.0, 0.0), r, r, kind, 0, OTHER_IMPORTANCE)
            if rest_rows in ("value_velocity", "pinned"):
                rows.add(0, (-1.0, 1.0, 0.0), 0.0, 0.0, kind, 1, OTHER_IMPORTANCE)
            else:
                rows.add(1, (1.0, 0.0, 0.0), r, r, kind, 1, OTHER_IMPORTANCE)
        else:
            rows.add(n - 1, (1.0, 0.0, 0.0), r, r, kind, 0, OTHER_IMPORTANCE)
            if rest_rows in ("value_velocity", "pinned"):
                rows.add(n - 2, (-1.0, 1.0, 0.0), 0.0, 0.0, kind, 1, OTHER_IMPORTANCE)
            else:
                rows.add(n - 2, (1.0, 0.0, 0.0), r, r, kind, 1, OTHER_IMPORTANCE)
    for i, v in enumerate(par.velocity_constraints):
        k, _ = sample_weights([v.time], fps, n)
        lo = -math.inf if v.min is None else v.min / fps / s
        hi = math.inf if v.max is None else v.max / fps / s
        rows.add(k, (-1.0, 1.0, 0.0), lo, hi, VELOCITY_AT, i, OTHER_IMPORTANCE)
    for i, b in enumerate(par.value_bounds):
        k, f = sample_weights([b.time], fps, n)
        lo = -math.inf if b.min is None else (b.min - o) / s
        hi = math.inf if b.max is None else (b.max - o) / s
        rows.add(k, (1.0 - f[0], f[0], 0.0), lo, hi, VALUE_BOUND, i, OTHER_IMPORTANCE)
    return rows


# ----------------------------------------------------------------------------- the QP


@dataclass
class QP:
    """1/2 z'Pz + q'z + const, rows l <= A z <= u, z = [x~ (n*p), v (m_soft)], v >= 0 (also rows of A)."""

    P: sp.csc_matrix  # full symmetric
    q: np.ndarray
    const: float
    A: sp.csc_matrix  # constraint rows: hard rows, soft rows (two per finite side), v >= 0
    l: np.ndarray
    u: np.ndarray
    n: int
    p: int
    n_soft: int
    offset: np.ndarray
    scale: np.ndarray
    # per soft variable: parameter, kind, item, penalty per unit of scaled violation
    soft_param: np.ndarray
    soft_kind: np.ndarray
    soft_item: np.ndarray
    soft_rho: np.ndarray
    # the smoothing part of P (x block only), to report it
    P_smooth: sp.csc_matrix
    elastic: bool
    n_soft_rows: int = 0  # non-elastic QP: the last n_soft_rows rows of A are the (hardened) soft rows

    @property
    def nx(self) -> int:
        return self.n * self.p

    @property
    def nz(self) -> int:
        return self.nx + self.n_soft

    def trajectory(self, z: np.ndarray) -> np.ndarray:
        xs = np.asarray(z[:self.nx]).reshape(self.p, self.n).T
        return self.offset + self.scale * xs

    def scaled(self, traj: np.ndarray) -> np.ndarray:
        return ((traj - self.offset) / self.scale).T.reshape(-1)


def _second_difference(n: int) -> sp.csr_matrix:
    return sp.diags([np.ones(n - 2), -2 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n), format="csr")


def build_qp(problem: Problem, *, elastic_penalty: float = DEFAULT_ELASTIC_PENALTY, elastic: bool = True,
             phase1: bool = False, rest_rows: str = REST_ROWS) -> QP:
    """The spacetime QP of `problem`.

    elastic=False makes every soft row hard (no v): the "hard problem" whose solution the elastic one
    equals when the penalty is exact. phase1=True drops the quadratic objective (an LP: minimal
    weighted violation subject to the hard rows).
    """
    fps, n, pars = problem.fps, problem.n_frames, problem.parameters
    p = len(pars)
    offset = np.zeros(p)
    scale = np.ones(p)
    c_s = problem.smoothing * fps ** 3
    D2 = _second_difference(n)
    G = (D2.T @ D2).tocsc()
    P_blocks, q_parts = [], []
    const = 0.0
    hard_rows, soft_rows = [], []  # (global frame index array k0 + base, c, lo, hi) ...
    soft_meta = []
    for j, par in enumerate(pars):
        o, s = parameter_scale(par)
        offset[j], scale[j] = o, s
        # objective: sum w (S x~ - m~)^2
        tw = np.array([t.weight for t in par.targets], float)
        tt = np.array([t.time for t in par.targets], float)
        tm = np.array([(t.mean - o) / s for t in par.targets], float)
        pos = tw > 0
        if pos.any():
            k, f = sample_weights(tt[pos], fps, n)
            m = int(pos.sum())
            S = sp.csr_matrix((np.concatenate([1 - f, f]), (np.tile(np.arange(m), 2), np.concatenate([k, k + 1]))),
                              shape=(m, n))
            W = sp.diags(tw[pos])
            Pj = 2.0 * (S.T @ W @ S)
            qj = -2.0 * (S.T @ (tw[pos] * tm[pos]))
            const += float(np.sum(tw[pos] * tm[pos] ** 2))
        else:
            Pj = sp.csc_matrix((n, n))
            qj = np.zeros(n)
        if phase1:
            Pj = sp.csc_matrix((n, n))
            qj = np.zeros(n)
        else:
            Pj = Pj + 2.0 * c_s * G
        P_blocks.append(sp.csc_matrix(Pj))
        q_parts.append(np.asarray(qj).ravel())
        rows = parameter_rows(par, fps, n, o, s, rest_rows)
        k0, c, lo, hi, kind, item, imp = rows.arrays()
        soft = np.isin(kind.astype(str), soft_kinds(rest_rows)) if kind.size else np.zeros(0, bool)
        base = j * n
        hard_rows.append((k0[~soft] + base, c[~soft], lo[~soft], hi[~soft]))
        soft_rows.append((k0[soft] + base, c[soft], lo[soft], hi[soft]))
        for kk, ii, im in zip(kind[soft], item[soft], imp[soft]):
            soft_meta.append((j, kk, ii, im))
    nx = n * p
    P_x = sp.block_diag(P_blocks, format="csc")
    P_smooth = sp.block_diag([2.0 * c_s * G] * p, format="csc") if not phase1 else sp.csc_matrix((nx, nx))
    q_x = np.concatenate(q_parts)

    def cat(parts, idx):
        return np.concatenate([pp[idx] for pp in parts]) if parts else np.zeros(0)

    hk0, hc, hlo, hhi = (cat(hard_rows, i) for i in range(4))
    sk0, sc, slo, shi = (cat(soft_rows, i) for i in range(4))
    hk0 = hk0.astype(np.int64)
    sk0 = sk0.astype(np.int64)
    hc = hc.reshape(-1, 3)
    sc = sc.reshape(-1, 3)
    m_soft = sk0.size
    soft_param = np.array([m[0] for m in soft_meta], np.int64)
    soft_kind = np.array([m[1] for m in soft_meta], object)
    soft_item = np.array([m[2] for m in soft_meta], np.int64)
    soft_imp = np.array([m[3] for m in soft_meta], float)
    soft_rho = elastic_penalty * soft_imp

    def band(k0, c, row0):
        rr, cc, vv = [], [], []
        for a in range(3):
            nz = c[:, a] != 0
            rr.append(row0 + np.nonzero(nz)[0])
            cc.append(k0[nz] + a)
            vv.append(c[nz, a])
        return np.concatenate(rr), np.concatenate(cc), np.concatenate(vv)

    r_list, c_list, v_list, l_list, u_list = [], [], [], [], []
    nh = hk0.size
    rr, cc, vv = band(hk0, hc, 0)
    r_list.append(rr); c_list.append(cc); v_list.append(vv); l_list.append(hlo); u_list.append(hhi)
    row = nh
    if elastic:
        nz = nx + m_soft
        # lower sides: g x + v >= lo ; upper sides: g x - v <= hi
        for side, sign in (("lo", 1.0), ("hi", -1.0)):
            bound = slo if side == "lo" else shi
            keep = np.isfinite(bound)
            idx = np.nonzero(keep)[0]
            rr, cc, vv = band(sk0[keep], sc[keep], row)
            r_list += [rr, row + np.arange(idx.size)]
            c_list += [cc, nx + idx]
            v_list += [vv, np.full(idx.size, sign)]
            if side == "lo":
                l_list.append(bound[keep]); u_list.append(np.full(idx.size, np.inf))
            else:
                l_list.append(np.full(idx.size, -np.inf)); u_list.append(bound[keep])
            row += idx.size
        # v >= 0
        r_list.append(row + np.arange(m_soft)); c_list.append(nx + np.arange(m_soft)); v_list.append(np.ones(m_soft))
        l_list.append(np.zeros(m_soft)); u_list.append(np.full(m_soft, np.inf))
        row += m_soft
        P = sp.block_diag([P_x, sp.csc_matrix((m_soft, m_soft))], format="csc")
        q = np.concatenate([q_x, soft_rho])
        n_soft = m_soft
    else:
        nz = nx
        rr, cc, vv = band(sk0, sc, row)
        r_list.append(rr); c_list.append(cc); v_list.append(vv); l_list.append(slo); u_list.append(shi)
        row += m_soft
        P, q, n_soft = P_x, q_x, 0
        soft_param = soft_param[:0]; soft_kind = soft_kind[:0]; soft_item = soft_item[:0]; soft_rho = soft_rho[:0]
    A = sp.csc_matrix((np.concatenate(v_list), (np.concatenate(r_list), np.concatenate(c_list))), shape=(row, nz))
    n_soft_rows = m_soft if not elastic else 0
    return QP(P=sp.csc_matrix(P), q=q, const=const if not phase1 else 0.0, A=A, l=np.concatenate(l_list),
              u=np.concatenate(u_list), n=n, p=p, n_soft=n_soft, offset=offset, scale=scale,
              soft_param=soft_param, soft_kind=soft_kind, soft_item=soft_item, soft_rho=soft_rho,
              P_smooth=P_smooth, elastic=elastic, n_soft_rows=n_soft_rows)


# ----------------------------------------------------------------------------- measuring a trajectory


def paper_objective(problem: Problem, traj: np.ndarray) -> float:
    """sum over parameters and targets of w_i (S(t_i) - mean_i)^2, original units."""
    total = 0.0
    for j, par in enumerate(problem.parameters):
        if not par.targets:
            continue
        t = np.array([tg.time for tg in par.targets])
        m = np.array([tg.mean for tg in par.targets])
        w = np.array([tg.weight for tg in par.targets])
        total += float(np.sum(w * (sample(traj[:, j], t, problem.fps) - m) ** 2))
    return total


def smoothing_objective(problem: Problem, traj: np.ndarray) -> float:
    d2 = traj[:-2] - 2 * traj[1:-1] + traj[2:]
    return float(problem.smoothing * problem.fps ** 3 * np.sum(d2 ** 2))


def target_values(problem: Problem, traj: np.ndarray, *, positive_weight: bool = True) -> list[np.ndarray]:
    """S(t_i) per parameter (only targets with w > 0 when positive_weight)."""
    out = []
    for j, par in enumerate(problem.parameters):
        t = np.array([tg.time for tg in par.targets if tg.weight > 0 or not positive_weight])
        out.append(sample(traj[:, j], t, problem.fps) if t.size else np.zeros(0))
    return out


def target_violations(problem: Problem, traj: np.ndarray) -> list[np.ndarray]:
    """Per parameter and target: how far S(t_i) lies outside mean +- range_sigmas * sigma (0 when met)."""
    out = []
    for j, par in enumerate(problem.parameters):
        viol = np.zeros(len(par.targets))
        if par.targets:
            t = np.array([tg.time for tg in par.targets])
            val = sample(traj[:, j], t, problem.fps)
            for i, tg in enumerate(par.targets):
                if tg.sigma is not None and par.range_sigmas is not None:
                    viol[i] = max(0.0, abs(val[i] - tg.mean) - par.range_sigmas * tg.sigma)
        out.append(viol)
    return out


@dataclass
class Measured:
    hard_violation_scaled: float  # largest violation of a hard row, scaled units (x / scale per row)
    soft_violation: np.ndarray  # per soft row, scaled units
    soft_param: np.ndarray
    soft_kind: np.ndarray
    soft_item: np.ndarray
    weighted_violation: float  # sum rho_j v_j in original objective units (rho_j = EP * scale * importance)
    weighted_violation_per_param: np.ndarray


def measure(problem: Problem, traj: np.ndarray, *, elastic_penalty: float = DEFAULT_ELASTIC_PENALTY,
            rest_rows: str = REST_ROWS) -> Measured:
    """Feasibility of a trajectory: hard-row violation (scaled) and soft-row violations."""
    hard_max = 0.0
    sv, spar, skind, sitem, wpp = [], [], [], [], np.zeros(len(problem.parameters))
    for j, par in enumerate(problem.parameters):
        o, s = parameter_scale(par)
        xs = (traj[:, j] - o) / s
        xs_pad = np.concatenate([xs, [0.0, 0.0]])
        k0, c, lo, hi, kind, item, imp = parameter_rows(par, problem.fps, problem.n_frames, o, s, rest_rows).arrays()
        if k0.size == 0:
            continue
        g = c[:, 0] * xs_pad[k0] + c[:, 1] * xs_pad[k0 + 1] + c[:, 2] * xs_pad[k0 + 2]
        viol = np.maximum(0.0, np.maximum(lo - g, g - hi))
        soft = np.isin(kind.astype(str), soft_kinds(rest_rows))
        if (~soft).any():
            hard_max = max(hard_max, float(np.max(viol[~soft])))
        sv.append(viol[soft]); spar.append(np.full(int(soft.sum()), j)); skind.append(kind[soft]); sitem.append(item[soft])
        # original units: rho_orig * v_orig = EP * s * imp * (s * v~)
        wpp[j] = float(np.sum(elastic_penalty * imp[soft] * viol[soft])) * s * s
    cat = (lambda a, dt: np.concatenate(a) if a else np.zeros(0, dt))
    return Measured(hard_violation_scaled=hard_max, soft_violation=cat(sv, float), soft_param=cat(spar, np.int64),
                    soft_kind=cat(skind, object), soft_item=cat(sitem, np.int64),
                    weighted_violation=float(wpp.sum()), weighted_violation_per_param=wpp)


# ----------------------------------------------------------------------------- solving


@dataclass
class RefResult:
    solver: str
    status: str
    ok: bool  # the solver claims convergence to its tolerance
    trajectory: np.ndarray
    objective: float  # paper objective only (original units)
    smoothing_objective: float
    weighted_violation: float  # sum rho_j v_j measured on the trajectory (original objective units)
    total: float  # objective + smoothing + weighted violation (what the elastic QP minimises)
    hard_violation_scaled: float
    solve_time: float  # the solve call only (matrix building excluded)
    iterations: int
    z: np.ndarray = field(repr=False, default=None)


CLARABEL_TIGHT = dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, tol_ktratio=1e-9, max_iter=500)
OSQP_TIGHT = dict(eps_abs=1e-9, eps_rel=1e-9, polishing=True, max_iter=1_000_000, polish_refine_iter=10)
# a tight Clarabel solve sometimes stops with InsufficientProgress / AlmostSolved: retry here
CLARABEL_RETRY = dict(tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10, tol_ktratio=1e-8, max_iter=500)
# active-set guesses for the polish, tried in turn: an interior point's answer can sit ~1e-6 off its bounds
POLISH_ACTIVE_TOLERANCES = (1e-7, 1e-5)
PIQP_TIGHT = dict(eps_abs=1e-10, eps_rel=1e-11, max_iter=500)


def _clarabel_data(qp: QP):
    """Clarabel form A z + s = b: equality rows (l == u) in the zero cone, one row per finite side else."""
    A = qp.A.tocsr()
    eq = np.isfinite(qp.l) & (qp.l == qp.u)
    up = np.isfinite(qp.u) & ~eq
    lo = np.isfinite(qp.l) & ~eq
    M = sp.vstack([A[eq], A[up], -A[lo]], format="csc")
    b = np.concatenate([qp.u[eq], qp.u[up], -qp.l[lo]])
    return sp.triu(qp.P, format="csc"), qp.q, M, b, int(eq.sum())


def setup_clarabel(qp: QP, settings: dict | None = None):
    import clarabel
    P, q, M, b, m_eq = _clarabel_data(qp)
    st = clarabel.DefaultSettings()
    st.verbose = False
    for key, value in (CLARABEL_TIGHT if settings is None else settings).items():
        setattr(st, key, value)
    cones = ([clarabel.ZeroConeT(m_eq)] if m_eq else []) + [clarabel.NonnegativeConeT(M.shape[0] - m_eq)]
    return clarabel.DefaultSolver(P, q, M, b, cones, st)


def setup_osqp(qp: QP, settings: dict | None = None):
    import osqp
    solver = osqp.OSQP()
    solver.setup(sp.triu(qp.P, format="csc"), qp.q, qp.A, np.maximum(qp.l, -1e30), np.minimum(qp.u, 1e30),
                 verbose=False, **(OSQP_TIGHT if settings is None else settings))
    return solver


def _piqp_data(qp: QP):
    # v >= 0 as variable bounds (the last n_soft rows of A); equality rows as A z = b; the rest G z in [h_l, h_u]
    m = qp.A.shape[0] - qp.n_soft
    A = qp.A.tocsr()[:m]
    l, u = qp.l[:m], qp.u[:m]
    eq = np.isfinite(l) & (l == u)
    Aeq = A[eq].tocsc() if eq.any() else None
    beq = u[eq] if eq.any() else None
    x_l = np.concatenate([np.full(qp.nx, -np.inf), np.zeros(qp.n_soft)])
    x_u = np.full(qp.nz, np.inf)
    return sp.triu(qp.P, format="csc"), qp.q, Aeq, beq, A[~eq].tocsc(), l[~eq], u[~eq], x_l, x_u


def setup_piqp(qp: QP, settings: dict | None = None):
    import piqp
    P, q, Aeq, beq, G, hl, hu, x_l, x_u = _piqp_data(qp)
    solver = piqp.SparseSolver()
    solver.settings.verbose = False
    for key, value in (PIQP_TIGHT if settings is None else settings).items():
        setattr(solver.settings, key, value)
    solver.setup(P, q, Aeq, beq, G, hl, hu, x_l, x_u)
    return solver


def run(qp: QP, name: str, solver_obj) -> tuple[np.ndarray, str, bool, float, int]:
    """Solve an already set-up peer; returns z, status, ok, solve seconds, iterations."""
    if name == "clarabel":
        t0 = time.perf_counter()
        sol = solver_obj.solve()
        dt = time.perf_counter() - t0
        status = str(sol.status)
        return np.asarray(sol.x), status, status.endswith("Solved") and "Almost" not in status, dt, int(sol.iterations)
    if name == "osqp":
        t0 = time.perf_counter()
        res = solver_obj.solve(raise_error=False)
        dt = time.perf_counter() - t0
        status = str(res.info.status)
        return np.asarray(res.x), status, status == "solved", dt, int(res.info.iter)
    if name == "piqp":
        import piqp
        t0 = time.perf_counter()
        status = solver_obj.solve()
        dt = time.perf_counter() - t0
        return (np.asarray(solver_obj.result.x), str(status), status == piqp.PIQP_SOLVED, dt,
                int(solver_obj.result.info.iter))
    raise ValueError(f"solver: unknown {name!r}")


SETUP = {"clarabel": setup_clarabel, "osqp": setup_osqp, "piqp": setup_piqp}


def qp_objective(qp: QP, z: np.ndarray) -> float:
    return float(0.5 * z @ (qp.P @ z) + qp.q @ z + qp.const)


def qp_infeasibility(qp: QP, z: np.ndarray) -> float:
    g = qp.A @ z
    return float(max(np.max(np.maximum(qp.l - g, 0.0), initial=0.0), np.max(np.maximum(g - qp.u, 0.0), initial=0.0)))


def polish(qp: QP, z: np.ndarray, *, act_tol: float = 1e-7, rounds: int = 6) -> tuple[np.ndarray, bool]:
    """Active-set refinement of an interior-point answer (like OSQP's polishing, done here independently).

    Rows within act_tol of a bound are taken as equalities; the equality-constrained QP is solved by a
    regularised sparse KKT factorisation with iterative refinement; rows whose multiplier has the wrong
    sign are released and rows violated are added, for a few rounds. The polished point is accepted
    only if it is feasible (1e-11) and its objective is not above the original's (1e-13 relative):
    then it is the exact optimum of the same QP to rounding, also between targets and at targets of
    tiny weight, where interior-point answers are weakly determined.
    """
    import scipy.sparse.linalg as sla
    if z is None or not np.all(np.isfinite(z)):
        return z, False
    A = qp.A.tocsr()
    g = A @ z
    scale_l = np.maximum(1.0, np.abs(np.where(np.isfinite(qp.l), qp.l, 0.0)))
    scale_u = np.maximum(1.0, np.abs(np.where(np.isfinite(qp.u), qp.u, 0.0)))
    low = np.isfinite(qp.l) & (g - qp.l <= act_tol * scale_l)
    up = np.isfinite(qp.u) & (qp.u - g <= act_tol * scale_u) & ~(low & (qp.l == qp.u))
    f0 = qp_objective(qp, z)
    best, best_f = None, f0
    nz = qp.nz
    delta = 1e-11
    for _ in range(rounds):
        rows = np.concatenate([np.nonzero(low)[0], np.nonzero(up)[0]])
        rhs_b = np.concatenate([qp.l[low], qp.u[up]])
        Aact = A[rows]
        m = rows.size
        K = sp.bmat([[qp.P, Aact.T], [Aact, None]], format="csc")
        Kreg = (K + sp.diags(np.concatenate([np.full(nz, delta), np.full(m, -delta)]))).tocsc()
        try:
            lu = sla.splu(Kreg)
        except RuntimeError:
            return z, False
        rhs = np.concatenate([-qp.q, rhs_b])
        sol = lu.solve(rhs)
        for _ in range(20):  # iterative refinement against the unregularised KKT
            r = rhs - K @ sol
            if np.max(np.abs(r)) < 1e-14 * max(1.0, np.max(np.abs(rhs))):
                break
            sol = sol + lu.solve(r)
        zz, lam = sol[:nz], sol[nz:]
        n_low = int(low.sum())
        lam_low, lam_up = lam[:n_low], lam[n_low:]
        # sign: P z + q + A' lam = 0; upper rows need lam >= 0, lower rows lam <= 0
        bad_low = np.nonzero(low)[0][lam_low > 1e-9]
        bad_up = np.nonzero(up)[0][lam_up < -1e-9]
        eq_rows = np.isfinite(qp.l) & (qp.l == qp.u)
        bad_low = bad_low[~eq_rows[bad_low]]
        gz = A @ zz
        viol_low = np.isfinite(qp.l) & (qp.l - gz > 1e-11 * scale_l) & ~low
        viol_up = np.isfinite(qp.u) & (gz - qp.u > 1e-11 * scale_u) & ~up
        if bad_low.size == 0 and bad_up.size == 0 and not viol_low.any() and not viol_up.any():
            f1 = qp_objective(qp, zz)
            if qp_infeasibility(qp, zz) <= 1e-11 * max(1.0, np.max(np.abs(qp.l[np.isfinite(qp.l)]), initial=1.0)) \
                    and f1 <= best_f + 1e-13 * max(1.0, abs(best_f)):
                best, best_f = zz, f1
            break
        low[bad_low] = False
        up[bad_up] = False
        low |= viol_low
        up |= viol_up & ~low
    if best is None:
        return z, False
    return best, True


def solve_reference(problem: Problem, solver: str = "clarabel", *, qp: QP | None = None, settings: dict | None = None,
                    elastic_penalty: float = DEFAULT_ELASTIC_PENALTY, rest_rows: str = REST_ROWS,
                    polished: bool = False) -> RefResult:
    """Solve the elastic QP of `problem` with one peer solver (tight settings unless given).

    polished=True refines the answer by `polish` (status gets " +polished" when it was accepted)."""
    qp = build_qp(problem, elastic_penalty=elastic_penalty, rest_rows=rest_rows) if qp is None else qp
    obj = SETUP[solver](qp, settings)
    z, status, ok, dt, it = run(qp, solver, obj)
    if solver == "clarabel" and settings is None and not ok:
        z2, status2, ok2, dt2, it2 = run(qp, solver, SETUP[solver](qp, CLARABEL_RETRY))
        if ok2:
            z, status, ok, dt, it = z2, f"{status2} (retry at 1e-10 after {status})", ok2, dt2, it2
    if polished and z is not None:
        # the polish checks the KKT conditions itself, so it can also certify an answer whose solver stopped
        # just short of its tolerances (Clarabel's AlmostSolved); a wider active-set guess is the fallback
        for act_tol in POLISH_ACTIVE_TOLERANCES:
            z, accepted = polish(qp, z, act_tol=act_tol)
            if accepted:
                status += " +polished" if ok else " +polished (KKT-certified)"
                ok = True
                break
    return make_result(problem, qp, solver, z, status, ok, dt, it, elastic_penalty=elastic_penalty, rest_rows=rest_rows)


def make_result(problem, qp, solver, z, status, ok, dt, it, *, elastic_penalty=DEFAULT_ELASTIC_PENALTY,
                rest_rows=REST_ROWS) -> RefResult:
    if z is None or z.size != qp.nz or not np.all(np.isfinite(z)):
        z = np.full(qp.nz, np.nan)
        traj = np.full((qp.n, qp.p), np.nan)
        return RefResult(solver, status, False, traj, math.nan, math.nan, math.nan, math.nan, math.inf, dt, it, z)
    traj = qp.trajectory(z)
    meas = measure(problem, traj, elastic_penalty=elastic_penalty, rest_rows=rest_rows)
    obj = paper_objective(problem, traj)
    smo = smoothing_objective(problem, traj)
    return RefResult(solver, status, ok, traj, obj, smo, meas.weighted_violation, obj + smo + meas.weighted_violation,
                     meas.hard_violation_scaled, dt, it, z)


def solve_all(problem: Problem, solvers=("clarabel", "osqp", "piqp"), **kw) -> dict[str, RefResult]:
    qp = build_qp(problem, **{k: v for k, v in kw.items() if k in ("elastic_penalty", "rest_rows")})
    return {name: solve_reference(problem, name, qp=qp, **kw) for name in solvers}


def phase1(problem: Problem, *, elastic_penalty: float = DEFAULT_ELASTIC_PENALTY, rest_rows: str = REST_ROWS,
           settings: dict | None = None) -> tuple[float, RefResult]:
    """Minimal weighted violation sum rho_j v_j of the soft rows subject to the hard rows (Clarabel LP).

    Returns (minimum in original objective units, the LP's result). The LP's trajectory is one of many
    minimisers; only the minimum is meaningful.
    """
    qp = build_qp(problem, elastic_penalty=elastic_penalty, phase1=True, rest_rows=rest_rows)
    # the LP objective in original units: sum_j EP * imp_j * scale_j^2 * v~_j
    cost = qp.soft_rho * qp.scale[qp.soft_param] ** 2
    qp.q = np.concatenate([np.zeros(qp.nx), cost])
    st = dict(CLARABEL_TIGHT if settings is None else settings)
    solver_obj = setup_clarabel(qp, st)
    z, status, ok, dt, it = run(qp, "clarabel", solver_obj)
    value = float(cost @ z[qp.nx:]) if np.all(np.isfinite(z)) else math.nan
    res = make_result(problem, qp, "clarabel-phase1", z, status, ok, dt, it, elastic_penalty=elastic_penalty,
                      rest_rows=rest_rows)
    return value, res


# ----------------------------------------------------------------------------- consensus


@dataclass
class Consensus:
    """The references that converged and agree with each other."""

    results: dict[str, RefResult]
    agreeing: list[str]
    objective: float
    total: float
    weighted_violation: float
    target_values: list[np.ndarray]  # from the best of the agreeing ones
    best: str
    note: str
    certified: bool = False  # the best result passed the active-set polish (KKT conditions checked)

    @property
    def ok(self) -> bool:
        return len(self.agreeing) >= 2 or self.certified


def value_range(problem: Problem) -> np.ndarray:
    """Per parameter the range used for tolerances: spread of its values (at least 1e-6)."""
    return np.array([2.0 * parameter_scale(p)[1] for p in problem.parameters])


def consensus(problem: Problem, results: dict[str, RefResult], *, rtol: float = 1e-7, atol: float = 1e-9,
              value_tol: float = 5e-5) -> Consensus:
    """Pick references that (a) claim convergence and are feasible for the hard rows (1e-7 scaled), and
    (b) agree with another such reference in the total objective (rtol/atol) and in the values at
    targets of positive weight (value_tol x the parameter's range)."""
    rng = value_range(problem)
    good = [k for k, r in results.items() if r.ok and r.hard_violation_scaled <= 1e-7 and math.isfinite(r.total)]
    tv = {k: target_values(problem, results[k].trajectory) for k in good}

    def agree(a, b):
        ra, rb = results[a], results[b]
        if abs(ra.total - rb.total) > rtol * max(abs(ra.total), abs(rb.total)) + atol:
            return False
        for j in range(len(problem.parameters)):
            if tv[a][j].size and np.max(np.abs(tv[a][j] - tv[b][j])) > value_tol * rng[j]:
                return False
        return True

    agreeing = sorted({x for a in good for b in good if a != b and agree(a, b) for x in (a, b)})
    notes = [f"{k}: {r.status}, total {r.total:.12g}, hard {r.hard_violation_scaled:.1e}" for k, r in results.items()]
    polished = [k for k in good if "+polished" in results[k].status]
    if agreeing:
        best = min(agreeing, key=lambda k: results[k].total)
    elif polished:  # no two agree, but a KKT-checked answer exists (e.g. Clarabel stopped early)
        best = min(polished, key=lambda k: results[k].total)
    else:
        best = min(good, key=lambda k: results[k].total) if good else next(iter(results))
    b = results[best]
    certified = best in polished and b.total <= min(results[k].total for k in good) + atol
    return Consensus(results, agreeing, b.objective, b.total, b.weighted_violation, target_values(problem, b.trajectory),
                     best, "; ".join(notes), certified)
