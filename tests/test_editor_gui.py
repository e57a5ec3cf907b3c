"""The editor on real widgets with real mouse and key events (pytest-qt, offscreen)."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt

from qt_conftest import *  # noqa: F401,F403 - fixtures

DEMO = os.path.join(os.path.dirname(__file__), "..", "resources", "demo")


@pytest.fixture
def editor(qtbot, isolated_settings, prompter, tmp_path):
    from viseme_editor.app import Editor

    ed = Editor(prompter=prompter, recovery_dir=str(tmp_path / "recovery"), show=False)
    qtbot.addWidget(ed.window)
    ed.window.resize(1300, 900)
    ed.window.show()
    qtbot.waitExposed(ed.window)
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        assert ed.open(None)
    qtbot.wait(150)  # let the views apply their new range
    # these tests measure drags and inserts to the pixel: snap to frames (on by default, see
    # test_animator_workflow.py) off, and the undo history as the open left it
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):  # the edit's solve, before the test's own
        ed.view_state.set_snap_to_frames(False)
    ed.document.undo_stack.clear()
    yield ed
    ed.document.undo_stack.setClean()
    ed.close()


def wait_latest(qtbot, ed, mode=None, timeout=15000):
    def ok(outcome):
        return outcome.request.id == ed.runner.latest_id and (mode is None or outcome.request.mode == mode)
    return qtbot.waitSignal(ed.runner.applied, timeout=timeout, check_params_cb=ok)


def track_pos(ed, t: float) -> QPoint:
    tl = ed.window.timeline
    scene = tl.track_plot.vb.mapViewToScene(QPointF(t, 0.5))
    return tl.view.mapFromScene(scene)


def x_per_second(ed) -> float:
    return track_pos(ed, 1.0).x() - track_pos(ed, 0.0).x()


def double_click(qtbot, widget, pos: QPoint) -> None:
    """What a real double click delivers: press, release, double-click (no second press), release."""
    from PySide6.QtGui import QMouseEvent
    from PySide6.QtWidgets import QApplication

    qtbot.mouseClick(widget, Qt.MouseButton.LeftButton, pos=pos)
    local = QPointF(pos)
    glob = QPointF(widget.mapToGlobal(pos))
    ev = QMouseEvent(QMouseEvent.Type.MouseButtonDblClick, local, local, glob, Qt.MouseButton.LeftButton,
                     Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier)
    QApplication.sendEvent(widget, ev)
    qtbot.mouseRelease(widget, Qt.MouseButton.LeftButton, pos=pos)


def drag(qtbot, widget, start: QPoint, end: QPoint, steps: int = 8, hold=None) -> None:
    """hold: a condition to wait for (up to 15 s) before the button is released."""
    # pyqtgraph drops mouse moves closer than 10 ms (mouseRateLimit): space them like a real hand
    qtbot.mousePress(widget, Qt.MouseButton.LeftButton, pos=start)
    for s in range(1, steps + 1):
        p = start + (end - start) * (s / steps)
        qtbot.wait(12)
        qtbot.mouseMove(widget, pos=QPoint(int(p.x()), int(p.y())))
    if hold is not None:
        qtbot.waitUntil(hold, timeout=15000)
    qtbot.mouseRelease(widget, Qt.MouseButton.LeftButton, pos=end)


def test_opens_demo_with_title_and_curves(editor):
    assert "Viseme Editor" in editor.window.windowTitle() and "demo" in editor.window.windowTitle()
    assert len(editor.document.track) == 17 and editor.document.audio is not None
    r = editor.solution.result
    assert r is not None and r.status == "optimal"
    plot = editor.window.timeline.param_plots["jaw_open"]
    x, y = plot.curve.getOriginalDataset()
    assert len(y) == r.trajectory.shape[0] and np.allclose(y, r.curve("jaw_open"))
    assert editor.window.timeline.waveform.painted > 0
    assert editor.runner.stats().thread_ids and threading.get_ident() not in editor.runner.stats().thread_ids


def test_drag_viseme_changes_curve_locally_and_undo_restores_exactly(qtbot, editor):
    ed = editor
    doc = ed.document
    i = 10  # T of "not"
    t0 = doc.track[i].time
    before_state = doc.state
    before = ed.solution.result.trajectory.copy()
    fps = ed.solution.result.fps
    start = track_pos(ed, t0)
    end = start + QPoint(int(0.06 * x_per_second(ed)), 0)
    viewport = ed.window.timeline.view.viewport()
    modes = []
    ed.runner.applied.connect(lambda o: modes.append(o.mode))
    with wait_latest(qtbot, ed, mode="full"):
        # the mouse stays down until a preview arrived (on a loaded machine the first window solve
        # can take longer than the whole gesture)
        drag(qtbot, viewport, start, end, hold=lambda: "window" in modes)
    assert "window" in modes, f"no window solve ran during the drag: {modes}"
    t1 = doc.track[i].time
    assert t1 == pytest.approx(t0 + 0.06, abs=0.01)
    assert doc.track[i - 1].time == before_state.track[i - 1].time  # neighbours stay
    after = ed.solution.result.trajectory
    times = np.arange(after.shape[0]) / fps
    diff = np.abs(after - before).max(axis=1)
    near = np.abs(times - 0.5 * (t0 + t1)) < 0.15
    far = np.abs(times - 0.5 * (t0 + t1)) > 0.6
    assert diff[near].max() > 0.02, "the curve did not change near the dragged viseme"
    assert diff[far].max() < 0.1 * diff[near].max(), "the curve changed far from the edit"
    assert doc.undo_stack.count() == 1, "one drag must be one undo step"
    # the plot shows the new curve
    _, y = ed.window.timeline.param_plots["lip_aperture"].curve.getOriginalDataset()
    assert np.allclose(y, ed.solution.result.curve("lip_aperture"))
    doc.undo_stack.undo()
    assert doc.state == before_state
    assert np.array_equal(ed.solution.result.trajectory, before)
    _, y = ed.window.timeline.param_plots["jaw_open"].curve.getOriginalDataset()
    assert np.array_equal(y, before[:, ed.solution.result.parameter_names.index("jaw_open")])


def _plots_show_the_solution(ed, names) -> None:
    """Each plot's curve and targets are bitwise those of the applied solution (as a fresh full
    redraw would draw them)."""
    tl, r, tg = ed.window.timeline, ed.solution.result, ed.solution.targets
    n = len(ed.document.track)
    for name in names:
        plot = tl.param_plots[name]
        x, y = plot.curve.getOriginalDataset()
        assert np.array_equal(y, r.curve(name)) and np.array_equal(x, r.times), name
        times, means, ranges = tg.of(name)
        assert np.array_equal(plot.targets.times, times[:n]) and np.array_equal(plot.targets.means, means[:n])
        assert np.array_equal(plot.targets.ranges, ranges[:n]), name


def test_partial_updates_during_a_drag_give_the_full_redraw(qtbot, editor):
    """During a drag only changed curves are set and only plots on screen; curves are drafts (1 px),
    clipped to the view. After the drag, after undo and after scrolling, every plot shows exactly
    the solution, as a redraw of everything would."""
    ed = editor
    doc, tl = ed.document, ed.window.timeline
    names = list(doc.viseme_set.parameter_names)
    tl.set_visible_parameters(names)
    qtbot.wait(100)
    scroll = ed.window.centralWidget()
    scroll.verticalScrollBar().setValue(0)
    qtbot.wait(50)
    on, off = [n for n in names if tl.on_screen(n)], [n for n in names if not tl.on_screen(n)]
    assert on and off, "the test needs plots on and off screen"
    x0, x1 = 0.6, 1.2
    tl.wave_plot.setXRange(x0, x1, padding=0)
    qtbot.wait(50)
    painted = tl.param_plots[on[0]].curve.curve.getData()[0]
    assert len(painted) < 0.5 * ed.solution.result.trajectory.shape[0], "the curve is not clipped to the view"
    before = ed.solution.result.trajectory.copy()
    changes = {n: tl.param_plots[n].curve_changes for n in names}
    i = min(range(len(doc.track)), key=lambda j: abs(doc.track[j].time - 0.9))
    start = track_pos(ed, doc.track[i].time)
    drafts = []
    ed.runner.applied.connect(lambda o: drafts.append(tl.param_plots[on[0]].draft))
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, tl.view.viewport(), start, start + QPoint(int(0.03 * x_per_second(ed)), 0))
    assert True in drafts, "no draft curve during the drag"
    assert not any(tl.param_plots[n].draft for n in names), "the draft pen outlived the drag"
    assert all(tl.param_plots[n].curve_changes == changes[n] for n in off), "an off-screen plot was redrawn"
    _plots_show_the_solution(ed, on)
    assert not np.array_equal(ed.solution.result.trajectory, before)
    doc.undo_stack.undo()
    qtbot.waitUntil(lambda: np.array_equal(ed.solution.result.trajectory, before), timeout=15000)
    _plots_show_the_solution(ed, on)
    doc.undo_stack.redo()
    qtbot.waitUntil(lambda: not ed.runner.busy, timeout=15000)
    scroll.verticalScrollBar().setValue(scroll.verticalScrollBar().maximum())
    qtbot.wait(50)
    now_on = [n for n in off if tl.on_screen(n)]
    assert now_on, "scrolling brought no plot into view"
    _plots_show_the_solution(ed, now_on)
    scroll.verticalScrollBar().setValue(0)
    ed.window.resize(1300, 2000)  # everything on screen
    qtbot.wait(100)
    _plots_show_the_solution(ed, [n for n in names if tl.on_screen(n)])


def test_drag_is_bounded_by_neighbours(qtbot, editor):
    ed = editor
    doc = ed.document
    i = 8
    nxt = doc.track[i + 1].time
    start = track_pos(ed, doc.track[i].time)
    end = start + QPoint(int(0.5 * x_per_second(ed)), 0)
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, ed.window.timeline.view.viewport(), start, end)
    assert doc.track[i].time < nxt
    assert [k.time for k in doc.track] == sorted(k.time for k in doc.track)


def test_click_select_nudge_delete_and_insert(qtbot, editor):
    ed = editor
    doc, sel = ed.document, ed.selection
    viewport = ed.window.timeline.view.viewport()
    t = doc.track[5].time
    qtbot.mouseClick(viewport, Qt.MouseButton.LeftButton, pos=track_pos(ed, t))
    assert sel.indices == (5,)
    qtbot.mouseClick(viewport, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier,
                     pos=track_pos(ed, doc.track[6].time))
    assert sel.indices == (5, 6)
    ed.window.timeline.view.setFocus()
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Right)
    assert doc.track[5].time == pytest.approx(t + 1 / doc.settings.fps)
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Delete)
    assert len(doc.track) == 15
    # double-click on an empty spot inserts a viseme there (its label asked for: answered here)
    ed.prompter.answer("item", "AA")
    empty = 0.5 * (doc.track[0].time + doc.track[1].time)
    double_click(qtbot, viewport, track_pos(ed, empty))
    assert len(doc.track) == 16 and sel.indices == (1,)
    assert doc.track[1].time == pytest.approx(empty, abs=0.01)
    for _ in range(3):
        doc.undo_stack.undo()
    assert len(doc.track) == 17 and doc.track[5].time == t


def test_selection_follows_its_keys_through_delete_insert_and_undo(qtbot, editor):
    """Found by a user-level review: the selection was a list of positions, so after Delete the
    next key was selected (and the next Delete removed it), and undoing an insert moved the
    selection onto a neighbour."""
    ed = editor
    doc, sel = ed.document, ed.selection
    view, viewport = ed.window.timeline.view, ed.window.timeline.view.viewport()
    labels = [k.label for k in doc.track]
    b = labels.index("B")
    qtbot.mouseClick(viewport, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[b].time))
    assert sel.indices == (b,)
    view.setFocus()
    qtbot.keyClick(view, Qt.Key.Key_Delete)
    assert "B" not in [k.label for k in doc.track] and sel.indices == ()
    qtbot.keyClick(view, Qt.Key.Key_Delete)  # nothing selected: nothing more goes
    assert len(doc.track) == len(labels) - 1
    doc.undo_stack.undo()
    # insert early in the track, select a later key, undo the insert: the same key stays selected
    ed.prompter.answer("item", "AA")  # the new viseme's label, asked for
    empty = 0.5 * (doc.track[0].time + doc.track[1].time)
    double_click(qtbot, viewport, track_pos(ed, empty))
    assert len(doc.track) == len(labels) + 1
    ao = [k.label for k in doc.track].index("AO1")
    qtbot.mouseClick(viewport, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[ao].time))
    picked = doc.track[ao]
    assert sel.indices == (ao,)
    doc.undo_stack.undo()
    assert [doc.track[i] for i in sel.indices] == [picked]
    assert "AO1" in ed.window.inspector.summary.text()
    view.setFocus()
    qtbot.keyClick(view, Qt.Key.Key_Delete)
    assert [k.label for k in doc.track] == [lb for lb in labels if lb != "AO1"]


def test_relabel_from_the_inspector(qtbot, editor):
    ed = editor
    ed.selection.set([3])
    combo = ed.window.inspector.label_combo
    combo.lineEdit().selectAll()
    qtbot.keyClicks(combo.lineEdit(), "UW")
    qtbot.keyClick(combo.lineEdit(), Qt.Key.Key_Return)
    assert ed.document.track[3].label == "UW"
    combo.lineEdit().selectAll()
    qtbot.keyClicks(combo.lineEdit(), "XYZ")
    qtbot.keyClick(combo.lineEdit(), Qt.Key.Key_Return)
    assert ed.document.track[3].label == "UW" and ed.prompter.errors
    assert "'XYZ' is not an arpabet label" in str(ed.prompter.errors[-1])
    ed.selection.set([])
    assert combo.currentText() == "" and not combo.isEnabled()  # nothing selected shows no label


def test_typing_a_phoneme_on_the_track_relabels(qtbot, editor):
    """Click a viseme, type: the Relabel dialog opens with the typed letter, and its answer (the
    animator completes the phoneme) relabels the selection in one undo step. Letters with Ctrl, or
    with nothing selected, do nothing."""
    ed = editor
    doc, sel, prompter = ed.document, ed.selection, ed.prompter
    viewport, view = ed.window.timeline.view.viewport(), ed.window.timeline.view
    qtbot.mouseClick(viewport, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[4].time))
    assert sel.indices == (4,)
    before, steps = doc.track[4].label, doc.undo_stack.count()
    prompter.answer("item", "OW1")
    view.setFocus()
    qtbot.keyClick(view, Qt.Key.Key_O, Qt.KeyboardModifier.ShiftModifier)
    assert prompter.items == [("Relabel", "O")]
    assert doc.track[4].label == "OW1" != before
    assert doc.undo_stack.count() == steps + 1
    qtbot.keyClick(view, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)  # select all, not a label
    assert len(prompter.items) == 1
    sel.set([])
    qtbot.keyClick(view, Qt.Key.Key_M)
    assert len(prompter.items) == 1 and doc.track[4].label == "OW1"


def _slider_drag(qtbot, slider, fractions) -> None:
    def pos(f):
        return QPoint(int(8 + f * (slider.width() - 16)), slider.height() // 2)
    handle = pos((slider.value() - slider.minimum()) / (slider.maximum() - slider.minimum()))
    qtbot.mousePress(slider, Qt.MouseButton.LeftButton, pos=handle)
    for f in fractions:
        qtbot.wait(12)
        qtbot.mouseMove(slider, pos=pos(f))
    qtbot.mouseRelease(slider, Qt.MouseButton.LeftButton, pos=pos(fractions[-1]))


def test_slider_gesture_is_one_undo_step(qtbot, editor):
    ed = editor
    doc = ed.document
    ed.window.inspector_dock.raise_()
    ed.selection.set([6])
    slider = ed.window.inspector.dominance
    before = doc.state
    with wait_latest(qtbot, ed, mode="full"):
        _slider_drag(qtbot, slider, [0.4, 0.3, 0.2, 0.15, 0.1])
    assert doc.track[6].dominance < 0.5
    assert doc.undo_stack.count() == 1
    doc.undo_stack.undo()
    assert doc.state == before
    # the global constraint slider too
    slider = ed.window.inspector.constraint
    with wait_latest(qtbot, ed, mode="full"):
        _slider_drag(qtbot, slider, [0.6, 0.7, 0.8, 0.9])
    assert doc.settings.constraint > 2
    assert doc.undo_stack.count() == 1  # the undone step was replaced by this one gesture


def test_constraint_slider_previews_only_the_range_on_screen(qtbot, editor):
    """A global slider changes the whole clip: while it moves, previews solve what is on screen; the
    full solve at release does the rest."""
    from viseme_editor.core.audio import Audio
    from viseme_editor.core.track import DocumentState, SolveSettings, VisemeKey

    ed = editor
    doc = ed.document
    rng = np.random.default_rng(3)
    labels = ["AA", "M", "IY", "F", "UW", "S", "OW", "P", "EH", "L"]
    keys = [VisemeKey(0.15, "sil")] + [VisemeKey(round(0.3 + 0.1 * k, 4), labels[k % len(labels)])
                                        for k in range(95)] + [VisemeKey(9.85, "sil")]
    audio = Audio((rng.standard_normal((10 * 22050, 1)) * 0.1).astype(np.float32), 22050)
    with wait_latest(qtbot, ed, mode="full", timeout=30000):
        doc.load(DocumentState(track=tuple(keys), settings=SolveSettings(fps=60.0)), audio=audio, name="ten")
    before = ed.solution.result.trajectory.copy()
    ed.window.timeline.wave_plot.setXRange(1.0, 3.0, padding=0)
    qtbot.wait(50)
    ed.window.inspector_dock.raise_()
    slider = ed.window.inspector.constraint
    outcomes = []
    ed.runner.applied.connect(outcomes.append)
    handle = QPoint(int(8 + (slider.value() - slider.minimum()) / (slider.maximum() - slider.minimum())
                        * (slider.width() - 16)), slider.height() // 2)
    qtbot.mousePress(slider, Qt.MouseButton.LeftButton, pos=handle)
    with wait_latest(qtbot, ed, mode="window", timeout=30000):
        for dx in (10, 20, 30):
            qtbot.wait(12)
            qtbot.mouseMove(slider, pos=handle + QPoint(dx, 0))
    preview = outcomes[-1]
    assert preview.mode == "window" and preview.request.focus == pytest.approx((1.0, 3.0), abs=0.02)
    times = np.arange(before.shape[0]) / 60.0
    moved = np.abs(ed.solution.result.trajectory - before).max(axis=1)
    assert moved[(times > 1.5) & (times < 2.5)].max() > 1e-3, "the preview did not change what is on screen"
    assert moved[times > 4.5].max() == 0.0, "the preview solved far off screen"
    with wait_latest(qtbot, ed, mode="full", timeout=30000):
        qtbot.mouseRelease(slider, Qt.MouseButton.LeftButton, pos=handle + QPoint(30, 0))
    moved = np.abs(ed.solution.result.trajectory - before).max(axis=1)
    assert moved[times > 4.5].max() > 1e-3, "the full solve at release did not cover the whole clip"
    assert doc.undo_stack.count() == 1


def test_keyboard_steps_on_a_slider_are_one_undo_step_until_it_loses_focus(qtbot, editor):
    ed = editor
    doc = ed.document
    ed.window.inspector_dock.raise_()
    ed.selection.set([6])
    slider = ed.window.inspector.dominance
    slider.setFocus()
    before = doc.state
    for _ in range(6):
        qtbot.keyClick(slider, Qt.Key.Key_Right)
    assert doc.track[6].dominance > before.track[6].dominance
    assert doc.undo_stack.count() == 1
    ed.window.timeline.view.setFocus()  # focus leaves: the next steps are a new undo step
    slider.setFocus()
    qtbot.keyClick(slider, Qt.Key.Key_Left)
    assert doc.undo_stack.count() == 2
    doc.undo_stack.undo()
    doc.undo_stack.undo()
    assert doc.state == before


def test_relaxed_visemes_are_marked(qtbot, editor):
    ed = editor
    doc = ed.document
    # a very tight constraint cannot reach the targets' ranges: the solver relaxes them
    with wait_latest(qtbot, ed, mode="full"):
        doc.set_sigma_scale(range(len(doc.track)), 0.05)
        doc.set_settings(constraint=16.0)
    assert ed.solution.result.status == "relaxed"
    track, relaxed = ed.window.timeline.track, ed.solution.relaxed_keys
    assert relaxed, "no viseme marked relaxed"
    i = next(iter(relaxed))
    assert track.color_of(i).name() == "#e65a00"
    assert "missed by" in track.tooltip_of(i)
    plot = ed.window.timeline.param_plots[relaxed[i][0][0]] if relaxed[i][0][0] in \
        ed.window.timeline.param_plots else None
    if plot is not None:
        assert plot.targets.relaxed[i]


def test_model_switch_and_overlay(qtbot, editor):
    ed = editor
    with wait_latest(qtbot, ed, mode="full"):
        ed.document.set_settings(model="cohen_massaro", overlay="spacetime")
    assert ed.solution.result.message != "" and ed.solution.overlay is not None
    # a baseline solves nothing: its status says it computed curves (and what it misses), not "optimal"
    assert ed.solution.status.startswith("Cohen-Massaro curves in ") and "optimal" not in ed.solution.status
    _, y = ed.window.timeline.param_plots["jaw_open"].overlay.getOriginalDataset()
    assert y is not None and np.allclose(y, ed.solution.overlay.curve("jaw_open"))


def test_overlay_is_faded_while_a_drag_streams_and_resolved_at_its_end(qtbot, editor):
    from viseme_editor.widgets.timeline import OVERLAY_STALE_ALPHA

    ed = editor
    doc = ed.document
    with wait_latest(qtbot, ed, mode="full"):
        doc.set_settings(overlay="spline")
    plot = ed.window.timeline.param_plots["lip_aperture"]
    j = ed.solution.overlay.parameter_names.index("lip_aperture")
    old_overlay = ed.solution.overlay.trajectory[:, j].copy()
    assert plot.overlay.opts["pen"].color().alpha() == 255
    i = 10
    start = track_pos(ed, doc.track[i].time)
    viewport = ed.window.timeline.view.viewport()
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=start)
    with wait_latest(qtbot, ed, mode="window"):
        for s in range(1, 5):
            qtbot.wait(12)
            qtbot.mouseMove(viewport, pos=start + QPoint(int(0.015 * s * x_per_second(ed)), 0))
    # mid-drag: the curve follows, the overlay (not re-solved for previews) is the old one, faded
    assert plot.overlay.opts["pen"].color().alpha() == OVERLAY_STALE_ALPHA
    _, y = plot.overlay.getOriginalDataset()
    assert np.array_equal(y, old_overlay)
    with wait_latest(qtbot, ed, mode="full"):
        qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=start + QPoint(int(0.06 * x_per_second(ed)), 0))
    assert plot.overlay.opts["pen"].color().alpha() == 255
    _, y = plot.overlay.getOriginalDataset()
    assert np.array_equal(y, ed.solution.overlay.trajectory[:, j])
    assert np.abs(y - old_overlay).max() > 0.01, "the overlay was not solved again for the moved viseme"


@pytest.mark.parametrize("name, content", [
    ("broken.vproj", b'{"format": "viseme-editor-project", "version": 1, "track": [{"time": -1, "label": "M"}]}'),
    ("garbage.wav", b"RIFF\x00\x00\x00\x00WAVEjunk"),
    ("empty.TextGrid", b""),
    ("bad.csv", b"start,end,phoneme\n0.1,0.0,M\n"),
    ("unknown.csv", b"start,end,phoneme\n0.1,0.2,QQQ\n"),
    ("binary.lab", bytes(range(256)) * 4),
])
def test_bad_files_leave_the_document_untouched(qtbot, editor, tmp_path, name, content):
    ed = editor
    doc = ed.document
    ed.selection.set([2])
    ed.document.set_dominance([2], 0.4)
    before, audio, title = doc.state, doc.audio, ed.window.windowTitle()
    path = tmp_path / name
    path.write_bytes(content)
    ed.prompter.answer("open_path", None)
    assert not ed.session.open_path(str(path))
    assert ed.prompter.errors, "no message box"
    title_, text = ed.prompter.errors[-1]
    assert name in text
    assert doc.state == before and doc.audio is audio and ed.window.windowTitle() == title
    assert doc.undo_stack.count() == 1


def test_bad_custom_viseme_set_leaves_document(qtbot, editor, tmp_path):
    ed = editor
    path = tmp_path / "set.json"
    path.write_text('{"schema_version": 1, "name": "x", "visemes": {}}')
    before = ed.document.state
    ed.prompter.answer("open_path", str(path))
    combo = ed.window.inspector.viseme_set
    combo.activated.emit(1)
    assert ed.prompter.errors and "set.json" in ed.prompter.errors[-1][1]
    assert ed.document.state == before


def test_save_open_round_trip_recent_and_close_prompt(qtbot, editor, tmp_path):
    ed = editor
    doc = ed.document
    doc.set_dominance([4], 0.3)
    assert doc.dirty and "*" in ed.window.windowTitle()
    path = tmp_path / "take.vproj"
    ed.prompter.answer("save_path", str(path))
    assert ed.session.save()
    assert not doc.dirty and "take" in ed.window.windowTitle()
    assert ed.session.recent_files()[0] == str(path)
    # a second take.vproj elsewhere: Open Recent tells them apart by their folders
    other = tmp_path / "elsewhere" / "take.vproj"
    other.parent.mkdir()
    ed.prompter.answer("save_path", str(other))
    assert ed.session.save_as()
    shown = [a.text() for a in ed.window.recent_menu.actions()[:2]]
    assert shown == [f"take.vproj  ({other.parent})", f"take.vproj  ({tmp_path})"]
    assert ed.window.recent_menu.toolTipsVisible()
    state = doc.state
    doc.set_dominance([4], 0.9)
    ed.prompter.answer("save_discard_cancel", "cancel")
    ed.window.close()
    assert ed.window.isVisible(), "cancel must keep the window open"
    ed.prompter.answer("save_discard_cancel", "discard")
    assert ed.session.open_with_prompt(str(path))
    assert doc.state == state and doc.audio is not None


def test_drop_a_file_opens_it(qtbot, editor, tmp_path):
    from PySide6.QtCore import QMimeData, QUrl
    from PySide6.QtGui import QDropEvent

    src = os.path.join(os.path.dirname(__file__), "data", "alignments", "simple_my_name_is_not_baldy.csv")
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(src)])
    ed = editor
    ed.prompter.answer("open_path", None)  # no audio for it
    ev = QDropEvent(QPointF(100, 100), Qt.DropAction.CopyAction, mime, Qt.MouseButton.NoButton,
                    Qt.KeyboardModifier.NoModifier)
    ed.window.dropEvent(ev)
    assert ed.document.name == "simple_my_name_is_not_baldy" and ed.document.audio is None


def test_recovery_after_a_simulated_crash(qtbot, isolated_settings, tmp_path):
    from viseme_editor.app import Editor
    from qt_conftest import RecordingPrompter

    rec = str(tmp_path / "recovery")
    first = Editor(prompter=RecordingPrompter(), recovery_dir=rec, autosave_ms=50, show=False)
    qtbot.addWidget(first.window)
    with qtbot.waitSignal(first.runner.applied, timeout=15000):
        first.open(None)
    with qtbot.waitSignal(first.autosaver.saved, timeout=5000):
        first.document.set_dominance([3], 0.25)
        first.document.relabel([5], "AA")
    edited = first.document.state
    # crash: no clean close, the recovery file stays; only the worker thread is stopped
    first.autosaver.stop()
    first.runner.shutdown()
    assert os.listdir(rec)

    p2 = RecordingPrompter()
    p2.answer("choose_recovery", (0, False))  # recover the first (the only) file offered
    second = Editor(prompter=p2, recovery_dir=rec, show=False)
    qtbot.addWidget(second.window)
    with qtbot.waitSignal(second.runner.applied, timeout=15000):
        assert second.open(None)
    assert second.document.state == edited
    assert second.document.dirty and second.document.audio is not None
    second.document.undo_stack.setClean()
    second.close()
    assert not [f for f in os.listdir(rec) if f.endswith(".vproj")]


def _wheel(widget, pos: QPoint, ctrl: bool) -> None:
    from PySide6.QtGui import QWheelEvent
    from PySide6.QtWidgets import QApplication

    mods = Qt.KeyboardModifier.ControlModifier if ctrl else Qt.KeyboardModifier.NoModifier
    ev = QWheelEvent(QPointF(pos), QPointF(widget.mapToGlobal(pos)), QPoint(0, 0), QPoint(0, 240),
                     Qt.MouseButton.NoButton, mods, Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(widget, ev)


def test_ctrl_wheel_zooms_time_plain_wheel_does_not(qtbot, editor):
    ed = editor
    vp = ed.window.timeline.view.viewport()
    vb = ed.window.timeline.wave_plot.vb
    before = vb.viewRange()[0]
    _wheel(vp, track_pos(ed, 0.8), ctrl=False)
    qtbot.wait(20)
    assert vb.viewRange()[0] == before
    _wheel(vp, track_pos(ed, 0.8), ctrl=True)
    qtbot.wait(20)
    after = vb.viewRange()[0]
    assert after[1] - after[0] < before[1] - before[0]
    # every time plot follows (one shared x axis)
    for plot in ed.window.timeline.param_plots.values():
        assert plot.plot.vb.viewRange()[0] == pytest.approx(after)


def test_open_audio_offers_transcript_and_aligns_in_background(qtbot, editor):
    ed = editor
    ed.prompter.answer("text", "my name is not baldy")
    with qtbot.waitSignal(ed.session.alignment_finished, timeout=60000) as blocker:
        assert ed.session.open_audio(os.path.join(DEMO, "demo.wav"))
        assert len(ed.document.track) == 0  # the window is usable while the aligner runs
    assert blocker.args == [True]
    ed.session.wait_alignment()
    labels = [k.label for k in ed.document.track]
    assert "B" in labels and "M" in labels
    assert ed.document.undo_stack.count() == 1  # the alignment is one undo step
    # re-running it on an edited track asks first; "no" keeps the edits
    ed.document.set_dominance([2], 0.2)
    edited = ed.document.state
    ed.prompter.answer("yes_no", False)
    assert not ed.session.auto_align("my name is not baldy")
    assert ed.document.state == edited


def test_build_editor_plugs_in_player_and_preview(qtbot, isolated_settings, tmp_path):
    from viseme_editor.app import build_editor
    from qt_conftest import RecordingPrompter

    ed = build_editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path), show=False)
    qtbot.addWidget(ed.window)
    try:
        ed.window.show()
        with qtbot.waitSignal(ed.runner.applied, timeout=15000):
            ed.open(None)
        assert ed.window.preview_dock.widget() is ed.preview and ed.preview.track is not None
        ed.playhead.set_time(0.5)
        qtbot.waitUntil(lambda: abs(ed.preview.pose_time - 0.5) < 1e-6 or ed.preview.pose_time != ed.preview.pose_time,
                        timeout=2000)
        ed.window.play_toggled.emit()  # Space
        assert ed.player.is_playing
        ed.window.play_toggled.emit()
        assert not ed.player.is_playing
    finally:
        ed.document.undo_stack.setClean()
        ed.close()


def test_shift_drag_selects_a_range_and_dragging_moves_all_selected(qtbot, editor):
    ed = editor
    doc, sel = ed.document, ed.selection
    vp = ed.window.timeline.view.viewport()
    a = 0.5 * (doc.track[3].time + doc.track[4].time)
    b = 0.5 * (doc.track[6].time + doc.track[7].time)
    start, end = track_pos(ed, a), track_pos(ed, b)
    from PySide6.QtGui import QMouseEvent
    from PySide6.QtWidgets import QApplication

    shift = Qt.KeyboardModifier.ShiftModifier
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, shift, pos=start)
    for s in range(1, 9):
        p = QPointF(start + (end - start) * (s / 8))
        qtbot.wait(12)
        # QTest's mouseMove has no modifiers: send the move a hand holding Shift sends
        QApplication.sendEvent(vp, QMouseEvent(QMouseEvent.Type.MouseMove, p, p, QPointF(vp.mapToGlobal(p.toPoint())),
                                               Qt.MouseButton.NoButton, Qt.MouseButton.LeftButton, shift))
    qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier, pos=end)
    assert sel.indices == (4, 5, 6)
    before = [k.time for k in doc.track]
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, track_pos(ed, doc.track[5].time), track_pos(ed, doc.track[5].time) + QPoint(-12, 0))
    moved = [doc.track[i].time - before[i] for i in range(len(before))]
    assert moved[4] < 0 and moved[4] == pytest.approx(moved[5]) == pytest.approx(moved[6])
    assert moved[3] == 0 and moved[7] == 0
    assert doc.undo_stack.count() == 1


def test_snap_to_frames_covers_insert_at_playhead_and_arrow_nudges(qtbot, editor):
    ed = editor
    doc, sel = ed.document, ed.selection
    fps = doc.settings.fps
    ed.view_state.set_snap_to_frames(False)  # on by default: start from off
    ed.prompter.answer("item", "AA", "AA")  # the two inserts' labels, asked for
    ed.window.snap_action.trigger()
    assert ed.view_state.snap_to_frames
    ed.playhead.set_time(1.75 + 0.4 / fps)  # between frames, in the empty tail
    ed.window.insert_at_playhead()
    (i,) = sel.indices
    assert doc.track[i].time * fps == pytest.approx(round(doc.track[i].time * fps), abs=1e-9)
    # an off-grid key (inserted with snap off), nudged with the arrow key while snap is on
    ed.window.snap_action.trigger()
    ed.playhead.set_time(1.75 + 4.3 / fps)
    ed.window.insert_at_playhead()
    (j,) = sel.indices
    t = doc.track[j].time
    ed.window.snap_action.trigger()
    view = ed.window.timeline.view
    view.setFocus()
    qtbot.keyClick(view, Qt.Key.Key_Right)
    assert doc.track[j].time * fps == pytest.approx(int(t * fps) + 1, abs=1e-9)


def test_spare_height_goes_to_the_curves_not_to_the_words_row(qtbot, editor):
    """With one parameter shown, the words row stretched to fill the window (found by review)."""
    from viseme_editor.widgets.timeline import ROW_HEIGHTS

    tl = editor.window.timeline
    tl.set_visible_parameters(["jaw_open"])
    qtbot.waitUntil(lambda: tl.param_plots["jaw_open"].plot.height() > 0, timeout=5000)
    qtbot.wait(50)
    assert tl.words_plot.height() <= 1.5 * ROW_HEIGHTS["words"] + 1
    assert tl.track_plot.height() <= 1.5 * ROW_HEIGHTS["track"] + 1
    assert tl.param_plots["jaw_open"].plot.height() > tl.wave_plot.height()


def test_a_document_loaded_in_the_middle_of_a_drag_is_not_edited_by_it(qtbot, editor):
    ed = editor
    doc = ed.document
    viewport = ed.window.timeline.view.viewport()
    start = track_pos(ed, doc.track[10].time)
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=start)
    qtbot.wait(12)
    qtbot.mouseMove(viewport, pos=start + QPoint(10, 0))
    qtbot.wait(12)
    state = doc.state
    doc.load(state)  # e.g. a recovery or an open while the mouse is down
    qtbot.wait(12)
    qtbot.mouseMove(viewport, pos=start + QPoint(30, 0))
    qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=start + QPoint(30, 0))
    assert doc.state == state and doc.undo_stack.count() == 0


def test_the_time_axis_stays_in_seconds_on_a_long_clip(qtbot, editor):
    tl = editor.window.timeline
    bottom = tl.param_plots[tl.visible[-1]].plot.getAxis("bottom")
    tl.wave_plot.setXRange(0.0, 1500.0, padding=0)
    bottom.setRange(0.0, 1500.0)
    assert "(s)" in bottom.labelString() and "ks" not in bottom.labelString()
