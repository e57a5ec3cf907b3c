"""The solve service: typed outcomes, one request in flight, and exports that write the full solve of
the document as it is now (never a drag preview, never an older state's)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QImage

from qt_conftest import *  # noqa: F401,F403 - fixtures
from test_editor_gui import editor, track_pos  # noqa: F401 - the demo editor fixture
from viseme_editor.core import track as tr
from viseme_editor.core.track import DocumentState, VisemeKey
from viseme_editor.io.alignment import read_alignment

DEMO = os.path.join(os.path.dirname(__file__), "..", "resources", "demo")


@pytest.fixture
def solved(qtbot, editor):
    """The demo editor of test_editor_gui with its first solve applied."""
    qtbot.waitUntil(lambda: not editor.runner.busy, timeout=15000)
    return editor


def _press_and_drag(qtbot, ed, i: int, seconds: float, steps: int = 6) -> tuple[QPoint, QPoint]:
    """Press on key i and move right by `seconds`, spaced like a hand (pyqtgraph drops moves closer
    than 10 ms); the button stays down. (start, end) in viewport coordinates."""
    viewport = ed.window.timeline.view.viewport()
    start = track_pos(ed, ed.document.track[i].time)
    end = start + QPoint(int(seconds * (track_pos(ed, 1.0).x() - track_pos(ed, 0.0).x())), 0)
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=start)
    for s in range(1, steps + 1):
        p = start + (end - start) * (s / steps)
        qtbot.wait(12)
        qtbot.mouseMove(viewport, pos=QPoint(int(p.x()), int(p.y())))
    return start, end


def _full_solve_of(doc):
    """What the document's state solves to, built and solved here from scratch."""
    import solver
    from viseme_editor.pipeline.problem import build_document_problem

    return solver.solve(build_document_problem(doc.state, doc.viseme_set, doc.audio_duration))


def test_exports_during_a_drag_write_the_full_solve_of_the_dragged_state(qtbot, solved, tmp_path):
    ed, doc = solved, solved.document
    viewport = ed.window.timeline.view.viewport()
    start_state = doc.state
    start, end = _press_and_drag(qtbot, ed, 10, 0.06)
    qtbot.waitUntil(lambda: ed.solution.result is not None and ed.solution.result.window is not None, timeout=15000)
    assert doc.gesture_active and doc.state != start_state
    preview = ed.solution.result.trajectory.copy()
    names = list(ed.solution.result.parameter_names)
    expected = _full_solve_of(doc)
    from viseme_editor.app import export_curves, export_mouth_sequence

    path = tmp_path / "drag.json"
    assert export_curves(ed, "json", str(path)) == str(path)
    written = json.loads(path.read_text())
    curves = np.array([written["curves"][n] for n in names]).T
    assert curves.shape == expected.trajectory.shape
    assert np.array_equal(curves, np.round(expected.trajectory, 6)), "the export is not the full solve of the state"
    assert not np.array_equal(curves, np.round(preview, 6)), "the export wrote the drag preview"
    # the mouth frames too: those of the full solve, image for image
    from viseme_editor.mouth import MouthTrack
    from viseme_editor.mouth.png_sequence import export_png_sequence

    frames = tmp_path / "frames"
    frames.mkdir()
    n = export_mouth_sequence(ed, str(frames))
    reference = tmp_path / "reference"
    reference.mkdir()
    export_png_sequence(MouthTrack.from_result(expected, keys=list(doc.track)), str(reference), fps=doc.settings.fps)
    got, want = sorted(frames.glob("*.png")), sorted(reference.glob("*.png"))
    assert n == len(got) == len(want) == expected.trajectory.shape[0]
    assert all(QImage(str(a)) == QImage(str(b)) for a, b in zip(got, want))
    assert doc.gesture_active, "the export ended the drag"
    with qtbot.waitSignal(ed.runner.applied, timeout=15000,
                          check_params_cb=lambda o: o.request.id == ed.runner.latest_id and o.mode == "full"):
        qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=end)
    assert ed.solution.result.window is None and ed.runner.full_solve() is ed.runner.last_outcome


def test_an_export_right_after_an_edit_writes_the_new_state_not_the_shown_one(qtbot, solved, tmp_path):
    from viseme_editor.app import export_curves

    ed, doc = solved, solved.document
    shown = ed.solution.result.trajectory.copy()
    assert ed.runner.full_solve() is ed.runner.last_outcome  # the applied full solve is current: no solve
    doc.set_settings(constraint=3.0)  # its solve cannot be applied before the event loop runs
    assert ed.runner.busy and np.array_equal(ed.solution.result.trajectory, shown)
    path = tmp_path / "now.csv"
    assert export_curves(ed, "csv", str(path)) == str(path)
    rows = np.loadtxt(path, delimiter=",", skiprows=1)[:, 2:]
    expected = _full_solve_of(doc).trajectory
    assert np.array_equal(rows, np.round(expected, 6))
    assert not np.array_equal(rows, np.round(shown, 6))


def test_every_outcome_applied_during_a_drag_is_the_latest_request(qtbot, solved):
    ed, doc, runner = solved, solved.document, solved.runner
    viewport = ed.window.timeline.view.viewport()
    applied = []
    runner.applied.connect(lambda o: applied.append((o.mode, o.request.id == runner.latest_id, o.request.state == doc.state)))
    start, end = _press_and_drag(qtbot, ed, 8, 0.05, steps=14)
    qtbot.waitUntil(lambda: any(mode == "window" for mode, _, _ in applied), timeout=15000)
    with qtbot.waitSignal(runner.applied, timeout=15000,
                          check_params_cb=lambda o: o.request.id == runner.latest_id and o.mode == "full"):
        qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=end)
    assert applied and all(latest for _, latest, _ in applied), "a stale outcome was applied"
    assert applied[-1] == ("full", True, True) and not runner.busy
    stats = runner.stats()
    assert stats.engine.deltas >= 1  # previews came over the pipe as differences


def test_engine_outcomes_are_typed():
    from viseme_editor.services.solve.engine import FULL, SolveEngine, SolveOutcome, SolveRequest, Status

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    engine = SolveEngine()
    solved = engine.run(SolveRequest(1, state, 1.786, "spacetime", FULL, overlay="spline"), lambda: False)
    assert isinstance(solved, SolveOutcome) and solved.status is Status.SOLVED and solved.solved
    assert solved.result.status == "optimal" and solved.overlay is not None and solved.pid == os.getpid()
    assert solved.targets.names == tuple(solved.result.parameter_names) and solved.elapsed > 0
    cancelled = engine.run(SolveRequest(2, replace(state, settings=replace(state.settings, constraint=2.0)),
                                        1.786, "spacetime", FULL), lambda: True)
    assert cancelled.status is Status.CANCELLED and cancelled.result is None and not cancelled.solved
    bad = replace(state, track=state.track[:2] + (VisemeKey(0.9, "QQQ"),))
    failed = engine.run(SolveRequest(3, bad, 1.786, "spacetime", FULL), lambda: False)
    assert failed.status is Status.FAILED and failed.message.startswith("Cannot solve") and failed.result is None
    with pytest.raises(Exception):
        solved.status = Status.FAILED  # frozen


def test_the_worker_runs_one_request_and_delivers_its_outcome_on_its_thread(qapp):
    import threading

    from viseme_editor.services.solve.engine import FULL, SolveEngine, SolveRequest, Status
    from viseme_editor.services.solve.worker import SolveWorker

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    got, done = [], threading.Event()
    worker = SolveWorker(SolveEngine, lambda d: (got.append(d), done.set()))
    try:
        worker.submit(SolveRequest(1, state, 1.786, "spacetime", FULL))
        assert done.wait(30)
        (delivery,) = got
        assert delivery.outcome.status is Status.SOLVED and delivery.outcome.request.id == 1
        assert delivery.thread_id != threading.get_ident()
    finally:
        worker.stop()


def test_the_service_below_the_runner_imports_no_qt():
    code = ("import sys; import viseme_editor.services.solve.engine, viseme_editor.services.solve.wire, "
            "viseme_editor.services.solve.process, viseme_editor.services.solve.worker; "
            "print([m for m in sys.modules if m.startswith('PySide6')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
