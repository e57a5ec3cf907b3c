"""solve(): statuses, the elastic (relaxed) answer, cancellation, the command line."""

import json
import subprocess
import sys

import numpy as np
import pytest

import solver
from solver import Problem


def one_parameter(targets, **extra):
    par = {"name": "p", "targets": targets, **extra}
    return Problem.from_dict({"fps": 60, "n_frames": 61, "parameters": [par]})


def test_unconstrained_targets_are_interpolated():
    p = one_parameter([{"time": 0.2, "mean": 0.1}, {"time": 0.5, "mean": 0.9}, {"time": 0.8, "mean": 0.3}])
    r = solver.solve(p)
    assert r.status == solver.OPTIMAL
    assert r.curve("p")[[12, 30, 48]] == pytest.approx([0.1, 0.9, 0.3], abs=1e-4)
    assert r.objective < 1e-8


def test_target_between_frames_samples_by_linear_interpolation():
    # t = 0.255 s is a quarter of the way from frame 15 to frame 16 at 60 fps: pin it with a tight sigma
    p = one_parameter([{"time": 0.1, "mean": 0.0}, {"time": 0.2625, "mean": 1.0, "sigma": 1e-4},
                       {"time": 0.9, "mean": 0.0}], accel_limit=30.0)
    r = solver.solve(p)
    x = r.curve("p")
    assert r.status == solver.OPTIMAL
    assert 0.25 * x[15] + 0.75 * x[16] == pytest.approx(1.0, abs=3.1e-4)
    assert r.target_violations[0][1] == 0.0


def test_acceleration_limit_holds_everywhere():
    p = one_parameter([{"time": t, "mean": m} for t, m in [(0.1, 0), (0.3, 1), (0.5, 0), (0.7, 1), (0.9, 0)]],
                      accel_limit=40.0)
    r = solver.solve(p)
    x = r.curve("p")
    accel = np.abs(x[:-2] - 2 * x[1:-1] + x[2:]) * 60 ** 2
    assert accel.max() <= 40.0 * (1 + 1e-6)
    assert accel.max() > 39.0  # the limit is active: the motion is damped
    assert r.status == solver.OPTIMAL


def test_rise_and_fall_limits_are_separate():
    p = one_parameter([{"time": 0.1, "mean": 0}, {"time": 0.4, "mean": 1}, {"time": 0.8, "mean": 0}],
                      rise_limit=2.0, fall_limit=6.0, rest_start=0.0, rest_end=0.0)
    r = solver.solve(p)
    v = np.diff(r.curve("p")) * 60
    assert v.max() <= 2.0 + 1e-6 and v.max() > 1.9
    assert v.min() >= -6.0 - 1e-6 and v.min() < -2.5


def test_rest_pose_at_both_ends():
    p = one_parameter([{"time": 0.5, "mean": 0.8}], rest_start=0.2, rest_end=0.3, accel_limit=100.0)
    x = solver.solve(p).curve("p")
    assert x[0] == pytest.approx(0.2, abs=1e-6) and x[1] == pytest.approx(0.2, abs=1e-6)
    assert x[-1] == pytest.approx(0.3, abs=1e-6) and x[-2] == pytest.approx(0.3, abs=1e-6)


def test_one_sided_velocity_and_value_bound():
    # lips closed at 0.3 s and moving apart (>= 1 unit/s) right after: a plosive release
    p = one_parameter([{"time": 0.3, "mean": 0.2, "weight": 0.2}, {"time": 0.6, "mean": 0.2}],
                      value_bounds=[{"time": 0.3, "max": 0.02}], velocity_constraints=[{"time": 0.35, "min": 1.0}],
                      accel_limit=200.0)
    r = solver.solve(p)
    x = r.curve("p")
    assert r.status == solver.OPTIMAL
    assert x[18] <= 0.02 + 1e-6
    k = 21
    assert (x[k + 1] - x[k]) * 60 >= 1.0 - 1e-6


def test_conflicting_limits_give_relaxed_status_not_an_error():
    # +-3 sigma bands 1 unit apart within 0.1 s, starting from rest: the acceleration bound cannot get there
    p = one_parameter([{"time": 0.4, "mean": 0.0, "sigma": 0.01}, {"time": 0.5, "mean": 1.0, "sigma": 0.01}],
                      accel_limit=10.0, rest_start=0.0, rest_end=0.0)
    r = solver.solve(p)
    assert r.status == solver.RELAXED
    assert np.all(np.isfinite(r.trajectory))
    x = r.curve("p")
    assert np.abs(x[:-2] - 2 * x[1:-1] + x[2:]).max() * 3600 <= 10.0 * (1 + 1e-6)  # physical limit kept
    tv = r.target_violations[0]
    assert tv.sum() > 0.5  # the gap cannot be closed: about 1 - 0.06 - reachable
    kinds = {(v.kind, v.index) for v in r.violations}
    assert ("range", 0) in kinds or ("range", 1) in kinds
    # the violation reported matches the curve
    for v in r.violations:
        assert v.kind == "range"  # rest poses are held exactly
        target = p.parameters[0].targets[v.index]
        value = np.interp(target.time, r.times, x)
        assert v.amount == pytest.approx(abs(value - target.mean) - 0.03, abs=1e-6)
    assert "conflict" in r.message


def test_relaxed_prefers_missing_the_less_dominant_viseme():
    targets = [{"time": 0.4, "mean": 0.0, "sigma": 0.01, "weight": 1.0},
               {"time": 0.5, "mean": 1.0, "sigma": 0.01, "weight": 0.1}]
    r = solver.solve(one_parameter(targets, accel_limit=10.0, rest_start=0.0, rest_end=0.0))
    tv = r.target_violations[0]
    assert tv[0] < 1e-6 < tv[1]


def test_cancellation_returns_finite_iterate():
    calls = []

    def cancel():
        calls.append(1)
        return len(calls) > 2

    p = one_parameter([{"time": t, "mean": float(np.sin(9 * t)), "sigma": 0.1} for t in np.arange(0.05, 1.0, 0.1)],
                      accel_limit=20.0)
    r = solver.solve(p, cancel=cancel)
    assert r.status == solver.CANCELLED
    assert r.iterations == 2
    assert np.all(np.isfinite(r.trajectory))
    assert not r.success


def test_bad_options_raise_value_error_naming_them():
    p = one_parameter([{"time": 0.5, "mean": 1.0}])
    with pytest.raises(ValueError, match="tol"):
        solver.solve(p, tol=-1)
    with pytest.raises(ValueError, match="max_iter"):
        solver.solve(p, max_iter=0)
    with pytest.raises(ValueError, match="problem"):
        solver.solve({"fps": 60})


def test_to_dict_is_json_serialisable():
    p = one_parameter([{"time": 0.5, "mean": 1.0, "sigma": 0.1}])
    d = solver.solve(p).to_dict()
    text = json.dumps(d)
    back = json.loads(text)
    assert back["status"] == "optimal" and len(back["curves"]["p"]) == 61
    assert back["target_violations"]["p"] == [0.0]


def test_command_line_solves_a_file_and_rejects_a_bad_one(tmp_path):
    good = tmp_path / "problem.json"
    good.write_text(json.dumps({"fps": 30, "n_frames": 31, "parameters": [
        {"name": "jaw_open", "accel_limit": 50.0, "targets": [{"time": 0.5, "mean": 0.7, "sigma": 0.1}]}]}))
    out = tmp_path / "solution.json"
    ok = subprocess.run([sys.executable, "-m", "solver", str(good), "-o", str(out)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    sol = json.loads(out.read_text())
    assert sol["status"] == "optimal" and len(sol["curves"]["jaw_open"]) == 31

    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"fps": 30, "n_frames": 31, "parameters": [
        {"name": "jaw_open", "targets": [{"time": 0.5, "mean": 0.7, "weight": 3}]}]}))
    out2 = tmp_path / "never.json"
    res = subprocess.run([sys.executable, "-m", "solver", str(bad), "-o", str(out2)], capture_output=True, text=True)
    assert res.returncode == 2
    assert str(bad) in res.stderr and "weight" in res.stderr
    assert "Traceback" not in res.stderr
    assert not out2.exists()

    broken = tmp_path / "broken.json"
    broken.write_text('{"fps": 30,')
    res = subprocess.run([sys.executable, "-m", "solver", str(broken)], capture_output=True, text=True)
    assert res.returncode == 2 and "invalid JSON" in res.stderr


def _speech_like(n_params=3, seconds=3.0, fps=60):
    rng = np.random.default_rng(5)
    params = []
    for j in range(n_params):
        times = np.arange(0.15, seconds - 0.15, 0.1)
        params.append({"name": f"p{j}", "accel_limit": 80.0, "rest_start": 0.3, "rest_end": 0.3,
                       "targets": [{"time": float(t), "mean": float(rng.uniform(0, 1)), "sigma": 0.15,
                                    "weight": float(rng.uniform(0.2, 1))} for t in times]})
    return Problem.from_dict({"fps": fps, "n_frames": int(seconds * fps) + 1, "parameters": params})


def _move_target(problem, j, i, dt):
    import dataclasses
    par = problem.parameters[j]
    t = par.targets[i]
    moved = par.targets[:i] + (dataclasses.replace(t, time=t.time + dt),) + par.targets[i + 1:]
    pars = list(problem.parameters)
    pars[j] = dataclasses.replace(par, targets=moved)
    return dataclasses.replace(problem, parameters=tuple(pars))


def test_warm_start_keeps_unchanged_parameters_and_resolves_the_edited_one():
    problem = _speech_like()
    first = solver.solve(problem)
    edited = _move_target(problem, 1, 10, 1 / 60)
    cold = solver.solve(edited)
    warm = solver.solve(edited, warm_start=first)
    assert warm.status == cold.status == solver.OPTIMAL
    # the untouched parameters are independent problems: their previous solution, bit for bit
    assert np.array_equal(warm.trajectory[:, [0, 2]], first.trajectory[:, [0, 2]])
    # the edited one moved, and agrees with the cold solve where the optimum is unique (at the targets)
    assert not np.allclose(warm.curve("p1"), first.curve("p1"), atol=1e-6)
    times = np.array([t.time for t in edited.parameters[1].targets])
    assert np.interp(times, warm.times, warm.curve("p1")) == pytest.approx(
        np.interp(times, cold.times, cold.curve("p1")), abs=1e-5)
    assert warm.objective == pytest.approx(cold.objective, rel=1e-6, abs=1e-9)
    assert warm.iterations < cold.iterations


def test_warm_start_with_nothing_changed_does_no_work():
    problem = _speech_like(n_params=2)
    first = solver.solve(problem)
    again = solver.solve(problem, warm_start=first)
    assert again.iterations == 0
    assert np.array_equal(again.trajectory, first.trajectory)
    assert again.status == first.status


def test_warm_start_after_a_window_solve_resolves_the_windowed_parameter():
    problem = _speech_like()
    first = solver.solve(problem)
    edited = _move_target(problem, 2, 12, 2 / 60)
    t0 = problem.parameters[2].targets[12].time
    win = solver.solve_window(edited, first, t0, t0 + 2 / 60, parameters=["p2"])
    lo, hi = win.window
    assert 0 < lo < hi < problem.n_frames - 1
    assert np.array_equal(win.trajectory[:lo], first.trajectory[:lo])
    final = solver.solve(edited, warm_start=win)
    cold = solver.solve(edited)
    # p2 came from a window solve, so it must be solved again (not copied); p0 and p1 are exact already
    assert final.objective == pytest.approx(cold.objective, rel=1e-6, abs=1e-9)
    assert np.array_equal(final.trajectory[:, :2], first.trajectory[:, :2])


def test_changed_region_names_the_edited_parameter_and_times():
    problem = _speech_like()
    edited = _move_target(problem, 1, 10, 1 / 60)
    names, start, end = solver.changed_region(problem, edited)
    t = problem.parameters[1].targets[10].time
    assert names == ["p1"]
    assert start == pytest.approx(t) and end == pytest.approx(t + 1 / 60)
    assert solver.changed_region(problem, problem) == ([], 0.0, 0.0)
    import dataclasses
    assert solver.changed_region(problem, dataclasses.replace(problem, fps=30.0, n_frames=91)) is None


def test_target_on_a_pinned_rest_frame_is_accepted():
    # a mouth shape keyed at t = 0 (Rhubarb, Papagayo) sits on the pinned rest frames
    p = one_parameter([{"time": 0.0, "mean": 0.5, "sigma": 0.01}, {"time": 0.5, "mean": 0.9, "sigma": 0.1}],
                      rest_start=0.1, rest_end=0.1, accel_limit=100.0)
    r = solver.solve(p)
    assert r.status == solver.RELAXED  # the rest pose wins over the range at t = 0, and says so
    assert r.curve("p")[0] == pytest.approx(0.1)
    assert [(v.kind, v.index) for v in r.violations] == [("range", 0)]
    assert r.target_violations[0][0] == pytest.approx(0.5 - 0.1 - 0.03)


def test_value_limits_hold_at_every_frame_where_the_curve_would_overshoot():
    # lips closed at 0.1 s and 0.3 s, wide open at 0.4 s: to be fast enough at 0.3 s the curve winds
    # up below closed in between, unless the value limits forbid it (as lips touching must)
    targets = [{"time": 0.1, "mean": 0.0, "sigma": 0.005}, {"time": 0.3, "mean": 0.0, "sigma": 0.005},
               {"time": 0.4, "mean": 1.0, "sigma": 0.05}]
    free = solver.solve(one_parameter(targets, accel_limit=300.0, rest_start=0.0, rest_end=0.0))
    assert free.curve("p").min() < -0.02  # the overshoot the limits are for
    bounded = solver.solve(one_parameter(targets, accel_limit=300.0, rest_start=0.0, rest_end=0.0,
                                         value_min=0.0, value_max=1.0))
    x = bounded.curve("p")
    assert bounded.success
    assert x.min() >= -1e-7 and x.max() <= 1.0 + 1e-7
    assert abs(x[18]) <= 0.015 + 1e-6  # the closure still holds within its 3 sigma
    assert np.abs(x[:-2] - 2 * x[1:-1] + x[2:]).max() * 3600 <= 300.0 * (1 + 1e-6)


def test_value_limits_with_rise_fall_limits_and_a_window_solve():
    targets = [{"time": t, "mean": m, "sigma": 0.05} for t, m in [(0.1, 0.9), (0.25, 0.0), (0.4, 1.0), (0.6, 0.0),
                                                                  (0.8, 0.95)]]
    p = one_parameter(targets, accel_limit=300.0, rise_limit=8.0, fall_limit=9.0, value_min=0.0, value_max=1.0,
                      rest_start=0.3, rest_end=0.3)
    r = solver.solve(p)
    x = r.curve("p")
    assert r.success and x.min() >= -1e-7 and x.max() <= 1 + 1e-7
    assert np.diff(x).max() * 60 <= 8.0 + 1e-6 and np.diff(x).min() * 60 >= -9.0 - 1e-6
    moved = _move_target(p, 0, 2, 1 / 60)
    win = solver.solve_window(moved, r, 0.4, 0.4 + 1 / 60)
    assert win.success and win.trajectory.min() >= -1e-7 and win.trajectory.max() <= 1 + 1e-7


def test_statuses_are_truthful_after_failures_and_for_conflicting_rests():
    import json

    # all frames pinned by conflicting rest poses: not "optimal" while the physical limit is broken
    p = Problem.from_dict({"fps": 25, "n_frames": 4, "parameters": [
        {"name": "a", "rest_start": 0.0, "rest_end": 1.0, "accel_limit": 1.0}]})
    r = solver.solve(p)
    x = r.curve("a")
    assert r.status != solver.OPTIMAL or np.abs(np.diff(x, 2)).max() * 625 <= 1.0 + 1e-6
    # an unconverged result is never reused as if it were the answer
    q = one_parameter([{"time": t, "mean": float(np.sin(7 * t)), "sigma": 0.1} for t in np.arange(0.05, 1.0, 0.1)],
                      accel_limit=20.0, rest_start=0.0, rest_end=0.0)
    bad = solver.solve(q, max_iter=2)
    assert bad.status == solver.MAX_ITERATIONS
    again = solver.solve(q, warm_start=bad)
    assert again.iterations > 0 and again.success
    assert again.objective == pytest.approx(solver.solve(q).objective, rel=1e-6, abs=1e-9)
    # a window solve on top of a failed result says so
    win = solver.solve_window(q, bad, 0.4, 0.45)
    assert not win.success
    # cancelled results serialise to strict JSON
    json.dumps(solver.solve(q, cancel=lambda: True).to_dict(), allow_nan=False)


def test_bad_window_and_option_arguments_are_value_errors():
    q = one_parameter([{"time": 0.3, "mean": 0.5}, {"time": 0.6, "mean": 0.1}], accel_limit=50.0)
    r = solver.solve(q)
    for kwargs in ({"margin_targets": 0}, {"margin_targets": -1}, {"margin_seconds": float("nan")},
                   {"parameters": "p"}):
        with pytest.raises(ValueError):
            solver.solve_window(q, r, 0.3, 0.35, **kwargs)
    with pytest.raises(ValueError, match="start"):
        solver.solve_window(q, r, None, 0.35)
    for kwargs in ({"tol": "x"}, {"tol": None}, {"elastic_penalty": None}, {"max_iter": True}):
        with pytest.raises(ValueError):
            solver.solve(q, **kwargs)
    assert solver.solve(q, max_iter=np.int64(50)).success
    assert solver.solve(q, max_iter=3).iterations <= 3


def test_changed_region_sees_duplicated_and_reordered_targets():
    import dataclasses

    problem = _speech_like(n_params=1)
    par = problem.parameters[0]
    dup = dataclasses.replace(problem, parameters=(dataclasses.replace(par, targets=par.targets + (par.targets[3],)),))
    names, start, end = solver.changed_region(problem, dup)
    assert names == ["p0"] and start == pytest.approx(par.targets[3].time)
