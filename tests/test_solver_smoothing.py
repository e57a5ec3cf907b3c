"""What the tie-break costs at the targets, on random problems: feasible, 600 frames x 3 parameters,
active acceleration limits. The exact values (no tie-break) come from Clarabel on the same problem with
the tie-break 1e-13 (at targets of positive weight they are unique).

Measured on 16 such problems: the default (5e-9 s^3) moves a target of weight w by at most 8.2e-4 / w
(of a 0..1 range): 8.2e-4 at weight 1, 1.9e-3 at 0.1, 2.4e-2 at 0.005. A smoothing of 1e-10 keeps every
target of weight >= 0.005 within 1e-3 (at most 4.8e-4 measured)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import reference_qp as ref
import solver
from problem_factory import random_problem

SEEDS = [0, 2, 7, 13]


def _shifts(problem: solver.Problem) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per parameter: the weights of its targets and how far the solution is from the exact values there."""
    pytest.importorskip("clarabel")
    result = solver.solve(problem)
    assert result.status == "optimal"
    exact = dataclasses.replace(problem, smoothing=1e-13)
    reference = ref.solve_reference(exact, "clarabel", polished=True, rest_rows=ref.rest_mode(exact))
    assert reference.ok, reference.status
    mine = ref.target_values(problem, result.trajectory, positive_weight=False)
    theirs = ref.target_values(problem, reference.trajectory, positive_weight=False)
    return [(np.array([t.weight for t in par.targets]), np.abs(mine[j] - theirs[j]))
            for j, par in enumerate(problem.parameters)]


@pytest.mark.parametrize("seed", SEEDS)
def test_default_smoothing_moves_a_target_by_less_than_1e3_over_its_weight(seed):
    problem = random_problem(seed, n_frames=600, n_params=3, limit="active")
    assert problem.smoothing == solver.DEFAULT_SMOOTHING
    for weights, shift in _shifts(problem):
        weighted = weights >= 0.005
        assert np.all(shift[weighted] * weights[weighted] < 1e-3)


@pytest.mark.parametrize("seed", SEEDS)
def test_smoothing_1e10_keeps_targets_of_weight_0005_within_1e3(seed):
    problem = random_problem(seed, n_frames=600, n_params=3, limit="active", smoothing=1e-10)
    for weights, shift in _shifts(problem):
        assert np.all(shift[weights >= 0.005] < 1e-3)
