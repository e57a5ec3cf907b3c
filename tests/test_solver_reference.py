"""solver.solve against independent sparse QP solvers (tests/reference_qp.py) on random problems.

What is compared: only what is unique -- the paper objective, feasibility
of the hard limits, and the values at targets of positive weight -- against references that two
independent solvers agree on (Clarabel and PIQP at tight tolerances, each refined by an active-set
polish that is accepted only when the KKT conditions check; OSQP at tight tolerances breaks a
disagreement).
"""

from __future__ import annotations

import functools
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference_qp as ref  # noqa: E402
from problem_factory import LIMIT_CLASSES, infeasible_problem, move_target, random_problem  # noqa: E402

import solver  # noqa: E402

# problems per limit class; SOLVER_REFERENCE_SEEDS=70 for a longer sweep (seeds beyond 20 are not in CI)
N_SEEDS = int(os.environ.get("SOLVER_REFERENCE_SEEDS", "20"))
N_RELAXED = max(12, N_SEEDS * 3 // 5)
OBJ_RTOL = 1e-6
OBJ_ATOL = 1e-8  # the paper objective is ~1e-4 when every target is met; the references agree to ~1e-9
HARD_TOL = 1e-7  # scaled units (x / scale per row)
VALUE_TOL = 1e-4  # fraction of the parameter's range
RELAXED_RTOL = 1e-3


def case(limit: str, seed: int):
    """Sizes and options of problem `seed` of a limit class (small: the suite stays fast)."""
    rng = np.random.default_rng(7919 * seed + LIMIT_CLASSES.index(limit))
    n_frames = int(rng.integers(120, 601))
    n_params = int(rng.integers(1, 5))
    kwargs = dict(n_frames=n_frames, n_params=n_params, limit=limit, extras=seed % 3 == 1,
                  with_sigma=seed % 5 != 3, rest=seed % 7 != 5)
    return kwargs


@functools.lru_cache(maxsize=None)
def feasible(limit: str, seed: int):
    kwargs = case(limit, seed)
    problem = random_problem(seed, **kwargs)
    return problem, kwargs


@functools.lru_cache(maxsize=None)
def rest_mode(problem) -> str:
    """Rest poses pinned, or soft where they conflict with the physical limits (solver/__init__.py)."""
    return ref.rest_mode(problem)


@functools.lru_cache(maxsize=None)
def references(problem) -> ref.Consensus:
    mode = rest_mode(problem)
    results = ref.solve_all(problem, solvers=("clarabel", "piqp"), polished=True, rest_rows=mode)
    c = ref.consensus(problem, results)
    if not c.ok:  # a tie-break by a third, independent solver
        results = dict(results)
        results["osqp"] = ref.solve_reference(problem, "osqp", polished=True, rest_rows=mode)
        c = ref.consensus(problem, results)
    return c


def describe(problem, kwargs=None) -> str:
    return (f"problem: {kwargs} n_frames={problem.n_frames} n_params={len(problem.parameters)} "
            f"accel={[round(p.accel_limit, 3) for p in problem.parameters]}")


def max_value_error(problem, traj, values) -> float:
    """Largest |S(t_i) - reference| at targets of positive weight, as a fraction of the range."""
    rng = ref.value_range(problem)
    mine = ref.target_values(problem, traj)
    out = 0.0
    for j in range(len(problem.parameters)):
        if mine[j].size:
            out = max(out, float(np.max(np.abs(mine[j] - values[j]))) / rng[j])
    return out


# ----------------------------------------------------------------------------- conventions


def test_reference_conventions_match_solver():
    """The reference models the same problem: scale, penalty size and importances, rest rows."""
    from solver import api, assemble as asm

    assert ref.DEFAULT_ELASTIC_PENALTY == api.DEFAULT_ELASTIC_PENALTY
    for limit in LIMIT_CLASSES:
        for seed in range(4):
            problem = random_problem(seed, **case(limit, seed))
            for par in problem.parameters:
                assert ref.parameter_scale(par) == pytest.approx(asm.parameter_scale(par), rel=1e-15, abs=1e-15)
            # the same soft rows with the same penalties (scaled units): rest poses pinned (default), and
            # soft as the solver re-solves them when they conflict with the physical limits
            import inspect
            pairs = [({}, "pinned")]
            if "pin_rest" in inspect.signature(asm.assemble).parameters:
                pairs.append(({"pin_rest": False}, "value_velocity"))
            for kw, mode in pairs:
                st = asm.assemble(problem, **kw)
                qp = ref.build_qp(problem, rest_rows=mode)
                assert sorted(np.round(st.rho[st.soft], 9)) == sorted(np.round(qp.soft_rho, 9)), (limit, seed, mode)
    degenerate = solver.Parameter(name="flat", targets=(solver.Target(time=0.1, mean=2.0),))
    assert ref.parameter_scale(degenerate) == asm.parameter_scale(degenerate)
    assert ref.parameter_scale(solver.Parameter(name="none")) == asm.parameter_scale(solver.Parameter(name="none"))


@pytest.mark.parametrize("limit", LIMIT_CLASSES)
def test_factory_classes(limit):
    """loose: acceleration never active; active: many frames at the limit; tight: more still, damped."""
    fractions = []
    for seed in range(3):
        problem, _ = feasible(limit, seed)
        c = references(problem)
        traj = c.results[c.best].trajectory
        for j, par in enumerate(problem.parameters):
            acc = np.abs(np.diff(traj[:, j], 2)) * problem.fps ** 2
            fractions.append(np.mean(acc > par.accel_limit * (1 - 1e-4)))
    if limit == "loose":
        assert max(fractions) == 0.0
    elif limit == "active":
        assert np.mean(fractions) > 0.05
    else:
        assert np.mean(fractions) > 0.3


# ----------------------------------------------------------------------------- feasible problems


@pytest.mark.parametrize("seed", range(N_SEEDS))
@pytest.mark.parametrize("limit", LIMIT_CLASSES)
def test_feasible_matches_references(limit, seed):
    problem, kwargs = feasible(limit, seed)
    c = references(problem)
    assert c.ok, f"references disagree ({c.note}); {describe(problem, kwargs)}"
    # the problem is feasible (by construction) and the penalty exact: no violation in the references
    assert c.weighted_violation <= 1e-7, c.note

    result = solver.solve(problem)
    where = f"limit={limit} seed={seed} {describe(problem, kwargs)}"
    assert result.status == solver.OPTIMAL, f"{result.status}: {result.message}; {where}"
    assert np.all(np.isfinite(result.trajectory))
    m = ref.measure(problem, result.trajectory, rest_rows=rest_mode(problem))
    assert m.hard_violation_scaled <= HARD_TOL, f"hard violation {m.hard_violation_scaled:.3e}; {where}"
    obj = ref.paper_objective(problem, result.trajectory)
    assert result.objective == pytest.approx(obj, rel=1e-9, abs=1e-12), "reported objective != measured"
    assert result.smoothing_objective == pytest.approx(ref.smoothing_objective(problem, result.trajectory),
                                                       rel=1e-9, abs=1e-12), "reported smoothing term != measured"
    assert obj == pytest.approx(c.objective, rel=OBJ_RTOL, abs=OBJ_ATOL), \
        f"objective {obj:.12g} vs reference {c.objective:.12g} ({c.best}); {where}"
    err = max_value_error(problem, result.trajectory, c.target_values)
    assert err <= VALUE_TOL, f"target values off by {err:.3e} of the range (ref {c.best}); {where}"
    # every sigma band met, nothing reported as violated
    for j, tv in enumerate(result.target_violations):
        assert np.all(tv <= 1e-6 * ref.value_range(problem)[j]), where
    assert not result.violations, f"{result.violations[:3]}; {where}"


# ----------------------------------------------------------------------------- relaxed problems


@functools.lru_cache(maxsize=None)
def relaxed_case(seed: int):
    rng = np.random.default_rng(104729 + seed)
    n_frames = int(rng.integers(120, 601))
    n_params = int(rng.integers(1, 5))
    problem = infeasible_problem(seed, n_frames=n_frames, n_params=n_params, rest=seed % 4 != 3)
    minimum, _ = ref.phase1(problem, rest_rows=rest_mode(problem))
    return problem, minimum


def check_relaxed(problem, minimum, where):
    mode = rest_mode(problem)
    assert minimum > 1e-3, f"not infeasible after all: phase-1 minimum {minimum}; {where}"
    result = solver.solve(problem)
    assert result.status == solver.RELAXED, f"{result.status}: {result.message}; {where}"
    assert np.all(np.isfinite(result.trajectory))
    m = ref.measure(problem, result.trajectory, rest_rows=mode)
    assert m.hard_violation_scaled <= HARD_TOL, f"hard violation {m.hard_violation_scaled:.3e}; {where}"
    if m.weighted_violation != pytest.approx(minimum, rel=RELAXED_RTOL):
        other = "value_velocity" if mode == "pinned" else "pinned"
        try:
            alt, _ = ref.phase1(problem, rest_rows=other)
            alt_wv = ref.measure(problem, result.trajectory, rest_rows=other).weighted_violation
            note = f"with rest poses {other!r} the phase-1 minimum is {alt:.9g} and the result's {alt_wv:.9g}"
        except Exception as exc:  # noqa: BLE001 - diagnostics only
            note = f"({other!r} not evaluated: {exc})"
        pytest.fail(f"weighted violation {m.weighted_violation:.9g} vs phase-1 minimum {minimum:.9g} (rest poses "
                    f"{mode!r}); {note}; {where}")
    # the per-target violations reported are the ones measured on the returned trajectory
    measured = ref.target_violations(problem, result.trajectory)
    rng = ref.value_range(problem)
    for j in range(len(problem.parameters)):
        np.testing.assert_allclose(result.target_violations[j], measured[j], rtol=1e-6, atol=1e-9 * rng[j],
                                   err_msg=f"parameter {j}; {where}")
    # and the violated ranges are listed
    listed = {(v.parameter, v.index) for v in result.violations if v.kind == "range"}
    for j, par in enumerate(problem.parameters):
        for i in np.nonzero(measured[j] > 1e-6 * rng[j])[0]:
            assert (par.name, int(i)) in listed, f"range violation of {par.name}[{i}] not listed; {where}"
    return result, m


@pytest.mark.parametrize("seed", range(N_RELAXED))
def test_relaxed_minimises_violation(seed):
    problem, minimum = relaxed_case(seed)
    where = f"infeasible_problem({seed}, n_frames={problem.n_frames}, n_params={len(problem.parameters)})"
    check_relaxed(problem, minimum, where)


def test_conflicting_rest_poses_become_soft():
    """Two rest values too far apart for the acceleration bound in a short clip: the rest rows are
    elastic then (documented), the result is relaxed and says which rest pose was missed."""
    fps = 60.0
    targets = (solver.Target(time=0.2, mean=0.5, weight=1.0, sigma=0.05),
               solver.Target(time=0.3, mean=0.6, weight=0.5, sigma=0.05))
    par = solver.Parameter(name="jaw", targets=targets, accel_limit=4.0, rest_start=0.0, rest_end=1.0)
    problem = solver.Problem(fps=fps, n_frames=31, parameters=(par,))
    assert rest_mode(problem) == "value_velocity"
    minimum, _ = ref.phase1(problem, rest_rows="value_velocity")
    result, m = check_relaxed(problem, minimum, "conflicting rest poses (0.5 s clip, rest 0 -> 1, accel 4)")
    rest_missed = {v.kind for v in result.violations if v.kind.startswith("rest")}
    measured = {k for k, v in zip(m.soft_kind, m.soft_violation) if k.startswith("rest") and v > 1e-6}
    assert measured <= rest_missed, (measured, result.violations)


@pytest.mark.parametrize("seed", range(6))
def test_relaxed_matches_elastic_references(seed):
    """The relaxed solution is the elastic QP's optimum (unique): same values at weighted targets."""
    problem, _ = relaxed_case(seed)
    c = references(problem)
    assert c.ok, f"references disagree ({c.note})"
    result = solver.solve(problem)
    assert result.status == solver.RELAXED
    err = max_value_error(problem, result.trajectory, c.target_values)
    where = f"infeasible_problem({seed}, n_frames={problem.n_frames}, n_params={len(problem.parameters)})"
    assert err <= VALUE_TOL, f"target values off by {err:.3e} of the range (ref {c.best}); {where}"
    obj = ref.paper_objective(problem, result.trajectory)
    assert obj == pytest.approx(c.objective, rel=OBJ_RTOL, abs=OBJ_ATOL), \
        f"objective {obj:.12g} vs reference {c.objective:.12g}; {where}"


# ----------------------------------------------------------------------------- warm start, cancel


@pytest.mark.parametrize("limit", LIMIT_CLASSES)
def test_warm_start_gives_cold_answer(limit):
    """Move one viseme by one frame; solve warm from the old result and cold: both are the answer."""
    problem = random_problem(11, n_frames=600, n_params=3, limit=limit, extras=True)
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    cold = solver.solve(edited)
    warm = solver.solve(edited, warm_start=first)
    again = solver.solve(edited, warm_start=cold)  # warm from its own solution
    c = references(edited)
    assert c.ok, c.note
    where = f"random_problem(11, n_frames=600, n_params=3, limit={limit!r}, extras=True), middle viseme +1 frame"
    for name, res in (("cold", cold), ("warm", warm), ("warm from own solution", again)):
        assert res.status == solver.OPTIMAL, f"{name}: {res.status} {res.message}; {where}"
        assert res.objective == pytest.approx(c.objective, rel=OBJ_RTOL, abs=OBJ_ATOL), \
            f"{name}: objective {res.objective:.12g} vs reference {c.objective:.12g}; {where}"
        err = max_value_error(edited, res.trajectory, c.target_values)
        assert err <= VALUE_TOL, f"{name}: target values off by {err:.3e} of the range; {where}"
    err = max_value_error(edited, warm.trajectory, ref.target_values(edited, cold.trajectory))
    assert err <= VALUE_TOL, f"warm and cold differ by {err:.3e} of the range at targets; {where}"


def test_warm_start_relaxed():
    problem, _ = relaxed_case(0)
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    cold = solver.solve(edited)
    warm = solver.solve(edited, warm_start=first)
    assert cold.status == warm.status == solver.RELAXED, (cold.status, warm.status)
    assert max_value_error(edited, warm.trajectory, ref.target_values(edited, cold.trajectory)) <= VALUE_TOL


def test_cancel_immediately():
    problem = random_problem(3, n_frames=400, n_params=2, limit="active")
    result = solver.solve(problem, cancel=lambda: True)
    assert result.status == solver.CANCELLED
    assert result.trajectory.shape == (problem.n_frames, 2)
    assert np.all(np.isfinite(result.trajectory))
    assert not result.success


def test_cancel_after_some_iterations():
    problem = random_problem(4, n_frames=400, n_params=2, limit="tight")
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 3

    result = solver.solve(problem, cancel=cancel)
    assert result.status == solver.CANCELLED
    assert np.all(np.isfinite(result.trajectory))
    assert result.iterations <= 4


# ----------------------------------------------------------------------------- windowed solves


def _documented_window(problem, params, start, end, margin_targets, margin_seconds):
    """Frames lo..hi of solve_window's documented window: `margin_targets` distinct viseme times and
    at least `margin_seconds` beyond each side of the edit, plus two frames; to the clip's end where
    fewer visemes remain."""
    times = np.unique(np.round(np.concatenate([[t.time for t in problem.parameters[p].targets] for p in params]), 9))
    before, after = times[times < start], times[times > end]
    t_lo = min(start - margin_seconds, before[-margin_targets]) if before.size >= margin_targets else -math.inf
    t_hi = max(end + margin_seconds, after[margin_targets - 1]) if after.size >= margin_targets else math.inf
    lo = max(0, int(math.floor(t_lo * problem.fps)) - 2) if math.isfinite(t_lo) else 0
    hi = min(problem.n_frames - 1, int(math.ceil(t_hi * problem.fps)) + 2) if math.isfinite(t_hi) \
        else problem.n_frames - 1
    return lo, hi


def _window_margins():
    """solve_window's default margins (targets, seconds), read from its signature."""
    import inspect
    sig = inspect.signature(solver.solve_window).parameters
    return sig["margin_targets"].default, sig["margin_seconds"].default


def _window_case(limit, n_params, edit_params):
    fps = 60.0
    problem = random_problem(21, n_frames=int(30 * fps) + 1, n_params=n_params, limit=limit)
    previous = solver.solve(problem)
    assert previous.status == solver.OPTIMAL, previous.message
    index = len(problem.parameters[0].targets) // 2
    t_old = problem.parameters[0].targets[index].time
    edited = problem
    for j in edit_params:
        edited = move_target(edited, j, index, 1.0 / fps)
    t_new = edited.parameters[edit_params[0]].targets[index].time
    return problem, edited, previous, min(t_old, t_new), max(t_old, t_new)


@pytest.mark.parametrize("n_params", [1, 3])
@pytest.mark.parametrize("limit", LIMIT_CLASSES)
def test_solve_window_agrees_with_full_solve(limit, n_params):
    """Move one viseme (all parameters) by one frame in a 30 s clip; window-solve around it."""
    params = list(range(n_params))
    problem, edited, previous, start, end = _window_case(limit, n_params, params)
    full = solver.solve(edited)
    win = solver.solve_window(edited, previous, start, end)
    assert win.status == solver.OPTIMAL, win.message
    lo, hi = _documented_window(edited, params, start, end, *_window_margins())
    if getattr(win, "window", None) is not None:
        assert tuple(win.window) == (lo, hi), (win.window, (lo, hi))
    where = f"random_problem(21, n_frames=1801, n_params={n_params}, limit={limit!r}), edit {start:.4f}->{end:.4f} s"
    # outside the window: exactly the previous result
    outside = np.ones(problem.n_frames, bool)
    outside[lo:hi + 1] = False
    assert np.array_equal(win.trajectory[outside], previous.trajectory[outside]), where
    changed = np.nonzero(np.any(win.trajectory != previous.trajectory, axis=1))[0]
    assert changed.size, "the window solve changed nothing"
    # inside, away from the edges (the middle half of the window): the full solve of the edited problem
    q = (hi - lo) // 4
    a, b = lo + q, hi - q
    rng = ref.value_range(edited)
    diff = np.max(np.abs(win.trajectory[a:b + 1] - full.trajectory[a:b + 1]) / rng)
    frame = a + int(np.argmax(np.max(np.abs(win.trajectory[a:b + 1] - full.trajectory[a:b + 1]) / rng, axis=1)))
    assert diff <= 1e-3, (f"window interior (frames {a}..{b} of window {lo}..{hi}) differs from the full solve by "
                          f"{diff:.3e} of the range at frame {frame}; {where}")


def test_solve_window_one_parameter():
    """Only the named parameter is re-solved; the others are the previous result, bit for bit."""
    problem, edited, previous, start, end = _window_case("active", 3, [1])
    full = solver.solve(edited)
    win = solver.solve_window(edited, previous, start, end, parameters=["p1"])
    assert win.status == solver.OPTIMAL
    assert np.array_equal(win.trajectory[:, [0, 2]], previous.trajectory[:, [0, 2]])
    lo, hi = _documented_window(edited, [1], start, end, *_window_margins())
    outside = np.ones(problem.n_frames, bool)
    outside[lo:hi + 1] = False
    assert np.array_equal(win.trajectory[outside, 1], previous.trajectory[outside, 1])
    q = (hi - lo) // 4
    a, b = lo + q, hi - q
    rng = ref.value_range(edited)[1]
    diff = np.max(np.abs(win.trajectory[a:b + 1, 1] - full.trajectory[a:b + 1, 1])) / rng
    assert diff <= 1e-3, f"window interior (frames {a}..{b} of {lo}..{hi}) differs by {diff:.3e} of the range"
