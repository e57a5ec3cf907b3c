"""Big inputs: a solve too large for memory is refused in one line (viseme-solve and the editor),
and the missed visemes are found by bisection, equal to their brute-force definition.

No test asserts on time; the algorithmic fix is checked by counting track look-ups, the refusal by
running the command under an address-space limit far below what the solve would need.
"""

from __future__ import annotations

import dataclasses
import os
import random
import resource
import subprocess
import sys
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

import solver
from qt_conftest import *  # noqa: F401,F403 - fixtures
from solver.result import Violation
from viseme_editor import pipeline
from viseme_editor.core.alignment import Alignment, Phone
from viseme_editor.pipeline import MISS_TOLERANCE, Missed, TrackEntry, missed_visemes
from viseme_editor.pipeline.memory import (MEMORY_LIMIT_ENV, SOLVER_BYTES_PER_FRAME_PARAMETER, SolveTooLarge,
                                           check_solve_memory, estimate_solve_memory, memory_limit)
from viseme_editor.visemes import BuildSettings, load_viseme_set

ROOT = Path(__file__).resolve().parents[1]
DAY = 86399.0
LABELS = ["AA", "B", "IY", "M", "UW", "S", "T", "OW", "F", "AE", "P", "W"]


# ----------------------------------------------------------------------------- the brute-force definition


def brute_force_missed(problem, result, track) -> tuple[Missed, ...]:
    """missed_visemes as first written: every value bound / velocity scans the whole track."""
    scale = {}
    for par in problem.parameters:
        values = [t.mean for t in par.targets] + [v for v in (par.rest_start, par.rest_end) if v is not None]
        scale[par.name] = max(1.0, (max(values) - min(values)) if values else 1.0)
    hits: dict = {}
    for v in result.violations:
        if v.amount <= MISS_TOLERANCE * (1.0 if v.kind == "velocity" else scale.get(v.parameter, 1.0)):
            continue
        index, label, vis, t = -1, "", "", float(v.time)
        if v.kind == "range":
            if v.index < len(track):
                index = v.index
            else:
                label, vis, t = "(gap)", "sil", float(problem.parameter(v.parameter).targets[v.index].time)
        elif v.kind in ("value_bound", "velocity"):
            if track:
                if v.kind == "velocity":
                    index = min(range(len(track)), key=lambda i: abs(track[i].end - t))
                else:
                    index = min(range(len(track)), key=lambda i: abs(track[i].time - t))
        else:
            label, vis = ("(rest at start)" if v.kind == "rest_start" else "(rest at end)"), "rest"
        if index >= 0:
            e = track[index]
            label, vis, t = e.phoneme, e.viseme, e.time
        key = (index, round(t, 6)) if index < 0 else (index, 0.0)
        entry = hits.setdefault(key, {"index": index, "phoneme": label, "viseme": vis, "time": t,
                                      "parameters": [], "amount": 0.0})
        if v.parameter not in entry["parameters"]:
            entry["parameters"].append(v.parameter)
        entry["amount"] = max(entry["amount"], float(v.amount))
    out = [Missed(h["index"], h["phoneme"], h["viseme"], h["time"], tuple(h["parameters"]), h["amount"])
           for h in hits.values()]
    return tuple(sorted(out, key=lambda m: (m.time, m.index)))


def fast_phones(n: int, seed: int = 3) -> Alignment:
    """n phones of 10-40 ms with bilabials among them: the limits conflict everywhere."""
    rnd = random.Random(seed)
    phones, t = [], 0.1
    for _ in range(n):
        d = rnd.uniform(0.01, 0.04)
        phones.append(Phone(start=t, end=t + d, label=rnd.choice(LABELS)))
        t += d + (rnd.uniform(0.12, 0.3) if rnd.random() < 0.05 else 0.0)
    return Alignment(phones=tuple(phones), source="fast.csv")


@lru_cache(maxsize=None)
def relaxed_run() -> pipeline.PipelineResult:
    return pipeline.solve_alignment(fast_phones(150), load_viseme_set(), BuildSettings())


def test_missed_visemes_of_a_relaxed_solve_equal_the_brute_force_definition():
    run = relaxed_run()
    assert run.status == "relaxed"
    kinds = {v.kind for v in run.result.violations}
    assert {"range", "value_bound"} <= kinds, kinds
    assert run.missed and run.missed == brute_force_missed(run.problem, run.result, run.track)


def test_the_result_holds_its_missed_visemes_and_replace_finds_them_again():
    run = relaxed_run()
    assert run.missed is run.missed  # stored, not found on every read
    again = dataclasses.replace(run, notes=run.notes + ("a note",))
    assert again.missed == run.missed
    solved = dataclasses.replace(run, result=dataclasses.replace(run.result, violations=()))
    assert solved.missed == ()


times = st.one_of(st.sampled_from([0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 1.0, 2.5]),
                  st.floats(min_value=0.0, max_value=3.0, allow_nan=False))


@settings(max_examples=300, deadline=None)
@given(entries=st.lists(st.tuples(times, times), max_size=25),
       violations=st.lists(st.tuples(st.sampled_from(["value_bound", "velocity", "range", "rest_start", "rest_end"]),
                                     times, st.floats(min_value=0.0, max_value=2.0), st.integers(0, 30)),
                           max_size=40))
def test_missed_visemes_equal_the_brute_force_definition_on_any_track(entries, violations):
    # any track: unsorted times and ends, ties, duplicates (a drag may push a span over its neighbours)
    base = relaxed_run()
    track = tuple(TrackEntry(start=0.0, end=end, time=t, phoneme=f"P{i}", viseme=f"V{i}", word="")
                  for i, (t, end) in enumerate(entries))
    names = base.problem.parameter_names
    n_targets = len(base.problem.parameters[0].targets)
    result = dataclasses.replace(base.result, violations=tuple(
        Violation(parameter=names[k % len(names)], kind=kind, index=k % n_targets, time=t, amount=amount)
        for kind, t, amount, k in violations))
    assert missed_visemes(base.problem, result, track) == brute_force_missed(base.problem, result, track)


class CountingTrack(Sequence):
    """A track that counts its look-ups and stops a scan of the whole track per violation."""

    def __init__(self, entries: Sequence[TrackEntry], budget: int) -> None:
        self.entries, self.budget, self.reads = entries, budget, 0

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, i):
        self.reads += 1
        if self.reads > self.budget:
            raise AssertionError(f"more than {self.budget} track look-ups: a scan per violation")
        return self.entries[i]


def test_twenty_thousand_violations_look_up_the_track_a_few_times_each():
    n = 20_000
    rnd = random.Random(5)
    entries = [TrackEntry(0.0, 0.01 * i + 0.005, 0.01 * i, "M", "M", "") for i in range(n)]
    base = relaxed_run()
    result = dataclasses.replace(base.result, violations=tuple(
        Violation("lip_aperture", rnd.choice(["value_bound", "velocity"]), 0, rnd.uniform(0, 0.01 * n), 1.0)
        for _ in range(n)))
    track = CountingTrack(entries, budget=10 * n)
    missed = missed_visemes(base.problem, result, track)
    assert len(missed) > n // 3
    assert all(abs(m.time - entries[m.index].time) < 0.011 for m in missed)


def test_the_command_line_finds_the_missed_visemes_once(tmp_path, monkeypatch, capsys):
    from viseme_editor.cli import main

    src = tmp_path / "fast.csv"
    src.write_text("".join(f"{p.start:.4f},{p.end:.4f},{p.label}\n" for p in fast_phones(120).phones))
    calls = []
    real = pipeline.missed_visemes

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(pipeline, "missed_visemes", counted)
    assert main([str(src), "-o", str(tmp_path / "out.json")]) == 0
    assert "warning: the limits conflict (status relaxed)" in capsys.readouterr().err
    assert len(calls) == 1


# ----------------------------------------------------------------------------- the memory refusal


def test_the_estimate_is_linear_in_frames_times_parameters_with_the_measured_constant():
    assert estimate_solve_memory(1807, 10) == 1807 * 10 * SOLVER_BYTES_PER_FRAME_PARAMETER
    assert estimate_solve_memory(2 * 1807, 10) == 2 * estimate_solve_memory(1807, 10)


def test_a_clip_solved_in_pieces_is_estimated_by_one_piece_plus_a_little_per_frame():
    from solver.pieces import PIECE_THRESHOLD

    hour = 3600 * 60 + 1  # 60 fps
    assert hour > PIECE_THRESHOLD
    need = estimate_solve_memory(hour, 10, fps=60)
    assert need < 2**30  # measured: 436 MB peak for the hour at 60 fps x 10 (tests/benchmarks/long_clip_bench.py)
    assert need < hour * 10 * SOLVER_BYTES_PER_FRAME_PARAMETER / 5
    # linear beyond the piece: each further hour adds the same
    assert estimate_solve_memory(3 * hour, 10, 60) - estimate_solve_memory(2 * hour, 10, 60) == \
        estimate_solve_memory(2 * hour, 10, 60) - need


def test_the_limit_comes_from_the_environment_or_the_available_memory(monkeypatch):
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "64")
    assert memory_limit()[0] == 64 * 2**20
    need = estimate_solve_memory(2000, 10)
    monkeypatch.setenv(MEMORY_LIMIT_ENV, str(need / 2**20))
    check_solve_memory(2000, 10, 30.0)  # exactly at the limit: solved
    with pytest.raises(SolveTooLarge) as caught:
        check_solve_memory(2001, 10, 30.0, "clip.csv")
    message = str(caught.value)
    assert message.startswith("clip.csv: the clip is too long to solve at once") and "\n" not in message
    for part in ("2001 frames x 10 parameters", MEMORY_LIMIT_ENV, "--fps", "split the clip"):
        assert part in message
    monkeypatch.delenv(MEMORY_LIMIT_ENV)
    limit, where = memory_limit()
    assert 0 < limit and "available" in where
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "lots")
    with pytest.raises(pipeline.InputError, match=MEMORY_LIMIT_ENV):
        memory_limit()


def one_line_csv(tmp_path) -> Path:
    path = tmp_path / "day.csv"
    path.write_text(f"0,{DAY:g},AA\n")
    return path


def textgrid_of_a_day(tmp_path) -> Path:
    path = tmp_path / "day.TextGrid"
    path.write_text('File type = "ooTextFile"\nObject class = "TextGrid"\n\n'
                    f'xmin = 0\nxmax = {DAY:g}\ntiers? <exists>\nsize = 1\nitem []:\n'
                    '    item [1]:\n        class = "IntervalTier"\n        name = "phones"\n'
                    f'        xmin = 0\n        xmax = {DAY:g}\n        intervals: size = 3\n'
                    '        intervals [1]:\n            xmin = 0\n            xmax = 1\n            text = ""\n'
                    '        intervals [2]:\n            xmin = 1\n            xmax = 1.2\n            text = "AA1"\n'
                    f'        intervals [3]:\n            xmin = 1.2\n            xmax = {DAY:g}\n'
                    '            text = "M"\n')
    return path


def papagayo_at_1000_fps(tmp_path) -> Path:
    path = tmp_path / "long.pgo"
    last = 80_000_000  # frame 80 million at 1000 fps: 22 h
    path.write_text("lipsync version 1\nsound.wav\n1000\n80000500\n1\nVoice 1\nhello\n1\nhello\n"
                    f"0\n{last + 400}\n2\nhel 0 200 2\n0 E\n100 L\nlo {last} {last + 400} 1\n{last} O\n")
    return path


def run_cli_capped(*args, env_limit_mb: str | None = "2048", address_space_gb: float = 3.0):
    """viseme-solve in a child process that cannot map more than address_space_gb: a solve that
    allocated per frame would die of a MemoryError (exit 4), not print the refusal."""
    def cap() -> None:
        limit = int(address_space_gb * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    env = {k: v for k, v in os.environ.items() if k not in ("VISEME_SOLVE_DEBUG", MEMORY_LIMIT_ENV)}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["OPENBLAS_NUM_THREADS"] = "1"
    if env_limit_mb is not None:
        env[MEMORY_LIMIT_ENV] = env_limit_mb
    return subprocess.run([sys.executable, "-m", "viseme_editor.cli", *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=120, preexec_fn=cap)


@pytest.mark.parametrize("make", [one_line_csv, textgrid_of_a_day, papagayo_at_1000_fps])
def test_viseme_solve_refuses_a_day_long_clip_in_one_line_before_allocating_it(tmp_path, make):
    src = make(tmp_path)
    out = tmp_path / "out.json"
    proc = run_cli_capped(src, "-o", out)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith(f"viseme-solve: error: {src}: the clip is too long to solve at once"), lines[0]
    assert f"{MEMORY_LIMIT_ENV}=2048" in lines[0] and "--fps" in lines[0] and "split the clip" in lines[0]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == [src.name]


def test_a_small_limit_refuses_an_ordinary_clip_and_a_lower_fps_gets_round_it(tmp_path):
    src = ROOT / "resources" / "demo" / "demo_alignment.csv"
    frames_at_30 = pipeline.build(pipeline.run(src).alignment, load_viseme_set(), BuildSettings()).n_frames
    limit_mb = estimate_solve_memory(frames_at_30 - 10, 10) / 2**20
    refused = run_cli_capped(src, env_limit_mb=f"{limit_mb:.3f}")
    assert refused.returncode == 1 and "too long to solve at once" in refused.stderr and refused.stdout == ""
    solved = run_cli_capped(src, "--fps", "24", env_limit_mb=f"{limit_mb:.3f}")
    assert solved.returncode == 0, solved.stderr


def test_the_solve_engine_fails_the_request_with_the_refusal(monkeypatch):
    from viseme_editor.pipeline.document import state_from_alignment
    from viseme_editor.services.solve.engine import FULL, SolveEngine, SolveRequest, Status

    monkeypatch.setenv(MEMORY_LIMIT_ENV, "512")
    state = state_from_alignment(Alignment(phones=(Phone(0.0, DAY, "AA"),)), settings=BuildSettings())
    outcome = SolveEngine().run(SolveRequest(1, state, None, "spacetime", FULL), lambda: False)
    assert outcome.status is Status.FAILED and outcome.result is None
    assert outcome.message.startswith("Cannot solve: the clip is too long to solve at once: 23:59:59 at 30 fps")
    assert f"{MEMORY_LIMIT_ENV}=512" in outcome.message


def test_the_editor_opens_a_day_long_clip_and_shows_the_refusal(qtbot, isolated_settings, prompter, tmp_path,
                                                                monkeypatch):
    from viseme_editor.app import Editor
    from viseme_editor.services.solve.engine import Status

    monkeypatch.setenv(MEMORY_LIMIT_ENV, "1024")  # before the solver process starts
    src = one_line_csv(tmp_path)
    ed = Editor(prompter=prompter, recovery_dir=str(tmp_path / "recovery"), show=False)
    qtbot.addWidget(ed.window)
    ed.window.show()
    try:
        with qtbot.waitSignal(ed.runner.applied, timeout=30000) as applied:
            assert ed.open(str(src))
        outcome = applied.args[0]
        assert outcome.status is Status.FAILED
        assert "too long to solve at once" in outcome.message and "--fps" in outcome.message
        assert "too long to solve at once" in ed.window.solve_label.text()
        assert prompter.errors == []
        assert [k.label for k in ed.document.state.track] == ["AA"]  # the document stays open
    finally:
        ed.document.undo_stack.setClean()
        ed.close()





# ----------------------------------------------------------------------------- editing many keys


def brute_force_shift_bounds(track, indices, end):
    """shift_bounds as first written: each selected key walks over the selected keys next to it."""
    import math

    from viseme_editor.core.track import EDGE, MIN_SPACING

    sel = sorted(set(indices))
    if not sel:
        return 0.0, 0.0
    chosen = set(sel)
    lo, hi = -math.inf, math.inf
    for i in sel:
        t = track[i].time
        j = i - 1
        while j >= 0 and j in chosen:
            j -= 1
        floor = track[j].time + MIN_SPACING if j >= 0 else min(EDGE, t)
        j = i + 1
        while j < len(track) and j in chosen:
            j += 1
        ceil = track[j].time - MIN_SPACING if j < len(track) else end
        lo = max(lo, floor - t)
        hi = min(hi, ceil - t)
    return min(lo, 0.0), max(hi, 0.0)


@settings(max_examples=300, deadline=None)
@given(gaps=st.lists(st.floats(min_value=0.0, max_value=0.5), min_size=1, max_size=30), data=st.data())
def test_shift_bounds_equal_the_brute_force_definition(gaps, data):
    from viseme_editor.core.track import VisemeKey, shift_bounds

    times, t = [], 0.0
    for g in gaps:
        t += g
        times.append(t)
    track = tuple(VisemeKey(time=x, label="AA") for x in times)
    indices = data.draw(st.lists(st.integers(0, len(track) - 1), max_size=len(track)))
    end = times[-1] + data.draw(st.floats(min_value=0.0, max_value=1.0))
    assert shift_bounds(track, indices, end) == brute_force_shift_bounds(track, indices, end)


def test_every_key_of_an_hour_selected_moves_between_the_edge_and_the_end():
    from viseme_editor.core.track import VisemeKey, shift_bounds

    n = 36_000
    keys = CountingTrack([VisemeKey(time=0.1 * i + 0.1, label="AA") for i in range(n)], budget=4 * n)
    lo, hi = shift_bounds(keys, range(n), 0.1 * n + 1.0)
    assert lo == pytest.approx(-0.05) and hi == pytest.approx(1.0)  # EDGE, the end
