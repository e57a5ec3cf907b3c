"""The solve runner: off the GUI thread, latest request wins, window solves during a gesture, cache on undo."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

from qt_conftest import *  # noqa: F401,F403 - fixtures
from viseme_editor.io.alignment import read_alignment
from viseme_editor.core import track as tr
from viseme_editor.core.track import DocumentState

DEMO = os.path.join(os.path.dirname(__file__), "..", "resources", "demo")


@pytest.fixture
def setup(qapp):
    from viseme_editor.model.document import Document
    from viseme_editor.model.solution import Solution
    from viseme_editor.services.solve.runner import SolveRunner

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    doc = Document()
    solution = Solution()
    runner = SolveRunner(doc, solution)
    yield doc, solution, runner
    runner.shutdown()


def test_solves_off_the_gui_thread_and_latest_wins(qtbot, setup):
    doc, solution, runner = setup
    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    with qtbot.waitSignal(runner.applied, timeout=10000, check_params_cb=lambda o: o.request.id == runner.latest_id):
        doc.load(DocumentState(track=tr.track_from_alignment(al), words=al.words))
    assert solution.result is not None and solution.result.status == "optimal"
    stats = runner.stats()
    assert stats.thread_ids and threading.get_ident() not in stats.thread_ids
    assert stats.pids and os.getpid() not in stats.pids  # solved in the solver process
    # a burst of edits: only the last one's result is applied
    applied = []
    runner.applied.connect(lambda o: applied.append(o.request.id))
    with qtbot.waitSignal(runner.applied, timeout=10000, check_params_cb=lambda o: o.request.id == runner.latest_id):
        for v in np.linspace(0.2, 1.0, 12):
            doc.set_dominance([3], float(v))
    assert applied[-1] == runner.latest_id
    assert all(i == runner.latest_id for i in applied), "a stale result was applied"
    assert runner.last_outcome.request.state == doc.state  # the applied result is the latest edit


def test_window_solve_during_gesture_then_full(qtbot, setup):
    doc, solution, runner = setup
    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    with qtbot.waitSignal(runner.applied, timeout=10000):
        doc.load(DocumentState(track=tr.track_from_alignment(al), words=al.words))
    base = doc.track
    key = doc.begin_gesture()
    with qtbot.waitSignal(runner.applied, timeout=10000, check_params_cb=lambda o: o.request.id == runner.latest_id):
        doc.move_keys([8], base, 0.03, merge_key=key)
    assert runner.last_outcome.mode == "window"
    assert solution.result.window is not None
    assert runner.stats().engine.deltas >= 1, "the drag's result did not come back as differences"
    with qtbot.waitSignal(runner.applied, timeout=10000, check_params_cb=lambda o: o.request.id == runner.latest_id):
        doc.end_gesture()
    assert runner.last_outcome.mode == "full" and solution.result.window is None


def test_in_process_engine_gives_the_same_curves(qtbot, qapp):
    from viseme_editor.model.document import Document
    from viseme_editor.model.solution import Solution
    from viseme_editor.services.solve.runner import SolveRunner

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    curves = []
    for in_process in (True, False):
        doc, solution = Document(), Solution()
        runner = SolveRunner(doc, solution, in_process=in_process)
        try:
            with qtbot.waitSignal(runner.applied, timeout=15000):
                doc.load(state)
            curves.append(solution.result.trajectory)
            assert (os.getpid() in runner.stats().pids) == in_process
        finally:
            runner.shutdown()
    assert np.array_equal(curves[0], curves[1])


def test_undo_restores_exact_curves_from_cache(qtbot, setup):
    doc, solution, runner = setup
    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    with qtbot.waitSignal(runner.applied, timeout=10000):
        doc.load(DocumentState(track=tr.track_from_alignment(al), words=al.words))
    before = solution.result.trajectory.copy()
    with qtbot.waitSignal(runner.applied, timeout=10000, check_params_cb=lambda o: o.request.id == runner.latest_id):
        doc.set_settings(constraint=3.0)
    assert not np.array_equal(before, solution.result.trajectory)
    doc.undo_stack.undo()  # the cache answers at once, on the GUI thread, exactly
    assert np.array_equal(before, solution.result.trajectory)


def test_a_dead_solver_process_is_replaced(qtbot, setup):
    doc, solution, runner = setup
    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    with qtbot.waitSignal(runner.applied, timeout=15000):
        doc.load(DocumentState(track=tr.track_from_alignment(al), words=al.words))
    old = runner.last_outcome.pid
    os.kill(old, signal.SIGKILL)
    with qtbot.waitSignal(runner.applied, timeout=15000, check_params_cb=lambda o: o.request.id == runner.latest_id):
        doc.set_settings(constraint=2.0)
    if runner.last_outcome.request.id != runner.latest_id or solution.result is None:
        with qtbot.waitSignal(runner.applied, timeout=15000):
            doc.set_settings(constraint=2.5)
    assert runner.last_outcome.pid not in (0, old, os.getpid())  # a new solver process solved it
    assert solution.status.startswith("Spacetime")


def test_process_engine_differences_decode_to_exactly_the_in_process_results():
    """Drag requests travel as state references / key deltas and come back as the changed block of
    the trajectory: decoded, every array equals (bitwise) what the same engine gives in-process."""
    from dataclasses import replace

    from viseme_editor.services.solve.engine import FULL, WINDOW, SolveEngine, SolveRequest
    from viseme_editor.services.solve.process import ProcessEngine
    from viseme_editor.services.solve.wire import _Delta, _Ref, _StateMemory

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    local, child = SolveEngine(), ProcessEngine()
    try:
        req = SolveRequest(1, state, 1.786, "spacetime", FULL)
        expected, got = local.run(req, lambda: False), child.run(req, lambda: False)
        base, base_state = (got.result, got.targets), state
        for rid, dt in enumerate((0.01, 0.025, -0.02, -0.02, 0.004), start=2):
            new = replace(state, track=tr.moved_to(state.track, state.track, [6], dt, 1.786))
            req = SolveRequest(rid, new, 1.786, "spacetime", WINDOW, rid - 1, base_state)
            expected, got = local.run(req, lambda: False), child.run(req, lambda: False, base)
            assert got.mode == expected.mode == WINDOW
            a, b = expected.result, got.result
            assert a.trajectory.tobytes() == b.trajectory.tobytes()
            assert all(x.tobytes() == y.tobytes() for x, y in zip(a.target_violations, b.target_violations))
            assert (a.status, a.iterations, a.window) == (b.status, b.iterations, b.window)
            for x, y in zip(expected.targets.times + expected.targets.means + expected.targets.ranges,
                            got.targets.times + got.targets.means + got.targets.ranges):
                assert x.tobytes() == y.tobytes()
            base, base_state = (got.result, got.targets), new
        assert child.stats().deltas == 5
    finally:
        child.close()
    # the state memory: a remembered state by reference, a dragged one as its changed keys
    memory, far = _StateMemory(), _StateMemory()
    memory.add(1, state)
    far.add(1, state)
    moved = replace(state, track=tr.moved_to(state.track, state.track, [3], 0.01, 1.786))
    assert memory.encode(state) == _Ref(1)
    token = memory.encode(moved)
    assert isinstance(token, _Delta) and [i for i, _ in token.changes] == [3]
    assert far.decode(token) == moved and far.decode(_Ref(1)) is state


def test_focus_cuts_wide_preview_regions_to_the_screen_and_leaves_narrow_ones():
    from types import SimpleNamespace

    from viseme_editor.services.solve.engine import _focused

    problem = SimpleNamespace(duration=10.0, parameter_names=("a", "b"))
    assert _focused((["a"], 2.0, 2.1), None, problem) == (["a"], 2.0, 2.1)  # no focus: as it was
    assert _focused((["a"], 2.0, 2.1), (1.0, 3.0), problem) == (["a"], 2.0, 2.1)  # inside the screen
    assert _focused((["a"], 0.5, 8.0), (1.0, 3.0), problem) == (["a"], 1.0, 3.0)  # reaches beyond: cut
    assert _focused((["a"], 5.0, 6.0), (1.0, 3.0), problem) == (["a"], 5.0, 6.0)  # off screen: kept
    assert _focused(None, (1.0, 3.0), problem) == (["a", "b"], 1.0, 3.0)  # limits changed: the screen
    assert _focused(None, (-2.0, 30.0), problem) == (["a", "b"], 0.0, 10.0)  # clipped to the clip
    assert _focused(([], 0.0, 0.0), (1.0, 3.0), problem) == ([], 0.0, 0.0)  # nothing changed
