"""Baseline models (solver/baselines.py): Cohen-Massaro dominance blend and natural cubic spline."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver import Parameter, Problem, Target
from solver import baselines
from solver.baselines import MODELS, cohen_massaro, cubic_spline, sample, solve_model

FPS = 100.0


def problem(*targets: tuple[float, float, float], n_frames: int = 101, **par: object) -> Problem:
    """One parameter 'p'; targets as (frame, mean, weight)."""
    tg = tuple(Target(time=f / FPS, mean=m, weight=w) for f, m, w in targets)
    return Problem(fps=FPS, n_frames=n_frames, parameters=(Parameter("p", targets=tg, **par),))


def at(result, frame: int) -> float:
    return float(result.curve("p")[frame])


# ----------------------------------------------------------------------------- Cohen-Massaro


def test_cm_equal_dominance_is_the_average_half_way():
    r = cohen_massaro(problem((30, -40.0, 1.0), (70, 100.0, 1.0)), anticipatory_rate=15, carryover_rate=15)
    assert at(r, 50) == pytest.approx(30.0, abs=1e-9)


def test_cm_matches_hand_computed_blend_with_asymmetric_rates():
    # Half way (h = 0.2 s): target 0 is seen in carry-over, target 1 in anticipation.
    r = cohen_massaro(problem((30, 0.0, 1.0), (70, 1.0, 1.0)), anticipatory_rate=5, carryover_rate=12)
    d0, d1 = math.exp(-12 * 0.2), math.exp(-5 * 0.2)
    assert at(r, 50) == pytest.approx(d1 / (d0 + d1), rel=1e-12)


def test_cm_exponent_enters_as_power_of_the_time_distance():
    r = cohen_massaro(problem((30, 0.0, 1.0), (70, 1.0, 0.5)), anticipatory_rate=10, carryover_rate=30,
                      exponent=2.0)
    t = 0.4  # frame 40: 0.1 s after target 0, 0.3 s before target 1
    d0, d1 = math.exp(-30 * 0.1 ** 2), 0.5 * math.exp(-10 * 0.3 ** 2)
    assert at(r, 40) == pytest.approx(d1 / (d0 + d1), rel=1e-12)
    assert sample(r.curve("p"), np.array([t]), FPS)[0] == pytest.approx(at(r, 40))


def test_cm_higher_weight_pulls_toward_that_target():
    lo = cohen_massaro(problem((30, 0.0, 0.3), (70, 100.0, 1.0)))
    hi = cohen_massaro(problem((30, 0.0, 1.0), (70, 100.0, 1.0)))
    for frame in (30, 40, 50):
        assert at(hi, frame) < at(lo, frame) - 1.0
    assert abs(at(hi, 30)) < abs(at(lo, 30)) and at(hi, 60) < at(lo, 60)


def test_cm_use_weights_false_ignores_the_weights():
    a = cohen_massaro(problem((30, 0.0, 0.05), (70, 100.0, 1.0)), use_weights=False)
    b = cohen_massaro(problem((30, 0.0, 1.0), (70, 100.0, 1.0)), use_weights=False)
    np.testing.assert_allclose(a.trajectory, b.trajectory, rtol=0, atol=1e-12)


def test_cm_anticipation_reaches_further_than_carry_over():
    p = problem((30, 0.0, 1.0), (70, 1.0, 1.0))
    slow_anticipation = cohen_massaro(p, anticipatory_rate=8, carryover_rate=20)
    slow_carry_over = cohen_massaro(p, anticipatory_rate=20, carryover_rate=8)
    # Half way, the later target (seen in anticipation) dominates when anticipation decays slower.
    assert at(slow_anticipation, 50) > 0.6
    assert at(slow_carry_over, 50) < 0.4
    # Mirror symmetry of the two runs: swapping the rates mirrors the curve in time and value.
    np.testing.assert_allclose(slow_anticipation.curve("p"), 1.0 - slow_carry_over.curve("p")[::-1], atol=1e-12)


def test_cm_default_rates_are_asymmetric_in_the_documented_direction():
    assert baselines.DEFAULT_ANTICIPATORY_RATE < baselines.DEFAULT_CARRYOVER_RATE
    r = cohen_massaro(problem((30, 0.0, 1.0), (70, 1.0, 1.0)))
    assert at(r, 50) > 0.5


def test_cm_all_weights_zero_gives_no_nan_and_falls_back():
    p = problem((30, 10.0, 0.0), (70, 30.0, 0.0))
    r = cohen_massaro(p)
    assert np.all(np.isfinite(r.trajectory))
    np.testing.assert_allclose(r.curve("p"), 20.0)  # mean of the means
    r = cohen_massaro(problem((30, 10.0, 0.0), (70, 30.0, 0.0), rest_start=-5.0, rest_end=-5.0))
    np.testing.assert_allclose(r.curve("p"), -5.0)


def test_cm_far_from_every_target_does_not_underflow_to_nan():
    # 72 s clip, targets in the first 2 s: exp(-20 * 70) underflows unless computed relative to the max.
    p = problem((100, 3.0, 1.0), (200, 7.0, 0.5), n_frames=7200)
    r = cohen_massaro(p, anticipatory_rate=20, carryover_rate=20)
    assert np.all(np.isfinite(r.trajectory))
    assert r.curve("p")[-1] == pytest.approx(7.0, abs=1e-7)  # e^-20 of the far target remains
    assert r.curve("p")[0] == pytest.approx(3.0, abs=1e-6)


def test_cm_chunked_large_problem_matches_direct_formula(monkeypatch):
    rng = np.random.default_rng(7)
    n, m = 7200, 1000
    frames = np.sort(rng.uniform(0, n - 1, m))
    means, weights = rng.uniform(-1, 1, m), rng.uniform(0.05, 1, m)
    p = Problem(fps=FPS, n_frames=n, parameters=(Parameter(
        "p", targets=tuple(Target(f / FPS, mu, w) for f, mu, w in zip(frames, means, weights))),))
    monkeypatch.setattr(baselines, "_CM_BLOCK_FRAMES", 37)  # many blocks, a partial last one
    x = cohen_massaro(p).curve("p")
    check = np.arange(0, n, 97)
    np.testing.assert_allclose(x[check], direct_cm(check / FPS, frames / FPS, means, weights), rtol=1e-10, atol=1e-12)


def direct_cm(t, t_i, means, weights, rates=None, c=1.0):
    """The dense Cohen-Massaro formula, term by term, in extended precision where it matters."""
    ra, rc = rates or (baselines.DEFAULT_ANTICIPATORY_RATE, baselines.DEFAULT_CARRYOVER_RATE)
    tau = t[:, None] - t_i[None, :]
    log_d = np.log(weights)[None, :] - np.where(tau < 0, ra, rc) * np.abs(tau) ** c
    d = np.exp(log_d - log_d.max(axis=1, keepdims=True))
    return (d @ means) / d.sum(axis=1)


def test_cm_truncation_keeps_a_far_strong_target_over_near_weak_ones():
    # frames 0..600 sit between targets of weight 1e-12; one target of weight 1 is 6 s away: the
    # truncated blend must still find it (it dominates exp(-12 * 6) ~ 5e-32 vs 1e-12 * ...)
    near = [(f, 5.0, 1e-12) for f in range(0, 700, 10)]
    p = problem(*near, (1300, -3.0, 1.0), n_frames=1400)
    x = cohen_massaro(p).curve("p")
    frames = np.array([f for f, _, _ in near] + [1300.0]) / FPS
    means = np.array([m for _, m, _ in near] + [-3.0])
    weights = np.array([w for _, _, w in near] + [1.0])
    np.testing.assert_allclose(x, direct_cm(np.arange(1400) / FPS, frames, means, weights), rtol=1e-12, atol=1e-12)
    assert x[900] < -2.9 and x[300] > 4.9


@pytest.mark.parametrize("rates,c", [((12.0, 20.0), 1.0), ((3.0, 40.0), 1.7), ((0.0, 20.0), 1.0), ((25.0, 0.0), 0.5)])
def test_cm_blocked_blend_equals_dense_formula(rates, c):
    rng = np.random.default_rng(11)
    n, m = 2000, 180
    frames = np.sort(rng.uniform(0, n - 1, m))
    means, weights = rng.uniform(-1, 1, m), 10.0 ** rng.uniform(-6, 0, m)
    p = Problem(fps=FPS, n_frames=n, parameters=(Parameter(
        "p", targets=tuple(Target(f / FPS, mu, w) for f, mu, w in zip(frames, means, weights))),))
    x = cohen_massaro(p, anticipatory_rate=rates[0], carryover_rate=rates[1], exponent=c).curve("p")
    np.testing.assert_allclose(x, direct_cm(np.arange(n) / FPS, frames / FPS, means, weights, rates, c),
                               rtol=1e-11, atol=1e-12)


def test_cm_rest_poses_act_as_targets_at_the_ends():
    r = cohen_massaro(problem((50, 100.0, 1.0), rest_start=0.0, rest_end=0.0), anticipatory_rate=20,
                      carryover_rate=20)
    x = r.curve("p")
    d_rest, d_mid = 1.0, math.exp(-20 * 0.5)  # frame 0: rest at 0 s, target 0.5 s away
    assert x[0] == pytest.approx(100 * d_mid / (d_rest + d_mid + math.exp(-20 * 1.0)), rel=1e-12)
    assert x[50] == pytest.approx(100 / (1 + 2 * d_mid), rel=1e-12)


def test_cm_parameter_without_targets_is_constant_rest_or_zero():
    p = Problem(fps=FPS, n_frames=50, parameters=(
        Parameter("none"), Parameter("rest", rest_start=0.4, rest_end=0.4), Parameter("start", rest_start=2.0)))
    for model in (cohen_massaro, cubic_spline):
        r = model(p)
        np.testing.assert_allclose(r.curve("none"), 0.0)
        np.testing.assert_allclose(r.curve("rest"), 0.4)
        np.testing.assert_allclose(r.curve("start"), 2.0)
        assert r.target_violations[0].shape == (0,)


@pytest.mark.parametrize("kw, name", [({"alpha": 0.0}, "alpha"), ({"anticipatory_rate": -1.0}, "anticipatory_rate"),
                                      ({"carryover_rate": math.nan}, "carryover_rate"), ({"exponent": 0.0}, "exponent")])
def test_cm_rejects_bad_options_naming_them(kw, name):
    with pytest.raises(ValueError, match=name):
        cohen_massaro(problem((30, 0.0, 1.0)), **kw)


# ----------------------------------------------------------------------------- spline


FIG3_LIKE = ((20, -100.0, 1.0), (40, 100.0, 1.0), (60, -100.0, 1.0))


def test_spline_interpolates_knots_and_matches_hand_value():
    r = cubic_spline(problem(*FIG3_LIKE))
    x = r.curve("p")
    assert x[[20, 40, 60]] == pytest.approx([-100.0, 100.0, -100.0], abs=1e-9)
    # Natural spline, equal spacing h: 4 M1 = 6 (y0 - 2 y1 + y2) / h^2, so on (0,1,0) M1 = -3/h^2 and
    # S(h/2) = M1 h^2/48 + (1 - M1 h^2/6)/2 = 0.6875; scaled to -100..100: -100 + 200 * 0.6875 = 37.5.
    assert x[30] == pytest.approx(37.5, abs=1e-9)
    assert x[50] == pytest.approx(37.5, abs=1e-9)
    assert r.objective == pytest.approx(0.0, abs=1e-12)


def test_spline_holds_end_values_outside_the_knots():
    x = cubic_spline(problem(*FIG3_LIKE)).curve("p")
    np.testing.assert_allclose(x[:21], -100.0, rtol=1e-14)
    np.testing.assert_allclose(x[60:], -100.0, rtol=1e-14)


def test_spline_ignores_weight_zero_targets():
    a = cubic_spline(problem(*FIG3_LIKE))
    b = cubic_spline(problem(*FIG3_LIKE, (50, 500.0, 0.0), (5, -7.0, 0.0)))
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert b.objective == pytest.approx(0.0 * 1 + 0.0, abs=1e-12)  # weight-0 misses cost nothing


def test_spline_merges_near_duplicates_by_weighted_mean():
    # Same frame, means 0 (w 1) and 3 (w 0.5): one knot at 1; with one knot the curve is constant.
    r = cubic_spline(problem((40, 0.0, 1.0), (40.001, 3.0, 0.5)))
    np.testing.assert_allclose(r.curve("p"), 1.0, atol=1e-12)
    r = cubic_spline(problem((20, 5.0, 1.0), (40, 0.0, 1.0), (40.001, 3.0, 0.5), (60, 5.0, 1.0)))
    x = r.curve("p")
    assert x[40] == pytest.approx(1.0, abs=1e-2)  # knot sits at frame 40.00033
    assert np.all(np.isfinite(x)) and np.ptp(x) < 10


def test_spline_single_target_is_constant():
    np.testing.assert_allclose(cubic_spline(problem((33, 0.7, 0.4))).curve("p"), 0.7)


def test_spline_rest_poses_become_end_knots_without_duplicates():
    r = cubic_spline(problem((0, 9.0, 1.0), (50, 1.0, 1.0), rest_start=0.0, rest_end=0.5))
    x = r.curve("p")
    assert x[0] == 0.0 and x[50] == pytest.approx(1.0) and x[100] == pytest.approx(0.5)
    # Three knots (0, 0.5, 1 s) with values (0, 1, 0.5): compare with scipy directly.
    from scipy.interpolate import CubicSpline
    ref = CubicSpline([0.0, 0.5, 1.0], [0.0, 1.0, 0.5], bc_type="natural")(np.arange(101) / FPS)
    np.testing.assert_allclose(x, ref, atol=1e-12)


def test_spline_all_weights_zero_falls_back_without_nan():
    r = cubic_spline(problem((30, 10.0, 0.0), (70, 30.0, 0.0)))
    np.testing.assert_allclose(r.curve("p"), 20.0)


# ----------------------------------------------------------------------------- result fields


def test_result_fields_objective_and_range_violations():
    tg = (Target(0.253, 1.0, 0.5, sigma=0.01), Target(0.5, 0.0, 1.0), Target(0.75, 1.0, 0.8, sigma=10.0))
    p = Problem(fps=FPS, n_frames=101, parameters=(Parameter("p", targets=tg, range_sigmas=2.0),))
    r = cohen_massaro(p)
    x = r.curve("p")
    # Sample at 0.253 s between frames 25 and 26, as solver/__init__.py documents.
    s0 = 0.7 * x[25] + 0.3 * x[26]
    s = np.array([s0, x[50], x[75]])
    err = s - np.array([1.0, 0.0, 1.0])
    assert r.objective == pytest.approx(0.5 * err[0] ** 2 + err[1] ** 2 + 0.8 * err[2] ** 2, rel=1e-12)
    assert r.status == "optimal" and r.success and r.iterations == 0
    assert r.residual == 0.0 and r.smoothing_objective == 0.0
    assert "Cohen-Massaro" in r.message
    assert r.target_violations[0] == pytest.approx([max(0.0, abs(err[0]) - 0.02), 0.0, 0.0])
    assert r.target_violations[0][0] > 0  # this blend misses target 0 by more than 2 sigma
    assert [(v.kind, v.index) for v in r.violations] == [("range", 0)]
    assert r.trajectory.shape == (101, 1) and r.parameter_names == ("p",)


def test_no_range_check_without_range_sigmas():
    tg = (Target(0.25, 1.0, 1.0, sigma=0.0), Target(0.5, 0.0, 1.0, sigma=0.0))
    p = Problem(fps=FPS, n_frames=101, parameters=(Parameter("p", targets=tg, range_sigmas=None),))
    r = cohen_massaro(p)
    assert r.target_violations[0].tolist() == [0.0, 0.0] and r.violations == ()


def test_spline_message_and_multi_parameter_shape():
    p = Problem(fps=FPS, n_frames=60, parameters=(
        Parameter("a", targets=(Target(0.1, 1.0), Target(0.4, 2.0))), Parameter("b")))
    r = cubic_spline(p)
    assert "spline" in r.message and r.trajectory.shape == (60, 2)
    assert r.curve("a")[10] == pytest.approx(1.0) and r.curve("a")[40] == pytest.approx(2.0)


# ----------------------------------------------------------------------------- dispatch


def test_solve_model_dispatches_by_name():
    p = problem(*FIG3_LIKE)
    np.testing.assert_array_equal(solve_model(p, "spline").trajectory, cubic_spline(p).trajectory)
    np.testing.assert_array_equal(solve_model(p, "cohen_massaro", carryover_rate=7).trajectory,
                                  cohen_massaro(p, carryover_rate=7).trajectory)
    assert set(MODELS) == {"spacetime", "cohen_massaro", "spline"}


def test_spacetime_model_calls_solver_solve_with_options(monkeypatch):
    import solver

    calls = []
    monkeypatch.setattr(solver, "solve", lambda problem, **kw: calls.append((problem, kw)) or "sentinel")
    p = problem(*FIG3_LIKE)
    assert solve_model(p, "spacetime", tol=1e-9) == "sentinel"
    assert calls == [(p, {"tol": 1e-9})]


def test_unknown_model_error_names_it():
    with pytest.raises(ValueError, match=r"unknown model 'bezier'.*cohen_massaro, spacetime, spline"):
        solve_model(problem(*FIG3_LIKE), "bezier")


def test_baselines_never_import_qt_or_matplotlib():
    code = ("import sys, solver.baselines; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('PySide6', 'PyQt5', 'PyQt6', 'pyqtgraph', 'matplotlib')]; print(bad); sys.exit(bool(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stdout + out.stderr
