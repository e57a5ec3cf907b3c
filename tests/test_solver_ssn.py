"""The semismooth Newton fast path (solver/ssn.py) and its hand-over to the interior point.

Warm starts (an edited problem solved from the previous result) run semismooth Newton on the
augmented Lagrangian first; parameters it does not finish within its budget go to the interior point.
These tests pin what that must never change: the answer (against the independent references and the
cold interior point), the statuses, cancellation, and the exact per-parameter line search.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference_qp as ref  # noqa: E402
from problem_factory import LIMIT_CLASSES, infeasible_problem, move_target, random_problem  # noqa: E402

import solver  # noqa: E402
from solver import driver, ssn  # noqa: E402

OBJ_RTOL = 1e-6
VALUE_TOL = 1e-4


def max_value_error(problem, traj, values) -> float:
    rng = ref.value_range(problem)
    mine = ref.target_values(problem, traj)
    return max((float(np.max(np.abs(m - v))) / r for m, v, r in zip(mine, values, rng) if m.size), default=0.0)


# ----------------------------------------------------------------------------- the line search

class _Rows:
    def __init__(self, rng, R, P):
        self.lo = rng.uniform(-1, 0, R)
        self.hi = self.lo + rng.uniform(0, 1, R)
        self.lo[rng.random(R) < 0.1] = -np.inf  # one-sided rows
        soft = rng.random(R) < 0.5
        self.soft = soft
        self.cap = np.where(soft, rng.uniform(0.5, 2, R), np.inf)
        self.param_row = np.sort(rng.integers(0, P, R))
        self.P = P


@pytest.mark.parametrize("seed", range(40))
def test_line_search_is_exact_per_parameter(seed):
    """phi_p'(t) = D0 + S_q t + sum_j delta_j (psi_j'(u_j + t delta_j) - psi_j'(u_j)) is piecewise
    linear; the step must be its root, or the cap (2x the Newton step) with phi' still negative."""
    rng = np.random.default_rng(seed)
    R, P = 60, 3
    rw = _Rows(rng, R, P)
    r = np.full(R, rng.uniform(1, 50))
    u = rng.uniform(-2, 2, R)
    delta = rng.normal(size=R) * (rng.random(R) < 0.8)
    curvature = rng.uniform(0.1, 1, P)
    D0 = -rng.uniform(0.5, 5, P)

    def psi_prime(v):
        return np.clip(r * (v - np.clip(v, rw.lo, rw.hi)), -rw.cap, rw.cap)

    g0 = psi_prime(u)

    def phi_prime(t):
        return D0 + curvature * t + np.bincount(rw.param_row, delta * (psi_prime(u + t[rw.param_row] * delta) - g0), P)

    tiny = 1e-9
    S0 = (phi_prime(np.full(P, tiny)) - D0) / tiny
    t = ssn._line_search(D0, S0, u, delta, r, rw)
    value = phi_prime(t)
    capped = np.isclose(t, np.minimum(2 * (-D0 / S0), ssn.MAX_STEP))
    for p in range(P):
        if capped[p]:
            assert value[p] <= 1e-6, (p, t[p], value[p])
        else:
            assert abs(value[p]) <= 1e-6 * max(1.0, abs(D0[p])), (p, t[p], value[p])
    # and it is a minimiser along the ray: phi' is negative just before and positive just after
    for p in np.flatnonzero(~capped):
        before, after = t.copy(), t.copy()
        before[p] -= 1e-6
        after[p] += 1e-6
        assert phi_prime(before)[p] < 1e-6 and phi_prime(after)[p] > -1e-6


# ----------------------------------------------------------------------------- warm starts

@pytest.mark.parametrize("limit", LIMIT_CLASSES)
@pytest.mark.parametrize("seed", [1, 2])
def test_warm_edit_matches_references(limit, seed):
    problem = random_problem(seed, n_frames=360, n_params=3, limit=limit, extras=seed == 1)
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    warm = solver.solve(edited, warm_start=first)
    cold = solver.solve(edited)
    assert warm.status == cold.status and warm.status in (solver.OPTIMAL, solver.RELAXED), (warm.message, cold.message)
    assert warm.objective == pytest.approx(cold.objective, rel=OBJ_RTOL, abs=1e-8)
    assert max_value_error(edited, warm.trajectory, ref.target_values(edited, cold.trajectory)) <= VALUE_TOL
    results = ref.solve_all(edited, solvers=("clarabel", "piqp"), polished=True, rest_rows=ref.rest_mode(edited))
    c = ref.consensus(edited, results)
    if c.ok:
        assert warm.objective == pytest.approx(c.objective, rel=OBJ_RTOL, abs=1e-8)
        assert max_value_error(edited, warm.trajectory, c.target_values) <= VALUE_TOL


def test_a_warm_edit_is_finished_by_semismooth_newton():
    problem = random_problem(5, n_frames=600, n_params=4, limit="mixed")
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    warm = solver.solve(edited, warm_start=first)
    cold = solver.solve(edited)
    assert warm.message.startswith("semismooth Newton"), warm.message
    assert warm.status == cold.status == solver.OPTIMAL
    assert warm.objective == pytest.approx(cold.objective, rel=OBJ_RTOL, abs=1e-8)


def test_parameters_left_unfinished_go_to_the_interior_point(monkeypatch):
    """With a budget of one Newton step the fast path cannot finish; the answer must not change."""
    problem = random_problem(6, n_frames=400, n_params=3, limit="active")
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 2.0 / problem.fps)
    cold = solver.solve(edited)
    monkeypatch.setattr(driver, "WARM_NEWTON", 1)
    warm = solver.solve(edited, warm_start=first)
    assert not warm.message.startswith("semismooth Newton")  # the interior point finished it
    assert warm.status == solver.OPTIMAL
    assert warm.objective == pytest.approx(cold.objective, rel=OBJ_RTOL, abs=1e-8)
    assert max_value_error(edited, warm.trajectory, ref.target_values(edited, cold.trajectory)) <= VALUE_TOL


def test_warm_relaxed_keeps_the_elastic_answer():
    problem = infeasible_problem(2, n_frames=300, n_params=2)
    first = solver.solve(problem)
    assert first.status == solver.RELAXED
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    cold = solver.solve(edited)
    warm = solver.solve(edited, warm_start=first)
    assert warm.status == cold.status == solver.RELAXED
    assert max_value_error(edited, warm.trajectory, ref.target_values(edited, cold.trajectory)) <= 1e-3
    miss = lambda res: sum(v.amount for v in res.violations)  # noqa: E731
    assert miss(warm) == pytest.approx(miss(cold), rel=1e-3, abs=1e-6)


def test_cancel_during_the_fast_path():
    problem = random_problem(7, n_frames=400, n_params=2, limit="active")
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 3.0 / problem.fps)
    res = solver.solve(edited, warm_start=first, cancel=lambda: True)
    assert res.status == solver.CANCELLED and res.iterations == 0
    assert np.all(np.isfinite(res.trajectory))


def test_multipliers_round_trip_through_the_warm_memo():
    """A solution reached by semismooth Newton, used as a warm start for the same problem, is done
    in one outer step: its multipliers (stored as the interior point's z_upper - z_lower) are exact."""
    problem = random_problem(9, n_frames=300, n_params=2, limit="active")
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    warm = solver.solve(edited, warm_start=first)
    assert warm.message.startswith("semismooth Newton")
    st = solver.assemble.assemble(edited)
    x0 = ((warm.trajectory - st.offset) / st.scale).T.reshape(-1)
    duals = driver._match_duals(st, warm.warm)
    again = ssn.solve_ssn(st, x0, duals["z_u"] - duals["z_l"])
    assert again.status == "optimal" and again.iterations <= 1, again.message
    assert again.message.startswith("converged in 1 outer"), again.message


def test_a_multiplier_on_a_row_off_its_bound_is_not_converged():
    """Convergence is judged on |c x - proj(c x + y / r)| (feasibility and complementarity), not on
    feasibility alone: a feasible point whose multipliers push on rows that are not at their bounds
    is not a solution (measured: a warm start judged on feasibility alone stopped 5e-6 off the
    optimal objective)."""
    problem = random_problem(9, n_frames=300, n_params=2, limit="loose")
    cold = solver.solve(problem)
    st = solver.assemble.assemble(problem)
    sy = ssn._System(st)
    x = ((cold.trajectory - st.offset) / st.scale).T.reshape(-1)
    cx = sy.rows.mul(x)
    inside = np.isfinite(st.hi) & (cx < st.hi - 1e-3) & ~st.soft
    assert inside.any()
    r = np.full(len(st.lo), ssn.PENALTY_START)
    scale = ssn.dual_scale(st)
    _, _, pr_zero, _ = ssn._residuals(sy, x, np.zeros(len(st.lo)), r, scale)
    assert np.all(pr_zero <= 1e-9)  # the solution with zero multipliers: a loose problem has none active
    y = np.where(inside, 1.0, 0.0)  # push on rows that are well inside their bounds
    _, _, pr_p, _ = ssn._residuals(sy, x, y, r, scale)
    assert np.all(pr_p > 1e-6)


@pytest.mark.parametrize("max_iter", [1, 2, 3, 7])
def test_max_iter_bounds_the_warm_path(max_iter):
    """Newton steps and interior-point iterations together never exceed max_iter."""
    problem = random_problem(6, n_frames=400, n_params=3, limit="active")
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 3.0 / problem.fps)
    res = solver.solve(edited, warm_start=first, max_iter=max_iter)
    assert res.iterations <= max_iter
    assert np.all(np.isfinite(res.trajectory))


def test_a_cancelled_warm_solve_returns_the_previous_curve():
    """Cancelled mid-way, the result is where the solve started (the previous curve, which keeps the
    physical limits), not a half-done iterate that may break them."""
    problem = random_problem(7, n_frames=400, n_params=2, limit="active")
    first = solver.solve(problem)
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 3.0 / problem.fps)
    calls = []
    res = solver.solve(edited, warm_start=first, cancel=lambda: calls.append(1) or len(calls) > 2)
    assert res.status == solver.CANCELLED and res.iterations == 2
    np.testing.assert_array_equal(res.trajectory, first.trajectory)


def _spy(monkeypatch) -> list:
    calls = []
    real = driver.solve_ssn

    def spy(*args, **kwargs):
        out = real(*args, **kwargs)
        calls.append(out.status)
        return out

    monkeypatch.setattr(driver, "solve_ssn", spy)
    return calls


def test_a_widely_relaxed_previous_result_goes_to_the_interior_point(monkeypatch):
    """Random conflicting problems miss ~40% of their ranges; there semismooth Newton rarely finished
    (its budget was spent and the interior point starved), so it is skipped."""
    problem = infeasible_problem(1, n_frames=300, n_params=2)
    first = solver.solve(problem)
    assert first.status == solver.RELAXED and len(first.violations) > 10
    edited = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    calls = _spy(monkeypatch)
    warm = solver.solve(edited, warm_start=first)
    assert calls == []
    assert warm.status == solver.RELAXED


def test_a_single_missed_limit_keeps_the_fast_path(monkeypatch):
    """Real utterances often miss one or two ranges (status relaxed): their edits must still be fast."""
    import dataclasses

    problem = random_problem(11, n_frames=300, n_params=2, limit="active")
    par = problem.parameters[0]
    k = len(par.targets) // 3
    targets = list(par.targets)
    targets[k] = dataclasses.replace(targets[k], mean=targets[k].mean + 0.6, sigma=0.001, weight=0.2)
    problem = dataclasses.replace(problem, parameters=(dataclasses.replace(par, targets=tuple(targets)),)
                                  + problem.parameters[1:])
    first = solver.solve(problem)
    assert first.status == solver.RELAXED and len(first.violations) == 1
    edited = move_target(problem, None, len(par.targets) // 2, 1.0 / problem.fps)
    cold = solver.solve(edited)
    calls = _spy(monkeypatch)
    warm = solver.solve(edited, warm_start=first)
    assert calls == ["optimal"]
    assert warm.status == cold.status == solver.RELAXED
    assert warm.objective == pytest.approx(cold.objective, rel=OBJ_RTOL, abs=1e-8)
    assert max_value_error(edited, warm.trajectory, ref.target_values(edited, cold.trajectory)) <= VALUE_TOL


@pytest.mark.parametrize("seed,limit,weight0", [(8, "loose", True), (8, "loose", False), (4, "loose", True),
                                                (9, "active", False)])
def test_exact_targets_cold_match_the_references(seed, limit, weight0):
    """sigma-0 targets are exact soft rows (lo == hi); the interior point stalled on them and stopped
    'converged' 4e-4 of the range off (found by review). A cold solve with such rows tries semismooth
    Newton first."""
    import dataclasses

    rng = np.random.default_rng(seed)
    base = random_problem(seed, n_frames=int(rng.integers(5, 200)), n_params=int(rng.integers(1, 4)), limit=limit,
                          extras=seed % 2 == 0)
    par = base.parameters[0]
    every = 4 if weight0 else 3
    targets = tuple(dataclasses.replace(t, sigma=0.0, weight=0.0 if weight0 else t.weight) if i % every == 0 else t
                    for i, t in enumerate(par.targets))
    problem = dataclasses.replace(base, parameters=(dataclasses.replace(par, targets=targets),) + base.parameters[1:])
    res = solver.solve(problem)
    results = ref.solve_all(problem, solvers=("clarabel", "piqp"), polished=True, rest_rows=ref.rest_mode(problem))
    c = ref.consensus(problem, results)
    assert c.ok, c.note
    assert res.status in (solver.OPTIMAL, solver.RELAXED)
    assert res.objective == pytest.approx(c.objective, rel=OBJ_RTOL, abs=1e-8)
    assert max_value_error(problem, res.trajectory, c.target_values) <= VALUE_TOL


def _work_spy(monkeypatch) -> list:
    works = []
    real = driver.solve_ssn

    def spy(*args, **kwargs):
        works.append(kwargs.get("max_work"))
        return real(*args, **kwargs)

    monkeypatch.setattr(driver, "solve_ssn", spy)
    return works


def _scaled_accel(problem, factor):
    import dataclasses

    return dataclasses.replace(problem, parameters=tuple(
        dataclasses.replace(p, accel_limit=p.accel_limit * factor) for p in problem.parameters))


def test_a_change_of_limits_gives_newton_a_short_budget_and_still_matches_cold(monkeypatch):
    """The constraint slider changes every parameter's acceleration limit: the previous curve is off in
    every frame, and with 12 parameters Newton spent its whole budget (35-49 steps against 14-23 cold
    iterations). Newton gets LIMITS_WORK then; edits of targets keep WARM_WORK. The window solves
    of a slider's previews remember the limits they were solved with."""
    problem = random_problem(2636, n_frames=300, n_params=6, limit="mixed")
    first = solver.solve(problem)
    works = _work_spy(monkeypatch)
    moved = move_target(problem, None, len(problem.parameters[0].targets) // 2, 1.0 / problem.fps)
    solver.solve(moved, warm_start=first)
    assert works == [driver.WARM_WORK]
    tighter = _scaled_accel(problem, 0.8)
    works.clear()
    warm = solver.solve(tighter, warm_start=first)
    assert works[0] == driver.LIMITS_WORK
    cold = solver.solve(tighter)
    assert warm.status == cold.status
    assert warm.objective == pytest.approx(cold.objective, rel=OBJ_RTOL, abs=1e-8)
    assert max_value_error(tighter, warm.trajectory, ref.target_values(tighter, cold.trajectory)) <= VALUE_TOL
    # a preview's window solve with the new limits, then the next slider step from that result
    works.clear()
    preview = solver.solve_window(tighter, first, 1.0, 2.0)
    assert works[0] == driver.LIMITS_WORK
    works.clear()
    solver.solve_window(_scaled_accel(problem, 0.7), preview, 1.0, 2.0)
    assert works[0] == driver.LIMITS_WORK
    works.clear()
    solver.solve(tighter, warm_start=preview)  # the slider's release: outside the window, the old limits
    assert works[0] == driver.LIMITS_WORK
    full = solver.solve(tighter)
    works.clear()
    solver.solve(move_target(tighter, None, 3, 1.0 / problem.fps), warm_start=full)
    assert works == [driver.WARM_WORK]
