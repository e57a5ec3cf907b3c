"""Realistic random spacetime problems for solver tests and benchmarks.

`random_problem(seed, n_frames=..., n_params=..., limit=...)` draws an utterance from a random
viseme library: a viseme every ~100 ms (jittered by up to +-30 ms), each with a per-parameter mean in
[0, 1], sigma in 0.02..0.3 (log-uniform) and weight in [0, 1] (some exactly 0, some near 0, many 1).
The acceleration limit is set relative to the acceleration a cubic spline through the targets needs:

    "loose"   10x what the interpolating spline needs: never active
    "active"  0.2..0.5x: many frames at the limit
    "tight"   0.02..0.06x: heavily damped targets
    "mixed"   per parameter, log-uniform in 0.2..10x: from active to loose (benchmarks)

Unless `infeasible=True`, every problem is feasible by construction: a smooth curve y that obeys
every hard limit is built first (a Gaussian-smoothed step curve through the means, blended into the
rest poses and shrunk until it satisfies the acceleration limit), and each sigma band is widened
where needed so that it contains y (the drawn sigma is kept where it already does). With
`extras=True`, rise/fall velocity limits, a few one-sided velocity constraints and value bounds are
added, all chosen so that y satisfies them, and hard value limits (value_min/value_max) just outside
the range of the means (at most 0.05 outside 0..1) on some parameters.

`infeasible=True` makes the relaxed case on purpose: a tight acceleration limit with tight sigmas
(0.02..0.04) on every target and no widening. (The caller should still check with the phase-1 LP
in tests/reference_qp.py that the minimal violation is positive.)
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from solver import DEFAULT_RANGE_SIGMAS, Parameter, Problem, Target, ValueBound, VelocityConstraint

LIMIT_CLASSES = ("loose", "active", "tight")
ALL_LIMITS = LIMIT_CLASSES + ("mixed",)
VISEME_SPACING = 0.100  # s
VISEME_JITTER = 0.030  # s
N_LIBRARY = 14  # visemes in the random library
EDGE = 0.15  # s kept free of visemes at both ends (the rest pose lives there)


def _library(rng: np.random.Generator, n_params: int, *, sigma_range: tuple[float, float]) -> dict[str, np.ndarray]:
    means = rng.uniform(0.0, 1.0, (N_LIBRARY, n_params))
    lo, hi = sigma_range
    sigmas = np.exp(rng.uniform(np.log(lo), np.log(hi), (N_LIBRARY, n_params)))
    u = rng.uniform(size=(N_LIBRARY, n_params))
    weights = rng.uniform(0.0, 1.0, (N_LIBRARY, n_params))
    weights = np.where(u < 0.08, 0.0, weights)  # no pull at all (only the range)
    weights = np.where((u >= 0.08) & (u < 0.25), rng.uniform(1e-3, 0.03, (N_LIBRARY, n_params)), weights)
    weights = np.where(u >= 0.6, 1.0, weights)
    return {"mean": means, "sigma": sigmas, "weight": weights}


def _viseme_times(rng: np.random.Generator, duration: float) -> np.ndarray:
    start, stop = EDGE, duration - EDGE
    if stop <= start:
        return np.array([0.5 * duration])
    grid = np.arange(start, stop + 1e-12, VISEME_SPACING)
    times = grid + rng.uniform(-VISEME_JITTER, VISEME_JITTER, grid.size)
    return np.clip(times, start, stop)


def _second_difference(y: np.ndarray) -> np.ndarray:
    return y[:-2] - 2.0 * y[1:-1] + y[2:]


def _smoothstep(u: np.ndarray) -> np.ndarray:
    """C2 ramp 0 -> 1 on [0, 1] (zero velocity and acceleration at both ends)."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def spline_acceleration(times: np.ndarray, values: np.ndarray, duration: float,
                        rest_start: float | None, rest_end: float | None) -> float:
    """Largest |S''| (units/s^2) of a cubic spline through the targets (clamped at the rest poses)."""
    t = np.asarray(times, float)
    v = np.asarray(values, float)
    if rest_start is not None:
        t, v = np.concatenate([[0.0], t]), np.concatenate([[rest_start], v])
    if rest_end is not None:
        t, v = np.concatenate([t, [duration]]), np.concatenate([v, [rest_end]])
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    keep = np.concatenate([[True], np.diff(t) > 1e-6])
    t, v = t[keep], v[keep]
    if t.size < 3:
        return 1.0
    bc = ((1, 0.0), (1, 0.0)) if (rest_start is not None and rest_end is not None) else "natural"
    cs = CubicSpline(t, v, bc_type=bc)
    grid = np.linspace(t[0], t[-1], max(200, 20 * t.size))
    return float(max(np.max(np.abs(cs(grid, 2))), 1e-3))


def random_problem(seed: int, *, n_frames: int, n_params: int, fps: float = 60.0, limit: str = "loose",
                   with_sigma: bool = True, rest: bool = True, extras: bool = False,
                   infeasible: bool = False, smoothing: float | None = None) -> Problem:
    """A random, realistic problem; feasible by construction unless `infeasible`."""
    if limit not in ALL_LIMITS:
        raise ValueError(f"limit: expected one of {ALL_LIMITS}, got {limit!r}")
    if infeasible and not with_sigma:
        raise ValueError("infeasible: needs with_sigma=True (the conflict is sigma against acceleration)")
    rng = np.random.default_rng(seed)
    duration = (n_frames - 1) / fps
    sigma_range = (0.02, 0.04) if infeasible else (0.02, 0.3)
    lib = _library(rng, n_params, sigma_range=sigma_range)
    times = _viseme_times(rng, duration)
    ids = rng.integers(0, N_LIBRARY, times.size)
    frames_t = np.arange(n_frames) / fps
    r = DEFAULT_RANGE_SIGMAS

    params = []
    for j in range(n_params):
        means = lib["mean"][ids, j]
        sigmas = lib["sigma"][ids, j].copy()
        weights = lib["weight"][ids, j]
        rest_start = float(rng.uniform(0.2, 0.8)) if rest else None
        rest_end = float(rng.uniform(0.2, 0.8)) if rest else None

        a_spline = spline_acceleration(times, means, duration, rest_start, rest_end)
        if infeasible:
            accel = a_spline * rng.uniform(0.01, 0.03)
        elif limit == "loose":
            accel = 10.0 * a_spline
        elif limit == "active":
            accel = a_spline * rng.uniform(0.2, 0.5)
        elif limit == "mixed":
            accel = a_spline * 10.0 ** rng.uniform(np.log10(0.2), 1.0)
        else:
            accel = a_spline * rng.uniform(0.02, 0.06)

        # ---- a smooth curve y that obeys the hard limits (used to keep the problem feasible)
        if rest:
            ramp_acc = abs(rest_end - rest_start) * 5.78 / max(duration, 1e-6) ** 2  # max |smoothstep''|
            if ramp_acc > 0.5 * accel:
                rest_end = rest_start
            base = rest_start + (rest_end - rest_start) * _smoothstep(frames_t / max(duration, 1e-9))
        else:
            base = np.full(n_frames, float(np.mean(means)))
        # a step curve whose steps lie half-way between visemes, smoothed (~40 ms)
        mid = np.concatenate([[-np.inf], 0.5 * (times[1:] + times[:-1])])
        steps = means[np.clip(np.searchsorted(mid, frames_t, side="right") - 1, 0, times.size - 1)]
        s = gaussian_filter1d(steps, sigma=0.04 * fps, mode="nearest")
        if rest:
            win = _smoothstep(frames_t / EDGE) * _smoothstep((duration - frames_t) / EDGE)
            win[:2] = 0.0
            win[-2:] = 0.0
        else:
            win = np.ones(n_frames)
        dev = win * (s - base)
        d2b = _second_difference(base) * fps ** 2
        d2d = _second_difference(dev) * fps ** 2
        room = 0.9 * accel - np.max(np.abs(d2b)) if n_frames > 2 else accel
        alpha = min(1.0, room / max(np.max(np.abs(d2d)), 1e-12)) if room > 0 else 0.0
        y = base + alpha * dev
        vel = np.diff(y) * fps

        # ---- widen the bands so that they contain y (feasible by construction)
        k = np.minimum(np.floor(times * fps).astype(int), n_frames - 2)
        f = times * fps - k
        y_t = (1 - f) * y[k] + f * y[k + 1]
        if with_sigma and not infeasible:
            need = np.abs(means - y_t) / r * 1.02 + 1e-6
            sigmas = np.maximum(sigmas, need)

        targets = tuple(
            Target(time=float(times[i]), mean=float(means[i]), weight=float(weights[i]),
                   sigma=float(sigmas[i]) if with_sigma else None, label=f"V{ids[i]}")
            for i in range(times.size)
        )

        rise = fall = None
        vlimits: dict[str, float] = {}
        vcons: tuple[VelocityConstraint, ...] = ()
        bounds: tuple[ValueBound, ...] = ()
        if extras:
            vmax = max(float(np.max(vel)), 0.0)
            vmin = min(float(np.min(vel)), 0.0)
            rise = vmax * rng.uniform(1.05, 1.6) + 1e-3
            fall = -vmin * rng.uniform(1.05, 1.6) + 1e-3
            typical = max(float(np.median(np.abs(vel))), 0.05)
            n_vel = int(rng.integers(2, 5))
            vc = []
            for tt in rng.uniform(EDGE, max(duration - EDGE, EDGE), n_vel):
                kk = min(int(np.floor(tt * fps)), n_frames - 2)
                here = float(vel[kk])
                margin = typical * rng.uniform(0.0, 0.5)
                if rng.uniform() < 0.5:
                    vc.append(VelocityConstraint(time=float(tt), min=here - margin))
                else:
                    vc.append(VelocityConstraint(time=float(tt), max=here + margin))
            vcons = tuple(vc)
            n_b = int(rng.integers(2, 5))
            vb = []
            for tt in rng.uniform(0.0, duration, n_b):
                kk = min(int(np.floor(tt * fps)), n_frames - 2)
                ff = tt * fps - kk
                here = float((1 - ff) * y[kk] + ff * y[kk + 1])
                m1, m2 = rng.uniform(0.0, 0.15, 2)
                kind = rng.integers(0, 3)
                vb.append(ValueBound(time=float(tt), min=here - m1 if kind != 1 else None,
                                     max=here + m2 if kind != 0 else None))
            bounds = tuple(vb)
            if rng.uniform() < 0.6:
                lo_y, hi_y = float(np.min(y)), float(np.max(y))
                vlimits = {"value_min": min(lo_y, 0.0) - float(rng.uniform(0.0, 0.05)),
                           "value_max": max(hi_y, 1.0) + float(rng.uniform(0.0, 0.05))}

        params.append(Parameter(name=f"p{j}", targets=targets, accel_limit=float(accel), rise_limit=rise,
                                fall_limit=fall, rest_start=rest_start, rest_end=rest_end,
                                velocity_constraints=vcons, value_bounds=bounds, **vlimits))
    kwargs = {} if smoothing is None else {"smoothing": smoothing}
    return Problem(fps=fps, n_frames=n_frames, parameters=tuple(params), **kwargs)


def infeasible_problem(seed: int, *, n_frames: int, n_params: int, fps: float = 60.0, rest: bool = True) -> Problem:
    """Tight sigma + tight acceleration: the soft limits cannot all be met (the relaxed case)."""
    return random_problem(seed, n_frames=n_frames, n_params=n_params, fps=fps, limit="tight",
                          with_sigma=True, rest=rest, infeasible=True)


def move_target(problem: Problem, param: int | None, index: int, dt: float) -> Problem:
    """A copy with target `index` moved by dt seconds (clipped to the clip).

    param None moves that target in every parameter (dragging one viseme of the track)."""
    if param is None:
        for j in range(len(problem.parameters)):
            problem = move_target(problem, j, index, dt)
        return problem
    pars = list(problem.parameters)
    par = pars[param]
    targets = list(par.targets)
    t = targets[index]
    new_time = float(np.clip(t.time + dt, 0.0, problem.duration))
    targets[index] = Target(time=new_time, mean=t.mean, weight=t.weight, sigma=t.sigma, label=t.label)
    pars[param] = Parameter(name=par.name, targets=tuple(targets), accel_limit=par.accel_limit,
                            range_sigmas=par.range_sigmas, rise_limit=par.rise_limit, fall_limit=par.fall_limit,
                            rest_start=par.rest_start, rest_end=par.rest_end,
                            velocity_constraints=par.velocity_constraints, value_bounds=par.value_bounds,
                            **{k: getattr(par, k) for k in ("value_min", "value_max") if hasattr(par, k)})
    return Problem(fps=problem.fps, n_frames=problem.n_frames, parameters=tuple(pars), smoothing=problem.smoothing)
