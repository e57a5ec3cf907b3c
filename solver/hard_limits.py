"""Hard limits are hard: a curve that breaks one (an interior point stopped early) is replaced by its
projection onto them.

The hard limits of a parameter (value_min/value_max, rise/fall, acceleration, the pinned frames) form a
convex set, and the nearest curve in it is the solution of a problem of the same form the solver
already handles: a target of weight 1 on every frame at the broken curve's value, the same hard
limits and pins, no soft rows. Its Hessian is about the identity, so the interior point converges on
it in a few iterations where the original problem (a weak tie-break, dense or exact targets, mixed
scales) did not.
"""

from __future__ import annotations

import numpy as np

from .assemble import Stacked, assemble
from .driver import run, unscale
from .evaluate import HARD_TOLERANCE, hard_violation
from .ipm import IpmOutcome
from .problem import Parameter, Problem, Target

PROJECTION_ITERATIONS = 100


def projection_problem(problem: Problem, params: list[int], curves: np.ndarray, frame_lo: int) -> Problem:
    """The problem whose solution is the nearest curve to `curves` (frames frame_lo.., one column per
    parameter in `params`) that keeps every hard limit; parameters renumbered 0..len(params)-1."""
    fps = problem.fps
    times = (frame_lo + np.arange(curves.shape[0])) / fps
    pars = []
    for col, pi in enumerate(params):
        par = problem.parameters[pi]
        targets = tuple(Target(time=float(t), mean=float(v)) for t, v in zip(times, curves[:, col]))
        pars.append(Parameter(name=par.name, targets=targets, accel_limit=par.accel_limit, range_sigmas=None,
                              rise_limit=par.rise_limit, fall_limit=par.fall_limit, rest_start=par.rest_start,
                              rest_end=par.rest_end, value_min=par.value_min, value_max=par.value_max))
    return Problem(fps=fps, n_frames=problem.n_frames, parameters=tuple(pars), smoothing=problem.smoothing)


def keep_hard_limits(problem: Problem, st: Stacked, outcome: IpmOutcome, *, pins: dict | None = None,
                     pin_rest: bool = True, cancel=None, tol: float = 1e-9,
                     anchor: np.ndarray | None = None) -> IpmOutcome:
    """`outcome` unchanged when its curve keeps the hard limits (or it was cancelled); otherwise its
    curve projected onto them, with the original status and a message saying how far it was from
    converging and how far the projection moved it. `anchor` (frames x parameters): a curve known to
    keep the hard limits and the pins (the previous result in a window); built here when None."""
    if outcome.status == "cancelled" or outcome.state is None:
        return outcome
    curves = unscale(st, outcome.state.x)
    finite = bool(np.isfinite(curves).all())
    broken = hard_violation(problem, list(st.params), curves) if finite else np.inf
    if broken <= HARD_TOLERANCE:
        return outcome
    params = list(st.params)
    if not finite:  # (the result would report these frames as 0)
        curves = np.where(np.isfinite(curves), curves, 0.0)
    frame_hi = st.frame_lo + st.n - 1
    proj = projection_problem(problem, params, curves, st.frame_lo)
    col = {pi: c for c, pi in enumerate(params)}
    proj_pins = {(col[pi], f): v for (pi, f), v in (pins or {}).items() if pi in col}
    pst = assemble(proj, frame_lo=st.frame_lo, frame_hi=frame_hi, pins=proj_pins, pin_rest=pin_rest)
    with np.errstate(all="ignore"):  # the projection may diverge too: a non-finite answer is not used
        found = run(pst, None, cancel, tol, PROJECTION_ITERATIONS)
    if found.status == "cancelled":
        return outcome
    projected = unscale(pst, found.state.x)
    if not np.isfinite(projected).all():
        projected = curves
    still = hard_violation(problem, params, projected)
    if still > HARD_TOLERANCE:
        # the projection stopped early too (limits far below the values' scale): move toward a curve
        # known to keep the limits until no limit is broken (the set is convex)
        anchors = anchor if anchor is not None else anchor_curves(problem, params, curves, pins, pin_rest,
                                                                 st.frame_lo, frame_hi)
        if anchors is not None:
            projected = pull_inside(problem, params, projected, anchors)
            still = hard_violation(problem, params, projected)
    if not still < broken:
        return outcome
    moved = float(np.max(np.abs(projected - curves) / st.scale))
    state = outcome.state.copy()
    state.x = ((projected - st.offset) / st.scale).T.reshape(-1)
    status = outcome.status if outcome.status != "optimal" or moved <= HARD_TOLERANCE else "inaccurate"
    message = (f"{outcome.message}; stopped at KKT residual {outcome.residual:.1e} with a hard limit missed by "
               f"{broken:.1e} of the scale: projected onto the hard limits (moved {moved:.1e} of the scale, "
               f"{found.iterations} more iterations)")
    # (the projection's iterations are not counted against max_iter: it is the price of a result at all)
    return IpmOutcome(state=state, status=status, iterations=outcome.iterations,
                      residual=outcome.residual, message=message)


def anchor_curves(problem: Problem, params: list[int], curves: np.ndarray, pins: dict | None, pin_rest: bool,
                  frame_lo: int, frame_hi: int) -> np.ndarray | None:
    """A curve per parameter that keeps every hard limit and pin, or None when pins other than the rest
    poses make one hard to write down: a constant inside the value limits, or with both rest poses
    held, a ramp between them whose velocity profile is a trapezoid within the limits."""
    if any(pi in params for pi, _ in (pins or {})):
        return None
    n, fps = frame_hi - frame_lo + 1, problem.fps
    out = np.empty((n, len(params)))
    for col, pi in enumerate(params):
        par = problem.parameters[pi]
        starts = pin_rest and frame_lo == 0 and par.rest_start is not None
        ends = pin_rest and frame_hi == problem.n_frames - 1 and par.rest_end is not None
        if starts and ends:
            out[:, col] = _ramp(par, n, fps)
        else:
            rest = par.rest_start if starts else (par.rest_end if ends else float(np.mean(curves[:, col])))
            lo = -np.inf if par.value_min is None else par.value_min
            hi = np.inf if par.value_max is None else par.value_max
            out[:, col] = np.clip(rest, lo, hi)
    return out


def _ramp(par: Parameter, n: int, fps: float) -> np.ndarray:
    """From rest_start (frames 0, 1) to rest_end (the last two): frame-to-frame steps that grow by at
    most the acceleration limit and stay below the velocity limit, scaled down to cover the distance."""
    gap = par.rest_end - par.rest_start
    k = np.arange(n - 1, dtype=float)  # step k goes from frame k to k + 1; steps 0 and n - 2 are zero
    shape = np.minimum(k, n - 2 - k)
    if par.accel_limit is not None:
        shape = shape * (par.accel_limit / fps ** 2)
    vel = par.rise_limit if gap > 0 else par.fall_limit
    if vel is not None:
        shape = np.minimum(shape, vel / fps)
    total = shape.sum()
    steps = shape * (gap / total) if total > 0 else np.zeros(n - 1)
    steps[0] = steps[-1] = 0.0
    return par.rest_start + np.concatenate([[0.0], np.cumsum(steps)])


def pull_inside(problem: Problem, params: list[int], curves: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Per parameter, the point nearest `curves` on the segment to `anchors` that keeps every hard limit."""
    fps = problem.fps
    out = curves.copy()
    for col, pi in enumerate(params):
        par = problem.parameters[pi]
        x, a = curves[:, col], anchors[:, col]
        rows = []  # (row values at x, at the anchor, upper bound) for rows written as value <= bound
        d2 = lambda y: (y[:-2] - 2 * y[1:-1] + y[2:]) * fps * fps  # noqa: E731
        d1 = lambda y: np.diff(y) * fps  # noqa: E731
        if par.accel_limit is not None:
            rows += [(d2(x), d2(a), par.accel_limit), (-d2(x), -d2(a), par.accel_limit)]
        if par.rise_limit is not None:
            rows.append((d1(x), d1(a), par.rise_limit))
        if par.fall_limit is not None:
            rows.append((-d1(x), -d1(a), par.fall_limit))
        if par.value_max is not None:
            rows.append((x, a, par.value_max))
        if par.value_min is not None:
            rows.append((-x, -a, -par.value_min))
        t = 1.0
        for gx, ga, bound in rows:
            over = gx > bound
            if over.any():
                with np.errstate(divide="ignore", invalid="ignore"):
                    ts = (bound - ga[over]) / (gx[over] - ga[over])
                t = min(t, float(np.clip(np.nanmin(ts), 0.0, 1.0)))
        t *= 1.0 - 1e-9
        out[:, col] = a + t * (x - a)
    return out
