"""State lives in the models: the document's signals (one per change), the selection following its
keys, the solution's cached relaxed keys, the view state (and its QSettings), the playhead's
duration, and the track item that only emits intents for the one track controller. Real widgets,
real mouse and key events (pytest-qt, offscreen)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from qt_conftest import *  # noqa: F401,F403 - fixtures
from test_editor_gui import double_click, drag, editor, track_pos, wait_latest, x_per_second  # noqa: F401
from viseme_editor.core.track import DocumentState, VisemeKey

DEMO = os.path.join(os.path.dirname(__file__), "..", "resources", "demo")


class Recorder:
    """Every emission of the given signals, in order: [(name, args), ...]."""

    def __init__(self, **signals) -> None:
        self.calls: list[tuple[str, tuple]] = []
        for name, signal in signals.items():
            signal.connect(lambda *args, n=name: self.calls.append((n, args)))

    def names(self) -> list[str]:
        return [n for n, _ in self.calls]


def _document_recorder(doc) -> Recorder:
    return Recorder(changed=doc.changed, audio_changed=doc.audio_changed, reset=doc.reset)


def _demo_state() -> DocumentState:
    from viseme_editor.core import track as tr
    from viseme_editor.io.alignment import read_alignment

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    return DocumentState(track=tr.track_from_alignment(al), words=al.words)


# ---------------------------------------------------------------------------- the document's signals


def test_each_document_change_is_announced_once(qapp):
    from viseme_editor.core.audio import Audio
    from viseme_editor.model.document import Document

    doc = Document()
    rec = _document_recorder(doc)
    doc.load(_demo_state())
    assert rec.names() == ["reset"], "a load is a reset and nothing else"
    rec.calls.clear()
    doc.set_dominance([3], 0.5)
    doc.set_settings(fps=60.0)
    doc.undo_stack.undo()
    assert rec.calls == [("changed", (frozenset({"track"}),)), ("changed", (frozenset({"settings"}),)),
                         ("changed", (frozenset({"settings"}),))]
    rec.calls.clear()
    doc.replace_audio(Audio(np.zeros((22050 * 9, 1), np.float32), 22050), "/tmp/long.wav")
    assert rec.names() == ["audio_changed"]


def test_the_duration_is_announced_when_it_moves_and_the_playhead_follows_it_in_the_editor(qtbot, editor):
    ed = editor
    doc, playhead = ed.document, ed.playhead
    assert playhead.duration == doc.duration
    keys = (VisemeKey(0.2, "M"), VisemeKey(3.0, "AA"))
    durations = Recorder(duration=doc.duration_changed)
    doc.load(DocumentState(track=keys))  # no audio: the last key sets the end
    assert durations.calls == [("duration", (pytest.approx(3.3),))]
    assert playhead.duration == pytest.approx(3.3)
    playhead.set_time(3.2)
    doc.move_keys([1], doc.track, -1.0)  # the end moves in: the playhead is kept inside
    assert playhead.duration == pytest.approx(2.3) and playhead.time == pytest.approx(2.3)
    doc.set_dominance([0], 0.5)  # no move of the end: no signal
    assert len(durations.calls) == 2


def test_a_timeline_on_its_own_leaves_the_playhead_duration_alone(qtbot, qapp):
    """The playhead's duration is wired in the composition root, not by a widget."""
    from viseme_editor.model.document import Document
    from viseme_editor.model.playhead import Playhead
    from viseme_editor.model.selection import Selection
    from viseme_editor.model.solution import Solution
    from viseme_editor.widgets.timeline import TimelineWidget

    doc, playhead = Document(), Playhead()
    tl = TimelineWidget(doc, Selection(doc), Solution(), playhead)
    qtbot.addWidget(tl)
    doc.load(_demo_state())
    assert playhead.duration == float("inf")
    assert tl.track.boundingRect().width() == pytest.approx(doc.duration)


def test_the_inspector_refreshes_once_per_change(qtbot, editor):
    ed = editor
    doc, sel, inspector = ed.document, ed.selection, ed.window.inspector
    view, viewport = ed.window.timeline.view, ed.window.timeline.view.viewport()

    refreshes = []
    inspector.refreshed.connect(lambda: refreshes.append(1))

    def once(action) -> None:
        before = len(refreshes)
        action()
        assert len(refreshes) == before + 1, f"{len(refreshes) - before} refreshes"

    once(lambda: qtbot.mouseClick(viewport, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[6].time)))
    assert sel.indices == (6,)
    once(lambda: doc.set_dominance(sel.indices, 0.4))
    once(lambda: doc.set_settings(constraint=2.0))
    once(lambda: doc.relabel(sel.indices, "UW"))
    once(doc.undo_stack.undo)
    once(doc.undo_stack.redo)
    once(lambda: doc.set_viseme_set_json(json_of_default_set(), "Custom set"))  # new labels and rows
    once(doc.undo_stack.undo)
    view.setFocus()
    once(lambda: qtbot.keyClick(view, Qt.Key.Key_Delete))  # the selection follows: no second refresh
    assert sel.indices == () and "Nothing selected" in inspector.summary.text()
    once(doc.undo_stack.undo)
    once(lambda: doc.load(doc.state))
    with wait_latest(qtbot, ed, mode="full"):  # the solve of the load, before the next edit
        pass


def json_of_default_set() -> dict:
    import json

    from viseme_editor.core.bundled import resource_path

    with open(resource_path("visemes", "default.json"), encoding="utf-8") as f:
        doc = json.load(f)
    doc.pop("parameter_space", None)  # the bundled parameters (a file name needs a folder to be read from)
    doc["name"] = "my copy"
    return doc


# ---------------------------------------------------------------------------- selection


def test_the_selection_is_followed_whichever_view_asks_first(qapp):
    """A view connected to the document before the selection reads the followed indices."""
    from viseme_editor.model.document import Document
    from viseme_editor.model.selection import Selection

    doc = Document()
    doc.load(_demo_state())
    seen = []
    doc.changed.connect(lambda parts: seen.append(sel.indices))
    doc.reset.connect(lambda: seen.append(sel.indices))
    sel = Selection(doc)
    sel.set([5, 9])
    announced = Recorder(changed=sel.changed)
    doc.delete_keys([2])
    assert seen == [(4, 8)] and sel.indices == (4, 8)
    doc.delete_keys([4])
    assert seen[-1] == (7,)
    doc.load(doc.state)
    assert seen[-1] == () and sel.indices == ()
    assert announced.calls == [], "following the document is announced by the document"


# ---------------------------------------------------------------------------- the solution's relaxed keys


def test_relaxed_keys_are_computed_once_per_result_and_shown_by_every_view(qtbot, editor):
    from viseme_editor.model.solution import Solution

    ed = editor
    doc, tl = ed.document, ed.window.timeline
    with wait_latest(qtbot, ed, mode="full"):
        doc.set_sigma_scale(range(len(doc.track)), 0.05)
        doc.set_settings(constraint=16.0)
    sol = ed.solution
    relaxed = sol.relaxed_keys
    assert relaxed and sol.relaxed_keys is relaxed  # cached: one computation per result
    for name in tl.visible:
        flagged = np.flatnonzero(tl.param_plots[name].targets.relaxed)
        assert list(flagged) == sorted(i for i in sol.relaxed_by_parameter.get(name, ()) if i < len(doc.track))
    for i in range(len(doc.track)):
        assert (tl.track.color_of(i).name() == "#e65a00") == (i in relaxed)
    # a new result, a new answer (asked for before any view saw it)
    other = Solution()
    answers = []
    other.result_changed.connect(lambda: answers.append(other.relaxed_keys))
    other.set_result(sol.targets, sol.result, None)
    assert answers == [relaxed] and answers[0] is not relaxed
    other.set_result(None, None, None)
    assert answers[-1] == {}


# ---------------------------------------------------------------------------- the track item and its controller


def test_the_track_item_emits_intents_and_the_controller_edits(qtbot, editor):
    ed = editor
    doc, sel, tl = ed.document, ed.selection, ed.window.timeline
    vp = tl.view.viewport()
    item = tl.track
    rec = Recorder(key_clicked=item.key_clicked, empty_clicked=item.empty_clicked,
                   insert_requested=item.insert_requested, drag_started=item.drag_started,
                   dragged=item.dragged, drag_finished=item.drag_finished, band_selected=item.band_selected)
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier,
                     pos=track_pos(ed, doc.track[4].time))
    assert rec.calls == [("key_clicked", (4, Qt.KeyboardModifier.ControlModifier))] and sel.indices == (4,)
    rec.calls.clear()
    t0 = doc.track[8].time
    start = track_pos(ed, t0)
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, start, start + QPoint(int(0.04 * x_per_second(ed)), 0))
    names = rec.names()
    assert names[0] == "drag_started" and rec.calls[0][1] == (8,) and names[-1] == "drag_finished"
    assert set(names[1:-1]) == {"dragged"} and len(names) > 3
    assert rec.calls[-2][1][0] == pytest.approx(doc.track[8].time - t0, abs=1e-9)
    assert sel.indices == (8,) and doc.undo_stack.count() == 1 and not doc.gesture_active
    rec.calls.clear()
    ed.prompter.answer("item", "AA")  # the new viseme's label, asked for
    empty = 0.5 * (doc.track[0].time + doc.track[1].time)
    double_click(qtbot, vp, track_pos(ed, empty))
    assert rec.names() == ["empty_clicked", "insert_requested"]
    assert len(doc.track) == 18 and sel.indices == (1,) and ed.playhead.time == pytest.approx(empty, abs=0.01)


def test_ctrl_z_in_the_middle_of_a_drag_undoes_it_so_far(qtbot, editor):
    ed = editor
    doc = ed.document
    ed.window.activateWindow()
    doc.set_dominance([2], 0.5)
    before = doc.state
    vp = ed.window.timeline.view.viewport()
    start = track_pos(ed, doc.track[10].time)
    qtbot.mousePress(vp, Qt.MouseButton.LeftButton, pos=start)
    for s in range(1, 5):
        qtbot.wait(12)
        qtbot.mouseMove(vp, pos=start + QPoint(4 * s, 0))
    assert doc.state != before and doc.gesture_active
    ed.window.timeline.view.setFocus()
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert doc.state == before, "Ctrl+Z did not undo the drag so far"
    with wait_latest(qtbot, ed, mode="full"):
        qtbot.mouseRelease(vp, Qt.MouseButton.LeftButton, pos=start + QPoint(16, 0))
    assert not doc.gesture_active and doc.undo_stack.undoText() == "Move viseme"
    doc.undo_stack.undo()
    assert doc.state == before


def test_a_gesture_merge_key_is_kept_by_the_document_alone(qtbot, editor):
    """A slider held down: its values merge under the document's gesture key; a Delete meanwhile
    stays a step of its own."""
    ed = editor
    doc, slider = ed.document, ed.window.inspector.dominance
    ed.selection.set([3])
    assert doc.gesture_key is None
    slider.setSliderDown(True)  # as a press on the handle (sliderPressed)
    assert doc.gesture_key is not None and not hasattr(slider, "_key")
    for v in (90, 70, 50):
        slider.setValue(v)
    doc.delete_keys([10])
    slider.setValue(40)
    slider.setSliderDown(False)  # the release (sliderReleased)
    assert doc.gesture_key is None and doc.track[3].dominance == pytest.approx(0.4)
    texts = [doc.undo_stack.text(i) for i in range(doc.undo_stack.count())]
    assert texts == ["Dominance", "Delete", "Dominance"]


# ---------------------------------------------------------------------------- the view state


def test_view_settings_live_in_the_view_state_and_are_remembered(qtbot, isolated_settings, tmp_path):
    from viseme_editor.app import Editor
    from qt_conftest import RecordingPrompter

    first = Editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "a"), show=False)
    qtbot.addWidget(first.window)
    try:
        with qtbot.waitSignal(first.runner.applied, timeout=15000):
            first.open(None)
        view, tl = first.view_state, first.window.timeline
        view.set_snap_to_frames(False)  # on by default (and kept in the project, not in QSettings)
        first.window.snap_action.trigger()
        spectrogram = next(a for a in first.window.findChildren(type(first.window.snap_action))
                           if a.text() == "&Spectrogram")
        spectrogram.trigger()
        first.window.parameter_actions["lip_width"].toggle()  # off
        first.window.parameter_actions["tongue_tip"].toggle()  # on
        assert view.snap_to_frames and view.spectrogram and tl.spec_plot in tl._rows
        assert tl.visible == ["jaw_open", "lip_aperture", "lip_protrusion", "tongue_tip"]
        assert list(view.parameters) == tl.visible
        # the view state drives the menu too
        view.set_snap_to_frames(False)
        assert not first.window.snap_action.isChecked()
        view.set_snap_to_frames(True)
    finally:
        first.document.undo_stack.setClean()
        first.close()

    second = Editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "b"), show=False)
    qtbot.addWidget(second.window)
    try:
        with qtbot.waitSignal(second.runner.applied, timeout=15000):
            second.open(None)
        tl = second.window.timeline
        assert second.view_state.snap_to_frames and second.window.snap_action.isChecked()
        assert tl.spec_plot in tl._rows and tl.spec_image.image is not None
        assert tl.visible == ["jaw_open", "lip_aperture", "lip_protrusion", "tongue_tip"]
        assert second.window.parameter_actions["tongue_tip"].isChecked()
        assert not second.window.parameter_actions["lip_width"].isChecked()
    finally:
        second.document.undo_stack.setClean()
        second.close()


def test_the_visible_range_is_the_view_states(qtbot, editor):
    ed = editor
    tl, view = ed.window.timeline, ed.view_state
    tl.zoom(2.0)
    assert view.visible_range == pytest.approx(tuple(tl.wave_plot.vb.viewRange()[0]))
    view.set_visible_range(0.4, 0.9)
    assert tuple(tl.wave_plot.vb.viewRange()[0]) == pytest.approx((0.4, 0.9))
    assert tuple(tl.param_plots["jaw_open"].plot.vb.viewRange()[0]) == pytest.approx((0.4, 0.9))
    assert tl.visible_range() == view.visible_range == pytest.approx((0.4, 0.9))


def test_view_state_signals_only_changes(qapp):
    from viseme_editor.model.view_state import ViewState

    view = ViewState()
    rec = Recorder(snap=view.snap_changed, parameters=view.parameters_changed,
                   spectrogram=view.spectrogram_changed, range=view.visible_range_changed)
    view.set_snap_to_frames(True)
    view.set_snap_to_frames(True)
    view.set_parameters(["jaw_open", "jaw_open", "lip_width"])
    view.set_parameters(("jaw_open", "lip_width"))
    view.set_spectrogram(False)
    view.set_visible_range(0.0, 2.0)
    view.set_visible_range(0.0, 2.0)
    assert rec.calls == [("snap", (True,)), ("parameters", (("jaw_open", "lip_width"),)), ("range", (0.0, 2.0))]
