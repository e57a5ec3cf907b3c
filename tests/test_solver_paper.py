"""The seed paper's claims (Edge & Maddock, Figs. 3 and 4), reproduced with `solver.solve`.

Times in the paper are frames; here fps = 100, so frame 25 is t = 0.25 s, and n_frames = 101.
Free ends (no rest pose) and no sigma unless a test says otherwise. Values are compared only where
the optimum is unique without the tie-break: the objective and S at targets of positive weight.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from solver import Parameter, Problem, Target, solve
from solver.baselines import cubic_spline, sample

FPS = 100.0
N_FRAMES = 101
FIG3 = ((25, -100.0, 1.0), (50, 100.0, 1.0), (75, -100.0, 1.0))  # (frame, mean, weight)
FIG4 = ((10, 20.0, 0.6), (30, 20.0, 0.1), (50, 20.0, 0.05), (70, 90.0, 1.0), (90, 20.0, 0.6))


def make(targets, accel_limit=None, **par) -> Problem:
    tg = tuple(Target(time=f / FPS, mean=m, weight=w) for f, m, w in targets)
    return Problem(fps=FPS, n_frames=N_FRAMES, parameters=(Parameter("p", targets=tg, accel_limit=accel_limit, **par),))


def with_weight(targets, index, weight):
    return tuple((f, m, weight if i == index else w) for i, (f, m, w) in enumerate(targets))


def scaled(targets, lo, hi):
    """Means mapped from [lo, hi] onto the 0..1 parameter range."""
    return tuple((f, (m - lo) / (hi - lo), w) for f, m, w in targets)


def run(problem: Problem):
    r = solve(problem)
    assert r.status == "optimal", f"status {r.status!r}: {r.message}"
    assert np.all(np.isfinite(r.trajectory))
    return r


def at_targets(result, problem: Problem) -> np.ndarray:
    t = np.array([tg.time for tg in problem.parameters[0].targets])
    return sample(result.curve("p"), t, problem.fps)


def max_accel(x: np.ndarray) -> float:
    return float(np.max(np.abs(np.diff(x, 2)))) * FPS ** 2


# ----------------------------------------------------------------------------- (a) the global constraint

FIG3_LIMITS = (2e4, 9e3, 5e3, 3e3, 2e3, 1e3, 500.0, 200.0, 50.0)  # units/s^2, loose -> very tight
FIG4_LIMITS = (3e3, 1e3, 300.0, 100.0)


def test_fig3_tightening_the_acceleration_bound_damps_the_motion():
    rows = []
    for a in FIG3_LIMITS:
        p = make(FIG3, a)
        r = run(p)
        x, s = r.curve("p"), at_targets(r, p)
        assert max_accel(x) <= a * (1 + 1e-6) + 1e-6
        rows.append((np.ptp(x[25:76]), s[1] - s[0], r.objective))
    ptp, swing, objective = map(np.array, zip(*rows))
    assert np.all(np.diff(ptp) < 0), ptp  # peak-to-peak amplitude between the first and last target
    assert np.all(np.diff(swing) < 0), swing  # how far the curve travels from viseme 0 to viseme 1
    assert np.all(np.diff(objective) > 0), objective  # the targets are met less and less
    assert swing[-1] < 0.05 * swing[0]  # "very tight" really is nearly still


def test_fig4_tightening_the_acceleration_bound_damps_the_peak():
    peaks, objective = [], []
    for a in FIG4_LIMITS:
        p = make(FIG4, a)
        r = run(p)
        assert max_accel(r.curve("p")) <= a * (1 + 1e-6) + 1e-6
        peaks.append(at_targets(r, p)[3])
        objective.append(r.objective)
    assert np.all(np.diff(peaks) < 0), peaks
    assert np.all(np.diff(objective) > 0), objective


@pytest.mark.parametrize("figure", ["fig3", "fig4"])
@pytest.mark.parametrize("accel_limit", [None, 1e5])
def test_relaxing_the_bound_interpolates_every_target(figure, accel_limit):
    targets = FIG3 if figure == "fig3" else FIG4
    means = np.array([m for _, m, _ in targets])
    p = make(targets, accel_limit)
    err = np.abs(at_targets(run(p), p) - means)
    # 1e-3 of the span of the means (0.2 for -100..100, 0.07 for 20..90).
    assert err.max() <= 1e-3 * np.ptp(means), err


@pytest.mark.parametrize("figure", ["fig3", "fig4-equal-weights"])
def test_without_a_bound_the_solution_is_the_natural_spline_between_the_targets(figure):
    # With no active limit the tie-break makes the result the natural cubic spline.
    targets = FIG3 if figure == "fig3" else tuple((f, m, 1.0) for f, m, _ in FIG4)
    p = make(targets)
    first, last = targets[0][0], targets[-1][0]
    gap = np.abs(run(p).curve("p") - cubic_spline(p).curve("p"))[first:last + 1]
    span = np.ptp([m for _, m, _ in targets])
    assert gap.max() <= 1e-3 * span, gap.max()


# ----------------------------------------------------------------------------- (b) dominance weights


@pytest.mark.parametrize("accel_limit", [None, 3e3, 1e3])
def test_fig3_weight_zero_removes_the_visemes_pull(accel_limit):
    zero = run(make(with_weight(FIG3, 0, 0.0), accel_limit))
    deleted = run(make(FIG3[1:], accel_limit))
    np.testing.assert_allclose(zero.curve("p"), deleted.curve("p"), rtol=0, atol=1e-4)
    assert zero.objective == pytest.approx(deleted.objective, abs=1e-6)
    full = run(make(FIG3, accel_limit))
    assert abs(full.curve("p")[25] - zero.curve("p")[25]) > 1.0  # the pull was real


def test_fig3_raising_the_first_weight_pulls_the_curve_to_it():
    values = [at_targets(run(make(with_weight(FIG3, 0, w), 2e3)), make(FIG3))[0] for w in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert np.all(np.diff(values) < 0), values  # toward mu_0 = -100


def test_fig4_lowering_the_fourth_weight_lowers_the_curve_at_its_neighbours():
    weights = (1.0, 0.7, 0.4, 0.2)
    s = np.array([at_targets(run(make(with_weight(FIG4, 3, w), 1e3)), make(FIG4)) for w in weights])
    for i in (1, 2, 3, 4):  # the viseme itself and the ones around it, two back and one ahead
        assert np.all(np.diff(s[:, i]) < 0), (i, s[:, i])
    drop = s[0] - s[-1]
    assert np.all(drop[[1, 2, 4]] > 0.05 * 70.0), drop  # several neighbours move by > 5% of the 20..90 swing


def test_equal_weights_tend_to_the_weighted_average_as_the_bound_tightens():
    mean = np.mean([m for _, m, _ in FIG3])
    distance = []
    for a in FIG3_LIMITS + (10.0, 1.0):
        p = make(FIG3, a)
        distance.append(np.mean(np.abs(at_targets(run(p), p) - mean)))
    assert np.all(np.diff(distance) < 0), distance
    assert distance[-1] < 1e-3 * 200  # all three targets equally met, at the average


# ----------------------------------------------------------------------------- the smoothing tie-break


def exact_at_targets(problem: Problem) -> np.ndarray:
    """S at the targets for the problem without smoothing, solved with Clarabel.

    Without the tie-break the trajectory is not unique, but S at targets of positive weight is
    (the objective is strictly convex in those samples), so this is a valid reference.
    """
    clarabel = pytest.importorskip("clarabel")
    par, n, fps = problem.parameters[0], problem.n_frames, problem.fps
    rows, cols, vals = [], [], []
    for i, tg in enumerate(par.targets):
        k = min(int(np.floor(tg.time * fps)), n - 2)
        f = tg.time * fps - k
        rows += [i, i]
        cols += [k, k + 1]
        vals += [1.0 - f, f]
    A = sp.csc_matrix((vals, (rows, cols)), shape=(len(par.targets), n))
    w = np.array([tg.weight for tg in par.targets])
    mu = np.array([tg.mean for tg in par.targets])
    P = sp.triu(2.0 * A.T @ sp.diags(w) @ A).tocsc()
    q = -2.0 * (A.T @ (w * mu))
    blocks, rhs, cones = [], [], []
    pins = [(k, par.rest_start) for k in (0, 1) if par.rest_start is not None]
    pins += [(k, par.rest_end) for k in (n - 2, n - 1) if par.rest_end is not None]
    if pins:
        blocks.append(sp.csc_matrix((np.ones(len(pins)), (range(len(pins)), [k for k, _ in pins])), shape=(len(pins), n)))
        rhs.append(np.array([v for _, v in pins]))
        cones.append(clarabel.ZeroConeT(len(pins)))
    # Acceleration rows scaled by 1/fps^2 (fps^2 inside the matrix costs general solvers accuracy).
    D2 = sp.diags([np.ones(n - 2), -2.0 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n), dtype=float)
    blocks += [D2, -D2]
    rhs += [np.full(n - 2, par.accel_limit / fps ** 2)] * 2
    cones.append(clarabel.NonnegativeConeT(2 * (n - 2)))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    sol = clarabel.DefaultSolver(P, q, sp.vstack(blocks).tocsc(), np.concatenate(rhs), cones, settings).solve()
    assert str(sol.status) == "Solved", f"reference solve: {sol.status}"
    return A @ np.array(sol.x)


# 0..1-range problems whose acceleration bound is active (checked in the test).
TIE_BREAK_CASES = {
    "fig3-a30": (scaled(FIG3, -100, 100), 30.0, {}),
    "fig3-a10": (scaled(FIG3, -100, 100), 10.0, {}),
    "fig3-rest-a50": (scaled(FIG3, -100, 100), 50.0, {"rest_start": 0.0, "rest_end": 0.0}),
    "fig3-rest-a30": (scaled(FIG3, -100, 100), 30.0, {"rest_start": 0.0, "rest_end": 0.0}),
    "fig4-a50": (scaled(FIG4, 0, 100), 50.0, {}),
    "fig4-a30": (scaled(FIG4, 0, 100), 30.0, {}),
    "fig4-a10": (scaled(FIG4, 0, 100), 10.0, {}),
    "fig4-rest-a50": (scaled(FIG4, 0, 100), 50.0, {"rest_start": 0.0, "rest_end": 0.0}),
    "fig4-rest-a30": (scaled(FIG4, 0, 100), 30.0, {"rest_start": 0.0, "rest_end": 0.0}),
    "fig4-w2=0.01-a50": (with_weight(scaled(FIG4, 0, 100), 2, 0.01), 50.0, {}),
}
# The tie-break shifts a target by roughly smoothing / weight, so no fixed smoothing meets 1e-3 for
# every positive weight: DEFAULT_SMOOTHING 5e-9 keeps it for weights >= 0.005 (the weight-0.01 case
# moves ~4.4e-4); see DEFAULT_SMOOTHING.


@pytest.mark.parametrize("case", sorted(TIE_BREAK_CASES))
def test_default_smoothing_moves_target_values_less_than_1e3_of_the_range(case):
    targets, a, rest = TIE_BREAK_CASES[case]
    p = make(targets, a, **rest)
    r = run(p)
    assert max_accel(r.curve("p")) >= 0.999 * a  # the bound is active: the case tests something
    exact = exact_at_targets(p)
    err = np.abs(at_targets(r, p) - exact)
    assert err.max() <= 1e-3, (err, exact)


@pytest.mark.parametrize("case", sorted(TIE_BREAK_CASES))
def test_tiny_smoothing_agrees_with_the_independent_reference(case):
    targets, a, rest = TIE_BREAK_CASES[case]
    p = dataclasses.replace(make(targets, a, **rest), smoothing=1e-12)
    err = np.abs(at_targets(run(p), p) - exact_at_targets(p))
    assert err.max() <= 1e-5, err


# ----------------------------------------------------------------------------- rest poses

# Fig. 3 with the rest pose the design recommends (value 0, zero velocity at both ends), on the paper's
# -100..100 scale and mapped to 0..1 (the same problem in other units: the bound scales by 1/200).
REST_CASES = [("pm100", a) for a in (1e4, 3e3, 2e3, 1e3, 500.0, 300.0, 100.0)] + \
             [("unit", a) for a in (50.0, 10.0, 8.5, 5.0, 1.0)]


@pytest.mark.parametrize("scale, accel_limit", REST_CASES)
def test_fig3_with_rest_poses_solves_and_matches_the_reference(scale, accel_limit):
    targets = FIG3 if scale == "pm100" else scaled(FIG3, -100, 100)
    rest = 0.0 if scale == "pm100" else 0.5  # the middle of the range in both units
    p = make(targets, accel_limit, rest_start=rest, rest_end=rest)
    r = run(p)
    x = r.curve("p")
    assert x[0] == pytest.approx(rest, abs=1e-6) and x[-1] == pytest.approx(rest, abs=1e-6)
    assert max_accel(x) <= accel_limit * (1 + 1e-6) + 1e-9
    span = 200.0 if scale == "pm100" else 1.0
    err = np.abs(at_targets(r, p) - exact_at_targets(p))
    assert err.max() <= 1e-3 * span, err


def test_fig3_with_rest_poses_converges_across_a_sweep_of_bounds():
    failures = []
    for scale, rest, bounds in (("pm100", 0.0, np.geomspace(100.0, 2e4, 25)), ("unit", 0.5, np.geomspace(0.5, 100.0, 25))):
        targets = FIG3 if scale == "pm100" else scaled(FIG3, -100, 100)
        for a in bounds:
            r = solve(make(targets, float(a), rest_start=rest, rest_end=rest))
            if r.status != "optimal":
                failures.append(f"{scale} accel_limit={float(a)!r}: {r.status} ({r.message})")
    assert not failures, "\n".join(failures)
