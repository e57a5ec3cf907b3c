"""Hard limits are hard, whatever the status: random valid problems (realistic and adversarial), cold,
warm and window solves, and the problems the pipeline builds from the real alignment files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import solver
from fuzz_problems import adversarial_problem, hard_limit_breaks, realistic_problem
from problem_factory import move_target
from solver.evaluate import HARD_TOLERANCE, hard_violation
from solver.hard_limits import anchor_curves, pull_inside

# every alignment file of the test data, the real-file corpus included (its SOURCES.md aside)
ALIGNMENTS = sorted(p for p in (Path(__file__).parent / "data" / "alignments").rglob("*")
                    if p.is_file() and p.suffix.lower() != ".md")
FUZZ = settings(max_examples=6, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def _broken(problem: solver.Problem, result: solver.SolveResult) -> float:
    return hard_violation(problem, list(range(len(problem.parameters))), result.trajectory)


def _drag(problem: solver.Problem, seed: int) -> tuple[solver.Problem, float, float]:
    rng = np.random.default_rng(seed)
    j = int(np.argmax([len(p.targets) for p in problem.parameters]))
    i = int(rng.integers(0, len(problem.parameters[j].targets)))
    t, dt = problem.parameters[j].targets[i].time, float(rng.uniform(-0.06, 0.06))
    return move_target(problem, j, i, dt), min(t, t + dt), max(t, t + dt)


@FUZZ
@given(seed=st.integers(0, 10_000))
def test_realistic_problems_solve_cold_warm_and_in_windows(seed):
    problem = realistic_problem(seed)
    cold = solver.solve(problem)
    moved, lo, hi = _drag(problem, seed)
    for prob, result in ((problem, cold), (moved, solver.solve(moved, warm_start=cold)),
                         (moved, solver.solve_window(moved, cold, lo, hi))):
        assert result.status in ("optimal", "relaxed"), result.message
        assert _broken(prob, result) <= HARD_TOLERANCE


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # limits 1e-5 of the scale overflow the barrier
@FUZZ
@given(seed=st.integers(0, 10_000))
def test_adversarial_problems_never_break_a_hard_limit(seed):
    problem = adversarial_problem(seed)
    cold = solver.solve(problem, max_iter=40)
    moved, lo, hi = _drag(problem, seed)
    for prob, result in ((problem, cold), (moved, solver.solve_window(moved, cold, lo, hi, max_iter=40))):
        assert _broken(prob, result) <= HARD_TOLERANCE, (result.status, hard_limit_breaks(prob, result.trajectory))
        assert np.isfinite(result.trajectory).all()


def test_a_solve_stopped_early_is_projected_onto_the_hard_limits():
    # tiny acceleration and velocity limits on a 20 s clip: neither the solve nor the projection
    # converges within a few iterations; the result is still inside the limits and says so
    problem = adversarial_problem(3)
    result = solver.solve(problem, max_iter=5)
    assert result.status == "max_iterations"
    assert "projected onto the hard limits" in result.message
    assert _broken(problem, result) <= HARD_TOLERANCE
    assert hard_limit_breaks(problem, result.trajectory) == {"accel": 0.0, "velocity": 0.0, "value": 0.0}


def test_the_ramp_between_rest_poses_keeps_the_limits():
    par = solver.Parameter(name="p", targets=(solver.Target(time=0.5, mean=1.0),), accel_limit=2.0,
                           rise_limit=0.8, rest_start=0.1, rest_end=0.9, value_min=0.0, value_max=1.0)
    problem = solver.Problem(fps=60.0, n_frames=181, parameters=(par,))
    anchor = anchor_curves(problem, [0], np.zeros((181, 1)), None, True, 0, 180)
    assert anchor[0, 0] == anchor[1, 0] == 0.1
    assert anchor[-1, 0] == pytest.approx(0.9) and anchor[-2, 0] == pytest.approx(0.9)
    assert hard_violation(problem, [0], anchor) == 0.0
    wild = np.sin(np.arange(181) / 3.0)[:, None] * 2.0
    wild[:2], wild[-2:] = 0.1, 0.9
    pulled = pull_inside(problem, [0], wild, anchor)
    assert hard_violation(problem, [0], pulled) <= 1e-12


@pytest.mark.parametrize("path", ALIGNMENTS, ids=lambda p: p.name)
@pytest.mark.parametrize("constraint", [0.25, 1.0, 3.0])
def test_problems_built_from_real_files_solve(path, constraint):
    from viseme_editor import pipeline
    from viseme_editor.visemes import BuildSettings

    from viseme_editor.core.errors import InputError

    try:
        run = pipeline.run(path, settings=BuildSettings(constraint=constraint))
    except InputError as exc:  # the corpus's refused files (tests/test_import_real_files.py checks why)
        pytest.skip(f"refused: {exc}")
    assert run.result.status in ("optimal", "relaxed"), run.result.message
    assert _broken(run.problem, run.result) <= HARD_TOLERANCE
    moved, lo, hi = _drag(run.problem, 1)
    warm = solver.solve(moved, warm_start=run.result)
    window = solver.solve_window(moved, run.result, lo, hi)
    for result in (warm, window):
        assert result.status in ("optimal", "relaxed"), result.message
        assert _broken(moved, result) <= HARD_TOLERANCE


def test_rests_too_far_apart_for_both_limits_together_become_soft():
    # 4 units in 5.25 s: within the acceleration limit alone (7 units) and the velocity limit alone
    # (4.2), not both (accelerate to 0.8 in 0.8 s, cruise, brake: 3.6)
    par = solver.Parameter(name="p", targets=(solver.Target(time=2.0, mean=-1.0, weight=0.5),),
                           accel_limit=1.0, rise_limit=0.8, fall_limit=0.8, rest_start=0.0, rest_end=-4.0)
    problem = solver.Problem(fps=24.0, n_frames=129, parameters=(par,))
    result = solver.solve(problem)
    assert result.status == "relaxed"
    assert [v.kind for v in result.violations if v.kind.startswith("rest")]
    assert _broken(problem, result) <= HARD_TOLERANCE
