"""The solver's Silence term: a pull towards rest and a damping of motion over a stretch of frames."""

from __future__ import annotations

import numpy as np
import pytest

import solver
from solver.assemble import assemble
from solver.problem import Parameter, Problem, Silence, Target

FPS = 30.0


def problem(silences=(), accel=None, n_frames=61, **par) -> Problem:
    targets = (Target(time=0.2, mean=1.0, weight=1.0, sigma=0.05), Target(time=1.8, mean=1.0, weight=1.0, sigma=0.05))
    return Problem(fps=FPS, n_frames=n_frames, parameters=(
        Parameter("p", targets=targets, accel_limit=accel, silences=tuple(silences), value_min=0.0, value_max=1.0,
                  **par),))


def test_without_silence_the_curve_stays_between_the_targets_and_with_it_rests():
    free = solver.solve(problem())
    assert free.status == solver.OPTIMAL
    middle = slice(int(0.7 * FPS), int(1.3 * FPS) + 1)
    assert free.trajectory[middle, 0].min() > 0.9  # nothing pulls it down: it interpolates the targets
    rested = solver.solve(problem([Silence(start=0.4, end=1.6, value=0.0, weight=20.0, damping=0.1)], accel=60.0))
    assert rested.status == solver.OPTIMAL, rested.message
    x = rested.trajectory[:, 0]
    assert np.abs(x[middle]).max() < 0.02  # at rest
    assert np.abs(np.diff(x[middle])).max() * FPS < 0.05  # and still
    # the targets around the silence are still met within their range
    for t in (0.2, 1.8):
        assert abs(np.interp(t, rested.times, x) - 1.0) <= 3 * 0.05 + 1e-6


def test_the_relaxation_has_one_extremum_and_no_overshoot():
    r = solver.solve(problem([Silence(start=0.35, end=1.65, value=0.2, weight=20.0, damping=0.1)], accel=40.0))
    assert r.status == solver.OPTIMAL, r.message
    x = r.trajectory[:, 0]
    inside = (r.times >= 0.35) & (r.times <= 1.65)
    assert x[inside].min() >= 0.2 - 0.03  # no undershoot of rest
    v = np.diff(x[inside])
    signs = np.sign(v[np.abs(v) * FPS > 0.02])
    assert np.count_nonzero(signs[1:] != signs[:-1]) <= 1


def test_damping_slows_motion_in_the_stretch():
    pull_only = solver.solve(problem([Silence(start=0.4, end=1.6, value=0.0, weight=5.0, damping=0.0)]))
    damped = solver.solve(problem([Silence(start=0.4, end=1.6, value=0.0, weight=5.0, damping=2.0)]))
    inside = slice(int(0.4 * FPS), int(1.6 * FPS))
    speed = lambda r: np.abs(np.diff(r.trajectory[inside, 0])).sum()  # noqa: E731
    assert speed(damped) < 0.5 * speed(pull_only)


def test_silences_round_trip_and_are_validated():
    p = problem([Silence(start=0.4, end=1.6, value=0.1, weight=3.0, damping=0.2)])
    d = p.to_dict()
    assert d["parameters"][0]["silences"] == [{"start": 0.4, "end": 1.6, "value": 0.1, "weight": 3.0, "damping": 0.2}]
    assert Problem.from_dict(d) == p
    assert "silences" not in problem().to_dict()["parameters"][0]
    for bad, message in (({"start": 1.0, "end": 0.5, "value": 0.0}, "before start"),
                         ({"start": 0.0, "end": 0.5, "value": 0.0, "weight": -1.0}, "weight"),
                         ({"start": 0.0, "end": 5.0, "value": 0.0}, "outside the clip"),
                         ({"start": 0.0, "end": 0.5}, "value"),
                         ({"start": 0.0, "end": 0.5, "value": 0.0, "pull": 1.0}, "unknown")):
        d = problem().to_dict()
        d["parameters"][0]["silences"] = [bad]
        with pytest.raises(ValueError, match=message):
            Problem.from_dict(d)


def test_a_changed_silence_is_a_changed_limit():
    a = problem([Silence(start=0.4, end=1.6, value=0.0, weight=20.0)])
    b = problem([Silence(start=0.5, end=1.6, value=0.0, weight=20.0)])
    assert a.parameters[0].limits != b.parameters[0].limits
    assert solver.changed_region(a, b) is None  # solved in full, never in a stale window
    assert len(problem().parameters[0].limits) == len(solver.problem.LIMIT_FIELDS)  # no silences: as before


def test_a_window_takes_the_silence_frames_inside_it_only():
    p = problem([Silence(start=0.4, end=1.6, value=0.0, weight=30.0, damping=0.0)])
    plain = problem()
    full = assemble(p)
    extra = full.q_diag - assemble(plain).q_diag
    frames = np.flatnonzero(extra > 1e-12)
    assert frames[0] == 12 and frames[-1] == 48 and len(frames) == 37  # 0.4 s .. 1.6 s at 30 fps
    window = assemble(p, frame_lo=30, frame_hi=60)
    extra_w = window.q_diag - assemble(plain, frame_lo=30, frame_hi=60).q_diag
    assert np.flatnonzero(extra_w > 1e-12).tolist() == list(range(0, 19))  # frames 30 .. 48
