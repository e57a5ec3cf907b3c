"""Turn a Problem (or a window of it) into stacked, scaled, banded arrays for the interior point.

All parameters are stacked parameter-major into one vector of n_frames * n_params unknowns; each
parameter's values are scaled to O(1) (x~ = (x - offset) / scale) so that one tolerance fits all.
Every constraint row touches at most three consecutive frames of one parameter, so C^T D C is
pentadiagonal and the Newton matrix stays banded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .problem import Parameter, Problem

# Row kinds (codes stored per row; names used in reports and warm-start keys).
ACCEL, VELOCITY, RANGE, REST_START, REST_END, VELOCITY_AT, VALUE_BOUND, VALUE_LIMIT = range(8)

# The regular blocks of hard rows, in layout order: name, stencil over consecutive frames, row kind.
# A block has n - len(stencil) + 1 rows per parameter, laid out (n_params, rows per parameter).
BLOCK_STENCILS = {"d2": (1.0, -2.0, 1.0), "d1": (-1.0, 1.0), "d0": (1.0,)}


@dataclass(frozen=True)
class Block:
    """One regular block of hard rows: `start` is its first row, `per_param` its rows per parameter."""

    name: str
    start: int
    per_param: int

    @property
    def stencil(self) -> tuple[float, ...]:
        return BLOCK_STENCILS[self.name]

# Tiny ridge (scaled units) toward the parameter's offset: keeps Q positive definite when a
# parameter has fewer than two weighted targets. Its effect on values is far below solver tolerance.
RIDGE = 1e-10
# Hard rows narrower than this (scaled) are widened symmetrically: an interior must exist.
MIN_HARD_WIDTH = 1e-9
# Importance of soft rows in the elastic penalty: targets by their weight, the others above any target.
# The floor keeps the penalty exact (above the limit's multiplier) even for a weight-0 target: at 0.1 a
# feasible sigma-0 target of weight 0 against many weighted neighbours came out "relaxed".
TARGET_IMPORTANCE_FLOOR = 1.0
OTHER_IMPORTANCE = 2.0


@dataclass
class Stacked:
    n: int  # frames per parameter in this system
    params: list[int]  # indices into problem.parameters
    frame_lo: int
    offset: np.ndarray  # per selected parameter
    scale: np.ndarray
    # objective 1/2 x^T Q x + q^T x + const (scaled units), Q as lower bands
    q_diag: np.ndarray
    q_off1: np.ndarray
    q_off2: np.ndarray
    q: np.ndarray
    const: float
    # constraint rows: first the regular blocks of hard rows (acceleration, velocity, value limits),
    # each laid out (n_params, rows per parameter), then the irregular (soft) rows grouped by parameter
    blocks: tuple[Block, ...]
    idx0: np.ndarray
    c: np.ndarray  # (R, 3)
    lo: np.ndarray
    hi: np.ndarray
    soft: np.ndarray  # bool
    rho: np.ndarray  # penalty per soft row (0 for hard)
    kind: np.ndarray
    param_row: np.ndarray  # selected-parameter position of each row
    item: np.ndarray  # index into the parameter's targets / constraints list
    time: np.ndarray
    fixed: np.ndarray  # bool per variable
    fixed_values: np.ndarray  # scaled, where fixed

    @property
    def n_hard(self) -> int:
        """Rows in the regular blocks (all hard); the rows after them are soft."""
        return sum(len(self.params) * b.per_param for b in self.blocks)


def subset(st: Stacked, keep: np.ndarray) -> tuple[Stacked, np.ndarray, np.ndarray]:
    """The system restricted to the parameter positions `keep` (sorted), with the indices of its
    variables and rows in `st`: parameters are independent, so this is the same problem for them."""
    keep = np.asarray(keep, np.int64)
    P, n = len(st.params), st.n
    new_pos = np.full(P, -1, np.int64)
    new_pos[keep] = np.arange(len(keep))
    var_idx = (keep[:, None] * n + np.arange(n)).ravel()
    H = st.n_hard
    blocks = [b.start + (keep[:, None] * b.per_param + np.arange(b.per_param)).ravel() for b in st.blocks]
    new_blocks, start = [], 0
    for b in st.blocks:
        new_blocks.append(Block(b.name, start, b.per_param))
        start += len(keep) * b.per_param
    generic = H + np.flatnonzero(new_pos[st.param_row[H:]] >= 0)
    row_idx = np.concatenate(blocks + [generic]).astype(np.int64)
    prow = st.param_row[row_idx]
    sub = Stacked(
        n=n, params=[st.params[j] for j in keep], frame_lo=st.frame_lo, offset=st.offset[keep],
        scale=st.scale[keep], q_diag=st.q_diag[var_idx], q_off1=st.q_off1[var_idx], q_off2=st.q_off2[var_idx],
        q=st.q[var_idx], const=st.const,
        blocks=tuple(new_blocks), idx0=st.idx0[row_idx] - prow * n + new_pos[prow] * n, c=st.c[row_idx], lo=st.lo[row_idx],
        hi=st.hi[row_idx], soft=st.soft[row_idx], rho=st.rho[row_idx], kind=st.kind[row_idx],
        param_row=new_pos[prow], item=st.item[row_idx], time=st.time[row_idx], fixed=st.fixed[var_idx],
        fixed_values=st.fixed_values[var_idx],
    )
    return sub, var_idx, row_idx


def parameter_scale(par: Parameter) -> tuple[float, float]:
    """Offset and scale that map the parameter's values to about -1..1."""
    _, means, _, _ = target_arrays(par)
    # value limits stay out: they bound the motion, they do not say where it happens
    extra = [v for v in (par.rest_start, par.rest_end) if v is not None]
    for b in par.value_bounds:
        extra.extend(x for x in (b.min, b.max) if x is not None)
    values = np.concatenate([means, np.asarray(extra, float)])
    if values.size == 0:
        return 0.0, 1.0
    lo, hi = float(values.min()), float(values.max())
    offset = 0.5 * (lo + hi)
    if hi == lo:
        return offset, (max(1.0, abs(lo)) if lo != 0 else 1.0)
    return offset, max(0.5 * (hi - lo), 1e-6 * max(1.0, abs(lo), abs(hi)))


def sample_position(time: float, fps: float, n: int) -> tuple[int, float]:
    """Frame k and fraction f with sample = (1-f) x_k + f x_{k+1}, k <= n-2."""
    k, f = sample_positions(np.array([time], float), fps, n)
    return int(k[0]), float(f[0])


def sample_positions(times: np.ndarray, fps: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised sample_position: frames k (int) and fractions f."""
    pos = np.asarray(times, float) * fps
    k = np.clip(np.floor(pos + 1e-9).astype(np.int64), 0, n - 2)
    f = np.clip(pos - k, 0.0, 1.0)
    f[f < 1e-9] = 0.0
    return k, f


_TARGET_CACHE: dict[int, tuple[Parameter, tuple]] = {}
_TARGET_CACHE_SIZE = 256


def target_arrays(par: Parameter) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """times, means, weights and sigmas (NaN: no sigma) of a parameter's targets (cached per object:
    an edit changes one parameter, and each solve reads the others again). Do not modify them."""
    hit = _TARGET_CACHE.get(id(par))
    if hit is not None and hit[0] is par:
        return hit[1]
    arrays = _target_arrays(par)
    if len(_TARGET_CACHE) >= _TARGET_CACHE_SIZE:
        _TARGET_CACHE.pop(next(iter(_TARGET_CACHE)))
    _TARGET_CACHE[id(par)] = (par, arrays)
    return arrays


_LIMIT_CACHE: dict[int, tuple[Parameter, tuple]] = {}


def limit_arrays(par: Parameter) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(times, min, max) of the velocity constraints and of the value bounds (NaN: no such side),
    cached per Parameter object like target_arrays. Do not modify them."""
    hit = _LIMIT_CACHE.get(id(par))
    if hit is not None and hit[0] is par:
        return hit[1]

    def columns(items) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = tuple(np.fromiter((np.nan if v is None else v for v in values), float, len(items))
                    for values in ([c.time for c in items], [c.min for c in items], [c.max for c in items]))
        for a in out:
            a.flags.writeable = False
        return out

    arrays = (columns(par.velocity_constraints), columns(par.value_bounds))
    if len(_LIMIT_CACHE) >= _TARGET_CACHE_SIZE:
        _LIMIT_CACHE.pop(next(iter(_LIMIT_CACHE)))
    _LIMIT_CACHE[id(par)] = (par, arrays)
    return arrays


def _target_arrays(par: Parameter) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    ts = par.targets
    times = np.fromiter((t.time for t in ts), float, len(ts))
    means = np.fromiter((t.mean for t in ts), float, len(ts))
    weights = np.fromiter((t.weight for t in ts), float, len(ts))
    sigmas = np.fromiter((np.nan if t.sigma is None else t.sigma for t in ts), float, len(ts))
    for a in (times, means, weights, sigmas):
        a.flags.writeable = False
    return times, means, weights, sigmas


_SCALARS = (int, float, bool, np.number, np.bool_)


class _RowBuffer:
    """Columns of constraint rows, appended in groups; a scalar stands for a whole group (kept as
    (value, count) until build, which is what makes assembly cheap: most columns are constant)."""

    KEYS = ("idx0", "c0", "c1", "c2", "lo", "hi", "soft", "rho", "kind", "param", "item", "time")
    DTYPES = {"idx0": np.int64, "kind": np.int64, "param": np.int64, "item": np.int64, "soft": bool}

    def __init__(self) -> None:
        self.cols: dict[str, list] = {k: [] for k in self.KEYS}
        self.counts: list[int] = []

    def add(self, **arrays: np.ndarray | float | int | bool) -> None:
        m = len(np.atleast_1d(arrays["idx0"]))
        self.counts.append(m)
        for key, value in arrays.items():
            self.cols[key].append(value if isinstance(value, _SCALARS) else np.asarray(value))

    def count(self) -> int:
        return int(sum(self.counts))

    @staticmethod
    def concatenate(buffers: list["_RowBuffer"]) -> dict[str, np.ndarray]:
        merged = _RowBuffer()
        for b in buffers:
            merged.counts.extend(b.counts)
            for key, parts in b.cols.items():
                merged.cols[key].extend(parts)
        return merged.build()

    def build(self) -> dict[str, np.ndarray]:
        out = {}
        counts = np.asarray(self.counts, np.int64)
        for key, parts in self.cols.items():
            dt = self.DTYPES.get(key, float)
            if not parts:
                out[key] = np.zeros(0, dt)
            elif all(isinstance(p, _SCALARS) for p in parts):
                out[key] = np.repeat(np.asarray(parts, dt), counts)
            else:
                col, pos = np.empty(int(counts.sum()), dt), 0
                for p, m in zip(parts, counts):
                    col[pos:pos + m] = p
                    pos += m
                out[key] = col
        return out


def assemble(problem: Problem, *, params: list[int] | None = None, frame_lo: int = 0, frame_hi: int | None = None,
             pins: dict[tuple[int, int], float] | None = None, elastic_penalty: float = 1e3,
             pin_rest: bool = True) -> Stacked:
    """Build the stacked system for frames frame_lo..frame_hi of the selected parameters.

    pins maps (parameter index, global frame) to a fixed value; rows whose frames are all pinned
    are switched off (nothing can change them). pin_rest holds rest poses exactly (the two end frames of
    each side are pinned); otherwise they become elastic rows, for when they conflict with the
    physical limits.
    """
    fps = problem.fps
    n_total = problem.n_frames
    frame_hi = n_total - 1 if frame_hi is None else frame_hi
    params = list(range(len(problem.parameters))) if params is None else list(params)
    n = frame_hi - frame_lo + 1
    n_sel = len(params)
    N = n * n_sel
    pins = dict(pins or {})
    if pin_rest:
        pins.update(rest_pins(problem, params, frame_lo, frame_hi))

    offset = np.zeros(n_sel)
    scale = np.ones(n_sel)
    q_diag = np.zeros(N + 2)
    q_off1 = np.zeros(N + 2)
    q_off2 = np.zeros(N + 2)
    q = np.zeros(N + 2)
    const = 0.0
    rows = _RowBuffer()
    sel = [problem.parameters[pi] for pi in params]
    # which regular blocks this system needs (d2 always: it carries the acceleration limits)
    wanted = ["d2"]
    if any(p.rise_limit is not None or p.fall_limit is not None for p in sel):
        wanted.append("d1")
    if any(p.value_min is not None or p.value_max is not None for p in sel):
        wanted.append("d0")
    block_rows = {name: _RowBuffer() for name in wanted}
    fixed = np.zeros(N, bool)
    fixed_values = np.zeros(N)

    smooth = 2.0 * problem.smoothing * fps ** 3
    terms: list = []
    for j, pi in enumerate(params):
        par = problem.parameters[pi]
        o, s = parameter_scale(par)
        offset[j], scale[j] = o, s
        base = j * n
        # smoothing tie-break: smooth * D2^T D2 over this parameter's interior frames
        add_second_difference_gram(q_diag, q_off1, q_off2, base, n, smooth)
        q_diag[base:base + n] += RIDGE
        const += _add_targets(par, j, base, frame_lo, n, n_total, fps, o, s, terms, rows, elastic_penalty)
        const += _add_silences(par, base, frame_lo, n, fps, o, s, terms, q_diag, q_off1)
        _add_block_rows(par, j, base, frame_lo, n, fps, o, s, block_rows)
        _add_limits(par, j, base, frame_lo, n, n_total, fps, o, s, rows, elastic_penalty, not pin_rest)
        for (pp, frame), value in pins.items():
            if pp == pi and frame_lo <= frame <= frame_hi:
                fixed[base + frame - frame_lo] = True
                fixed_values[base + frame - frame_lo] = (value - o) / s

    _accumulate_targets(terms, q_diag, q_off1, q)
    blocks, start = [], 0
    for name in wanted:
        per_param = n - len(BLOCK_STENCILS[name]) + 1
        blocks.append(Block(name, start, per_param))
        start += per_param * n_sel
    r = _RowBuffer.concatenate([block_rows[name] for name in wanted] + [rows])
    c = np.stack([r["c0"], r["c1"], r["c2"]], axis=1) if len(r["idx0"]) else np.zeros((0, 3))
    # rows over pinned frames only cannot change: keep their place (regular layout) but switch them off
    dead = ~_rows_with_free_variables(r["idx0"], c, fixed)
    r["lo"][dead] = -np.inf
    r["hi"][dead] = np.inf
    # an interior must exist for hard rows
    bounded = np.isfinite(r["lo"]) & np.isfinite(r["hi"])
    narrow = np.flatnonzero(bounded & ~r["soft"] & (np.where(bounded, r["hi"] - r["lo"], np.inf) < MIN_HARD_WIDTH))
    mid = 0.5 * (r["hi"][narrow] + r["lo"][narrow])
    r["lo"][narrow] = mid - 0.5 * MIN_HARD_WIDTH
    r["hi"][narrow] = mid + 0.5 * MIN_HARD_WIDTH
    return Stacked(
        n=n, params=params, frame_lo=frame_lo, offset=offset, scale=scale,
        q_diag=q_diag[:N], q_off1=q_off1[:N], q_off2=q_off2[:N], q=q[:N], const=const,
        blocks=tuple(blocks), idx0=r["idx0"], c=c, lo=r["lo"], hi=r["hi"], soft=r["soft"],
        rho=r["rho"], kind=r["kind"], param_row=r["param"], item=r["item"],
        time=r["time"], fixed=fixed, fixed_values=fixed_values,
    )


def rest_pins(problem: Problem, params: list[int], frame_lo: int, frame_hi: int) -> dict[tuple[int, int], float]:
    """Rest pose as pinned frames: value and zero velocity at the ends that lie in the window."""
    last = problem.n_frames - 1
    pins: dict[tuple[int, int], float] = {}
    for pi in params:
        par = problem.parameters[pi]
        if par.rest_start is not None and frame_lo == 0:
            pins[(pi, 0)] = pins[(pi, 1)] = par.rest_start
        if par.rest_end is not None and frame_hi == last:
            pins[(pi, last - 1)] = pins[(pi, last)] = par.rest_end
    return pins


def _rows_with_free_variables(idx0: np.ndarray, c: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    if not fixed.any() or len(idx0) == 0:
        return np.ones(len(idx0), bool)
    padded = np.concatenate([fixed, [True, True]])
    free = np.zeros(len(idx0), bool)
    for a in range(3):
        free |= (c[:, a] != 0) & ~padded[idx0 + a]
    return free


def add_second_difference_gram(diag: np.ndarray, off1: np.ndarray, off2: np.ndarray, base: int, n: int,
                                coef: float) -> None:
    """Add coef * D2^T D2 for one parameter block (rows k-1, k, k+1 for k = 1..n-2)."""
    m = n - 2
    if m <= 0:
        return
    for a, ca in enumerate((1.0, -2.0, 1.0)):
        diag[base + a:base + a + m] += coef * ca * ca
    off1[base:base + m] += coef * 1.0 * -2.0
    off1[base + 1:base + 1 + m] += coef * -2.0 * 1.0
    off2[base:base + m] += coef * 1.0


def _accumulate_targets(terms: list, q_diag: np.ndarray, q_off1: np.ndarray, q: np.ndarray) -> None:
    """Add 2 w (a0 x_k + a1 x_k+1 - m)^2 / 2 of every target to Q and q, in one pass for all."""
    if not terms:
        return
    lk, w2, a0, a1, m = (np.concatenate(parts) for parts in zip(*terms))
    size = len(q_diag)
    k2 = np.concatenate([lk, lk + 1])
    q_diag += np.bincount(k2, np.concatenate([w2 * a0 * a0, w2 * a1 * a1]), size)
    q_off1 += np.bincount(lk, w2 * a0 * a1, size)
    q += np.bincount(k2, np.concatenate([-w2 * m * a0, -w2 * m * a1]), size)


def _add_targets(par: Parameter, j: int, base: int, frame_lo: int, n: int, n_total: int, fps: float,
                 o: float, s: float, terms: list, rows: _RowBuffer, elastic_penalty: float) -> float:
    """Range rows of the targets that fall in the window, and their objective terms appended to
    `terms` as (frame, 2 w, a0, a1, scaled mean) for one accumulation over all parameters.
    Returns the constant."""
    if not par.targets:
        return 0.0
    times, means, weights, sigmas = target_arrays(par)
    k, f = sample_positions(times, fps, n_total)
    frame_hi = frame_lo + n - 1
    inside = (k >= frame_lo) & ((k + 1 <= frame_hi) | ((f == 0.0) & (k <= frame_hi)))
    items = np.flatnonzero(inside)
    k, f, times, means, weights, sigmas = k[items], f[items], times[items], means[items], weights[items], sigmas[items]
    lk = base + k - frame_lo
    a0, a1 = 1.0 - f, f
    m = (means - o) / s
    w2 = 2.0 * weights
    terms.append((lk, w2, a0, a1, m))
    ranged = ~np.isnan(sigmas)
    if par.range_sigmas is not None and ranged.any():
        r = np.flatnonzero(ranged)
        half = par.range_sigmas * sigmas[r] / s
        rows.add(idx0=lk[r], c0=a0[r], c1=a1[r], c2=0.0, lo=m[r] - half, hi=m[r] + half, soft=True,
                 rho=elastic_penalty * (TARGET_IMPORTANCE_FLOOR + weights[r]), kind=RANGE, param=j,
                 item=items[r], time=times[r])
    return float(weights @ (m * m))


def _add_silences(par: Parameter, base: int, frame_lo: int, n: int, fps: float, o: float, s: float, terms: list,
                  q_diag: np.ndarray, q_off1: np.ndarray) -> float:
    """The silences' objective (see problem.Silence) on the frames of this window: the pull as one
    weight / fps term per frame (appended to `terms` like a target on a frame), the damping as
    damping * fps * (x_k+1 - x_k)^2 per pair of frames inside. Returns the constant."""
    const = 0.0
    frame_hi = frame_lo + n - 1
    for q in par.silences:
        first = max(int(np.ceil(q.start * fps - 1e-9)), frame_lo)
        last = min(int(np.floor(q.end * fps + 1e-9)), frame_hi)
        if last < first:
            continue
        frames = np.arange(first, last + 1)
        lk = base + frames - frame_lo
        m = (q.value - o) / s
        if q.weight > 0:
            w = q.weight / fps
            terms.append((lk, np.full(len(lk), 2.0 * w), np.ones(len(lk)), np.zeros(len(lk)), np.full(len(lk), m)))
            const += w * m * m * len(lk)
        if q.damping > 0 and len(lk) > 1:
            c = 2.0 * q.damping * fps
            q_diag[lk[:-1]] += c
            q_diag[lk[1:]] += c
            q_off1[lk[:-1]] -= c
    return const


def _add_block_rows(par: Parameter, j: int, base: int, frame_lo: int, n: int, fps: float, o: float, s: float,
                    block_rows: dict[str, _RowBuffer]) -> None:
    """The hard limits, one row per frame and block: present (unbounded) even where this parameter
    has no such limit, so that every parameter has the same regular layout."""
    a = np.inf if par.accel_limit is None else par.accel_limit / fps ** 2 / s
    ks = np.arange(1, n - 1)
    block_rows["d2"].add(idx0=base + ks - 1, c0=1.0, c1=-2.0, c2=1.0, lo=-a, hi=a, soft=False, rho=0.0,
                         kind=ACCEL, param=j, item=0, time=(ks + frame_lo) / fps)
    if "d1" in block_rows:
        hi = np.inf if par.rise_limit is None else par.rise_limit / fps / s
        lo = -np.inf if par.fall_limit is None else -par.fall_limit / fps / s
        ks = np.arange(0, n - 1)
        block_rows["d1"].add(idx0=base + ks, c0=-1.0, c1=1.0, c2=0.0, lo=lo, hi=hi, soft=False, rho=0.0,
                             kind=VELOCITY, param=j, item=0, time=(ks + frame_lo) / fps)
    if "d0" in block_rows:
        lo = -np.inf if par.value_min is None else (par.value_min - o) / s
        hi = np.inf if par.value_max is None else (par.value_max - o) / s
        ks = np.arange(0, n)
        block_rows["d0"].add(idx0=base + ks, c0=1.0, c1=0.0, c2=0.0, lo=lo, hi=hi, soft=False, rho=0.0,
                             kind=VALUE_LIMIT, param=j, item=0, time=(ks + frame_lo) / fps)


def _add_limits(par: Parameter, j: int, base: int, frame_lo: int, n: int, n_total: int, fps: float,
                o: float, s: float, rows: _RowBuffer, elastic_penalty: float, soft_rest: bool) -> None:
    frame_hi = frame_lo + n - 1
    soft_rho = elastic_penalty * OTHER_IMPORTANCE
    if soft_rest and par.rest_start is not None and frame_lo == 0:
        r = (par.rest_start - o) / s
        rows.add(idx0=base, c0=1.0, c1=0.0, c2=0.0, lo=r, hi=r, soft=True, rho=soft_rho,
                 kind=REST_START, param=j, item=0, time=0.0)
        rows.add(idx0=base, c0=-1.0, c1=1.0, c2=0.0, lo=0.0, hi=0.0, soft=True, rho=soft_rho,
                 kind=REST_START, param=j, item=1, time=0.0)
    if soft_rest and par.rest_end is not None and frame_hi == n_total - 1:
        r = (par.rest_end - o) / s
        rows.add(idx0=base + n - 3, c0=0.0, c1=0.0, c2=1.0, lo=r, hi=r, soft=True, rho=soft_rho,
                 kind=REST_END, param=j, item=0, time=(n_total - 1) / fps)
        rows.add(idx0=base + n - 2, c0=-1.0, c1=1.0, c2=0.0, lo=0.0, hi=0.0, soft=True, rho=soft_rho,
                 kind=REST_END, param=j, item=1, time=(n_total - 1) / fps)
    (v_times, v_min, v_max), (b_times, b_min, b_max) = limit_arrays(par)
    if len(v_times):
        k, _ = sample_positions(v_times, fps, n_total)
        items = np.flatnonzero((frame_lo <= k) & (k + 1 <= frame_hi))
        if len(items):
            rows.add(idx0=base + k[items] - frame_lo, c0=-1.0, c1=1.0, c2=0.0,
                     lo=np.where(np.isnan(v_min[items]), -np.inf, v_min[items] / fps / s),
                     hi=np.where(np.isnan(v_max[items]), np.inf, v_max[items] / fps / s), soft=True,
                     rho=soft_rho, kind=VELOCITY_AT, param=j, item=items, time=v_times[items])
    if len(b_times):
        k, f = sample_positions(b_times, fps, n_total)
        items = np.flatnonzero((frame_lo <= k) & (k + 1 <= frame_hi))
        if len(items):
            rows.add(idx0=base + k[items] - frame_lo, c0=1.0 - f[items], c1=f[items], c2=0.0,
                     lo=np.where(np.isnan(b_min[items]), -np.inf, (b_min[items] - o) / s),
                     hi=np.where(np.isnan(b_max[items]), np.inf, (b_max[items] - o) / s), soft=True,
                     rho=soft_rho, kind=VALUE_BOUND, param=j, item=items, time=b_times[items])
