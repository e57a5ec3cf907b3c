"""Random valid problems for the solver fuzz (tests/test_solver_fuzz.py, tests/benchmarks/solver_fuzz.py).

Two families:
- `realistic_problem(seed)`: 10-12 parameters, 30-1500 frames, viseme-like targets (a viseme every
  ~100 ms), rise/fall/acceleration limits and sometimes value limits: the shape the pipeline builds.
- `adversarial_problem(seed)`: valid but hostile: dense targets (up to one per frame), tiny and huge
  limits, exact targets, parameters on mixed scales (1e-3 .. 1e3), value limits hugging the targets.

Both keep every hard limit satisfiable (a constant curve at a rest value inside the value limits
obeys them all), so a result must never break one.
"""

from __future__ import annotations

import numpy as np

from problem_factory import ALL_LIMITS, random_problem
from solver.assemble import parameter_scale
from solver.evaluate import HARD_TOLERANCE
from solver import Parameter, Problem, Target, ValueBound, VelocityConstraint


def realistic_problem(seed: int) -> Problem:
    rng = np.random.default_rng(seed)
    n_frames = int(rng.integers(30, 1501))
    n_params = int(rng.integers(10, 13))
    limit = str(rng.choice(ALL_LIMITS))
    return random_problem(seed, n_frames=n_frames, n_params=n_params, limit=limit, extras=True,
                          rest=bool(rng.uniform() < 0.8), fps=float(rng.choice([24.0, 30.0, 60.0])))


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _adversarial_parameter(rng: np.random.Generator, j: int, n_frames: int, fps: float) -> Parameter:
    duration = (n_frames - 1) / fps
    scale = _log_uniform(rng, 1e-3, 1e3)
    offset = scale * float(rng.uniform(-2.0, 2.0))
    density = float(rng.choice([0.1, 0.5, 1.0, 3.0]))  # targets per frame
    n_targets = max(1, int(density * n_frames))
    times = np.sort(rng.uniform(0.0, duration, n_targets))
    means = offset + scale * rng.uniform(-1.0, 1.0, n_targets)
    weights = np.where(rng.uniform(size=n_targets) < 0.3, 1.0, rng.uniform(0.0, 1.0, n_targets))
    sigma_kind = rng.integers(0, 4)
    if sigma_kind == 0:
        sigmas = [None] * n_targets
    elif sigma_kind == 1:
        sigmas = list(np.where(rng.uniform(size=n_targets) < 0.3, 0.0, scale * rng.uniform(0.0, 0.05, n_targets)))
    else:
        sigmas = list(scale * np.exp(rng.uniform(np.log(1e-3), np.log(1.0), n_targets)))
    targets = tuple(Target(time=float(t), mean=float(m), weight=float(w), sigma=None if s is None else float(s))
                    for t, m, w, s in zip(times, means, weights, sigmas))
    # acceleration and velocity limits from tiny (nearly frozen) to huge (never active)
    typical_acc = scale * 100.0
    accel = typical_acc * _log_uniform(rng, 1e-5, 1e4) if rng.uniform() < 0.9 else None
    rise = scale * _log_uniform(rng, 1e-4, 1e4) if rng.uniform() < 0.7 else None
    fall = scale * _log_uniform(rng, 1e-4, 1e4) if rng.uniform() < 0.7 else None
    kw: dict = {}
    if rng.uniform() < 0.6:  # value limits hugging (or cutting into) the targets
        lo = offset - scale * float(rng.uniform(0.0, 1.2))
        hi = offset + scale * float(rng.uniform(0.0, 1.2))
        if hi - lo < 1e-3 * scale:
            hi = lo + 1e-3 * scale
        kw = {"value_min": lo, "value_max": hi}
    rest_lo, rest_hi = kw.get("value_min", offset - scale), kw.get("value_max", offset + scale)
    rest_start = float(rng.uniform(rest_lo, rest_hi)) if rng.uniform() < 0.7 else None
    rest_end = float(rng.uniform(rest_lo, rest_hi)) if rng.uniform() < 0.7 else None
    vcons = tuple(VelocityConstraint(time=float(rng.uniform(0, duration)), min=-scale * float(rng.uniform(0, 5)),
                                     max=scale * float(rng.uniform(0, 5)))
                  for _ in range(int(rng.integers(0, 4))))
    bounds = tuple(ValueBound(time=float(rng.uniform(0, duration)), min=offset - scale * float(rng.uniform(0, 1)))
                   for _ in range(int(rng.integers(0, 4))))
    return Parameter(name=f"q{j}", targets=targets, accel_limit=accel, rise_limit=rise, fall_limit=fall,
                     rest_start=rest_start, rest_end=rest_end, velocity_constraints=vcons, value_bounds=bounds,
                     range_sigmas=float(rng.choice([0.0, 1.0, 3.0])) if rng.uniform() < 0.8 else None, **kw)


def adversarial_problem(seed: int) -> Problem:
    rng = np.random.default_rng(10_000_000 + seed)
    n_frames = int(rng.integers(10, 1201))
    fps = float(rng.choice([24.0, 60.0, 120.0]))
    n_params = int(rng.integers(1, 13))
    return Problem(fps=fps, n_frames=n_frames,
                   parameters=tuple(_adversarial_parameter(rng, j, n_frames, fps) for j in range(n_params)))


def hard_limit_breaks(problem: Problem, trajectory: np.ndarray) -> dict[str, float]:
    """Worst break of each hard limit beyond the solver's tolerance (1e-6 of the parameter's scale per
    frame): acceleration and velocity as a multiple of the limit (0: kept), value limits in units of the
    parameter's scale."""
    fps = problem.fps
    worst = {"accel": 0.0, "velocity": 0.0, "value": 0.0}
    for j, par in enumerate(problem.parameters):
        x = trajectory[:, j]
        _, scale = parameter_scale(par)
        tol = HARD_TOLERANCE * scale
        acc = np.abs(x[:-2] - 2 * x[1:-1] + x[2:]) * fps * fps
        v = np.diff(x) * fps
        if par.accel_limit is not None:
            worst["accel"] = max(worst["accel"], _excess(acc, par.accel_limit, tol * fps * fps))
        if par.rise_limit is not None:
            worst["velocity"] = max(worst["velocity"], _excess(v, par.rise_limit, tol * fps))
        if par.fall_limit is not None:
            worst["velocity"] = max(worst["velocity"], _excess(-v, par.fall_limit, tol * fps))
        if par.value_min is not None:
            worst["value"] = max(worst["value"], max(0.0, float((par.value_min - x).max()) - tol) / scale)
        if par.value_max is not None:
            worst["value"] = max(worst["value"], max(0.0, float((x - par.value_max).max()) - tol) / scale)
    return worst


def _excess(values: np.ndarray, limit: float, tol: float) -> float:
    """How many times the limit is exceeded beyond the tolerance (0 when kept)."""
    over = float(values.max(initial=0.0)) - limit - tol
    return max(0.0, over) / max(limit, tol)
