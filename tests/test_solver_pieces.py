"""Long clips solved in overlapping pieces (solver/pieces.py): limits kept across the joins, the
whole-clip answer at the targets, and the whole-clip path untouched below the threshold."""

import dataclasses
import re

import numpy as np
import pytest

import reference_qp as ref
import solver
from problem_factory import random_problem
from solver import pieces
from solver.evaluate import hard_violation


def deviation_at_targets(problem, a, b) -> float:
    va, vb = ref.target_values(problem, a), ref.target_values(problem, b)
    return max((float(np.max(np.abs(x - y))) if x.size else 0.0) for x, y in zip(va, vb))


def hard_limits_missed(problem, trajectory) -> float:
    return hard_violation(problem, list(range(len(problem.parameters))), trajectory)


@pytest.fixture(scope="module")
def twenty_minutes():
    # 20 minutes at 10 fps (12001 frames) x 2 parameters, in pieces of 600 frames: as many joins as a
    # 20-minute clip at 60 fps in the default pieces, solved in a few seconds
    problem = random_problem(7, n_frames=12001, n_params=2, fps=10.0, limit="mixed")
    return problem, solver.solve(problem, piece_threshold=1000, piece_frames=600)


def test_twenty_minute_clip_solves_in_pieces(twenty_minutes):
    problem, result = twenty_minutes
    assert result.status in (solver.OPTIMAL, solver.RELAXED)
    found = re.search(r"solved in (\d+) pieces", result.message)
    assert found and int(found.group(1)) >= 20
    assert result.trajectory.shape == (problem.n_frames, 2)
    assert np.isfinite(result.trajectory).all()
    assert result.iterations > 0 and np.isfinite(result.objective)


def test_hard_limits_hold_everywhere_and_across_the_joins(twenty_minutes):
    problem, result = twenty_minutes
    assert hard_limits_missed(problem, result.trajectory) <= 1e-6
    cuts = pieces.plan_cuts(problem, [0, 1], 600, pieces.LOOKAHEAD_SECONDS, pieces.LOOKAHEAD_TARGETS)
    fps = problem.fps
    for j, par in enumerate(problem.parameters):
        x = result.curve(par.name)
        for _, _, cut in cuts[:-1]:
            near = x[cut - 3:cut + 5]  # every acceleration row that touches the pinned pair
            accel = np.abs(near[:-2] - 2 * near[1:-1] + near[2:]) * fps ** 2
            assert accel.max() <= par.accel_limit * (1 + 1e-6)
        assert x[0] == pytest.approx(par.rest_start) and x[-1] == pytest.approx(par.rest_end)


def test_pieces_are_bounded_and_cut_at_quiet_points(twenty_minutes):
    problem, _ = twenty_minutes
    plan = pieces.plan_cuts(problem, [0, 1], 600, pieces.LOOKAHEAD_SECONDS, pieces.LOOKAHEAD_TARGETS)
    times = pieces.target_times(problem, [0, 1])
    lookahead = int(np.ceil(pieces.LOOKAHEAD_TARGETS * 0.13 * problem.fps)) + 3
    assert plan[0][0] == 0 and plan[-1][1] == problem.n_frames - 1 and plan[-1][2] is None
    for (lo, hi, cut), (next_lo, _, _) in zip(plan, plan[1:]):
        assert next_lo == cut and lo < cut < hi
        assert hi - lo <= 600 + lookahead  # memory is bounded by the piece, not the clip
        gap = np.min(np.abs(times - cut / problem.fps))
        assert gap >= 0.03  # between visemes ~100 ms apart, not on one


@pytest.mark.parametrize("limit", ["active", "tight", "mixed"])
def test_pieces_match_the_whole_clip_solve(limit):
    problem = random_problem(11, n_frames=5401, n_params=3, fps=30.0, limit=limit, extras=True)
    whole = solver.solve(problem)
    joined = solver.solve(problem, piece_threshold=1000, piece_frames=900)
    assert "pieces" not in whole.message and "solved in" in joined.message
    assert joined.status == whole.status
    assert deviation_at_targets(problem, whole.trajectory, joined.trajectory) < 1e-4
    assert joined.objective == pytest.approx(whole.objective, rel=1e-5, abs=1e-9)
    assert hard_limits_missed(problem, joined.trajectory) <= 1e-6


def test_pieces_match_the_reference_qp():
    problem = random_problem(5, n_frames=1801, n_params=2, fps=30.0, limit="active")
    joined = solver.solve(problem, piece_threshold=500, piece_frames=300)
    reference = ref.solve_reference(problem, "clarabel", polished=True)
    assert reference.ok
    assert deviation_at_targets(problem, reference.trajectory, joined.trajectory) < 1e-4


def test_a_conflicting_long_clip_is_relaxed_in_pieces():
    problem = random_problem(3, n_frames=3001, n_params=2, fps=30.0, infeasible=True)
    whole = solver.solve(problem)
    joined = solver.solve(problem, piece_threshold=1000, piece_frames=600)
    assert whole.status == joined.status == solver.RELAXED
    assert hard_limits_missed(problem, joined.trajectory) <= 1e-6
    assert joined.violations
    assert sum(v.amount for v in joined.violations) == pytest.approx(sum(v.amount for v in whole.violations),
                                                                       rel=1e-3)


def test_below_the_threshold_the_whole_clip_is_solved_as_before():
    problem = random_problem(2, n_frames=1201, n_params=2, limit="active")
    default = solver.solve(problem)
    at_threshold = solver.solve(problem, piece_threshold=problem.n_frames)
    assert np.array_equal(default.trajectory, at_threshold.trajectory)
    assert default.iterations == at_threshold.iterations and "pieces" not in default.message


def test_warm_start_from_a_result_in_pieces():
    problem = random_problem(4, n_frames=3601, n_params=3, fps=30.0, limit="mixed")
    first = solver.solve(problem, piece_threshold=1000, piece_frames=600)
    par = problem.parameters[1]
    moved = list(par.targets)
    moved[200] = dataclasses.replace(moved[200], mean=0.5 * (moved[200].mean + par.rest_start))
    edited = dataclasses.replace(problem, parameters=(problem.parameters[0], dataclasses.replace(par, targets=tuple(moved)),
                                                      problem.parameters[2]))
    warm = solver.solve(edited, warm_start=first, piece_threshold=1000, piece_frames=600)
    cold = solver.solve(edited, piece_threshold=1000, piece_frames=600)
    assert warm.status == cold.status and warm.success
    # the unchanged parameters keep their solution exactly; the edited one agrees with a cold solve
    assert np.array_equal(warm.trajectory[:, [0, 2]], first.trajectory[:, [0, 2]])
    assert deviation_at_targets(edited, warm.trajectory, cold.trajectory) < 1e-4


def test_cancelling_a_solve_in_pieces():
    problem = random_problem(6, n_frames=3001, n_params=2, fps=30.0, limit="active")
    calls = []

    def cancel() -> bool:
        calls.append(1)
        return len(calls) > 30

    result = solver.solve(problem, piece_threshold=1000, piece_frames=600, cancel=cancel)
    assert result.status == solver.CANCELLED
    assert np.isfinite(result.trajectory).all()


@pytest.mark.parametrize("option", ["piece_threshold", "piece_frames"])
@pytest.mark.parametrize("value", [0, 7, 2.5, True, "100"])
def test_bad_piece_options_are_refused(option, value):
    problem = random_problem(1, n_frames=301, n_params=1)
    with pytest.raises(ValueError, match=option):
        solver.solve(problem, **{option: value})


def test_stretches_without_targets_are_crossed_not_cut_loose():
    # speech, a minute without targets, speech, then a silent tail to a different rest pose: a piece
    # whose free end lay in a silent stretch would drift at its last velocity and break the limits later
    base = random_problem(8, n_frames=9001, n_params=2, fps=30.0, limit="active")
    quiet = [(60.0, 120.0), (240.0, 300.0)]
    params = []
    for par in base.parameters:
        kept = tuple(t for t in par.targets if not any(a <= t.time <= b for a, b in quiet))
        params.append(dataclasses.replace(par, targets=kept, rest_end=1.0 - par.rest_start))
    problem = dataclasses.replace(base, parameters=tuple(params))
    whole = solver.solve(problem)
    joined = solver.solve(problem, piece_threshold=1000, piece_frames=600)
    assert joined.status == whole.status == solver.OPTIMAL
    assert hard_limits_missed(problem, joined.trajectory) <= 1e-6
    assert deviation_at_targets(problem, whole.trajectory, joined.trajectory) < 1e-4
    assert joined.curve("p0")[-1] == pytest.approx(problem.parameters[0].rest_end)
    # in the silent tail the curve is the whole-clip one (a free end there drifted 3e-2 away)
    tail = slice(int(240 * problem.fps), None)
    assert np.abs(whole.trajectory[tail] - joined.trajectory[tail]).max() < 1e-3


def test_a_clip_without_targets_is_solved_in_pieces():
    problem = solver.Problem.from_dict({"fps": 30, "n_frames": 3000, "parameters": [
        {"name": "p", "rest_start": 0.2, "rest_end": 0.7, "accel_limit": 1.0, "value_min": 0.0, "value_max": 1.0}]})
    result = solver.solve(problem, piece_threshold=1000, piece_frames=600)
    assert result.status == solver.OPTIMAL
    assert hard_limits_missed(problem, result.trajectory) <= 1e-6
