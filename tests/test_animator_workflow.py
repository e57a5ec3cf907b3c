"""The timeline the way an animator works: frames and timecode, moving around by frames, playback
that follows, words that carry their phonemes, and a window whose panels and shortcuts can be
found. Real widgets with real mouse and key events (pytest-qt, offscreen)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt

from qt_conftest import *  # noqa: F401,F403 - fixtures
from test_editor_gui import _wheel, double_click, drag, track_pos, wait_latest, x_per_second

NTSC_FILM = 24000 / 1001


@pytest.fixture
def animator(qtbot, isolated_settings, prompter, tmp_path):
    """The editor as `viseme-editor` builds it (player, preview), shown, on the demo, solved."""
    from viseme_editor.app import build_editor

    ed = build_editor(prompter=prompter, recovery_dir=str(tmp_path / "recovery"), show=False)
    qtbot.addWidget(ed.window)
    ed.window.resize(1300, 900)
    ed.window.show()
    qtbot.waitExposed(ed.window)
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        assert ed.open(None)
    qtbot.wait(150)
    yield ed
    ed.document.undo_stack.setClean()
    ed.close()


def click_menu(qtbot, menu, *path: str) -> None:
    """Click through `menu` with the mouse: each name (without '&') opens a submenu or, last, is clicked."""
    current = menu
    for depth, name in enumerate(path):
        if not current.isVisible():
            current.popup(QPoint(200, 200))
            qtbot.waitExposed(current)
        action = next(a for a in current.actions() if a.text().replace("&", "") == name)
        rect = current.actionGeometry(action)
        if action.menu() is not None:
            qtbot.mouseClick(current, Qt.MouseButton.LeftButton, pos=rect.center())
            qtbot.waitUntil(lambda a=action: a.menu().isVisible(), timeout=3000)
            current = action.menu()
        else:
            qtbot.mouseClick(current, Qt.MouseButton.LeftButton, pos=rect.center())
    from PySide6.QtWidgets import QApplication

    qtbot.waitUntil(lambda: QApplication.activePopupWidget() is None, timeout=3000)
    window = menu.parentWidget().window()
    window.activateWindow()  # the offscreen platform leaves the closed menu the active window
    qtbot.waitUntil(lambda: QApplication.activeWindow() is window, timeout=3000)


def wave_pos(ed, t: float) -> QPoint:
    tl = ed.window.timeline
    return tl.view.mapFromScene(tl.wave_plot.vb.mapViewToScene(QPointF(t, 0.0)))


def words_pos(ed, t: float) -> QPoint:
    tl = ed.window.timeline
    return tl.view.mapFromScene(tl.words_plot.vb.mapViewToScene(QPointF(t, 0.5)))


def focus_track(ed):
    """Keys go to the timeline of the active window (as after a click on it); the view, for keyClick."""
    ed.window.activateWindow()
    ed.window.timeline.view.setFocus()
    return ed.window.timeline.view


def on_frame(t: float, fps: float) -> bool:
    return abs(t * fps - round(t * fps)) < 1e-6


# ---------------------------------------------------------------------------- frames


def test_time_display_switches_the_axis_and_status_bar_to_frames_and_timecode(qtbot, animator):
    ed = animator
    tl, fps = ed.window.timeline, ed.document.settings.fps
    axis = tl._rows[-1].getAxis("bottom")
    ed.window.timeline.view.setFocus()
    ed.playhead.set_time(37.4 / fps)
    assert ed.window.time_label.text() == f"{37.4 / fps:.3f} s (frame 37)"
    click_menu(qtbot, ed.window.view_menu, "Time Display", "Frames")
    assert ed.view_state.time_format == "frames"
    assert ed.window.time_label.text() == "frame 37"
    levels = axis.tickValues(0.0, 2.0, 1000)
    values = [v for _, vs in levels for v in vs]
    assert values and all(on_frame(v, fps) for v in values), "frame ticks must fall on whole frames"
    assert axis.tickStrings([10 / fps, 20 / fps], 1, 10 / fps) == ["10", "20"]
    assert "frames at 30 fps" in axis.labelText
    click_menu(qtbot, ed.window.view_menu, "Time Display", "Timecode")
    assert ed.window.time_label.text() == "00:00:01:07 (frame 37)"
    assert axis.tickStrings([61 / fps], 1, 1 / fps) == ["00:00:02:01"]
    click_menu(qtbot, ed.window.view_menu, "Time Display", "Seconds")
    assert ed.window.time_label.text().endswith("s (frame 37)")
    assert axis.tickStrings([0.5], 1, 0.5) == ["0.5"]


def test_the_frame_grid_shows_when_zoomed_in_at_the_project_rate(qtbot, animator):
    ed = animator
    tl = ed.window.timeline
    grid = tl.frame_grids[2]  # on the viseme track
    vp = tl.view.viewport()
    from viseme_editor.core.track import DocumentState, VisemeKey

    # a 30 s take: 900 frames do not fit on screen
    ed.document.load(DocumentState(track=tuple(VisemeKey(time=0.5 + 0.25 * i, label="AA" if i % 2 else "M")
                                               for i in range(120))))
    qtbot.wait(50)
    vp.repaint()
    assert grid.lines_drawn == 0, "zoomed out (the whole clip) the grid is hidden"
    for _ in range(6):  # Ctrl+wheel zooms in
        _wheel(vp, track_pos(ed, 10.0), ctrl=True)
        qtbot.wait(10)
    x0, x1 = tl.visible_range()
    vp.repaint()
    qtbot.waitUntil(lambda: grid.lines_drawn > 0, timeout=3000)
    fps = ed.document.settings.fps
    assert grid.lines_drawn == pytest.approx((x1 - x0) * fps, abs=2)
    # the project rate: 24000/1001 draws that many lines
    ed.document.set_settings(fps=NTSC_FILM)
    vp.repaint()
    qtbot.waitUntil(lambda: grid.lines_drawn == pytest.approx((x1 - x0) * NTSC_FILM, abs=2), timeout=3000)


def test_selection_and_key_tooltips_name_their_frame(qtbot, animator):
    ed = animator
    doc, fps = ed.document, ed.document.settings.fps
    vp = ed.window.timeline.view.viewport()
    t = doc.track[5].time
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, t))
    frame = math.floor(t * fps + 1e-6)
    assert f"(frame {frame})" in ed.window.selection_label.text()
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier,
                     pos=track_pos(ed, doc.track[8].time))
    last = math.floor(doc.track[8].time * fps + 1e-6)
    assert ed.window.selection_label.text() == f"4 selected: frames {frame}-{last}"
    qtbot.mouseMove(vp, pos=track_pos(ed, t) + QPoint(0, 1))
    qtbot.mouseMove(vp, pos=track_pos(ed, t))
    qtbot.waitUntil(lambda: f"frame {frame}" in ed.window.timeline.track.toolTip(), timeout=3000)


def test_frame_rates_include_ntsc_as_exact_ratios_and_a_custom_rate(qtbot, animator, tmp_path):
    ed = animator
    combo = ed.window.inspector.fps
    rates = [combo.itemData(i) for i in range(combo.count())]
    assert rates[:-1] == [12.0, 15.0, 24000 / 1001, 24.0, 25.0, 30000 / 1001, 30.0, 48.0, 50.0, 60000 / 1001, 60.0]
    assert [combo.itemText(i) for i in (2, 5, 9)] == ["23.976 fps", "29.97 fps", "59.94 fps"]
    combo.setFocus()
    # the arrow keys walk the list: from 30 fps up three to 23.976
    with wait_latest(qtbot, ed, mode="full"):
        for _ in range(4):
            qtbot.keyClick(combo, Qt.Key.Key_Up)
    assert ed.document.settings.fps == 24000 / 1001
    r = ed.solution.result
    assert r.fps == 24000 / 1001
    assert np.array_equal(r.times, np.arange(r.trajectory.shape[0]) / (24000 / 1001))
    # the frame times the exports write come from that rate
    from viseme_editor.app import export_curves

    path = export_curves(ed, "arkit-csv", str(tmp_path / "out.csv"))
    rows = open(path).read().splitlines()
    assert len(rows) - 1 == r.trajectory.shape[0]
    # a custom rate, typed
    ed.prompter.answer("text", "20")
    combo.showPopup()
    view = combo.view()
    qtbot.waitExposed(view)
    rect = view.visualRect(combo.model().index(combo.count() - 1, 0))  # "Custom...", clicked
    with wait_latest(qtbot, ed, mode="full"):
        qtbot.mouseClick(view.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert ed.document.settings.fps == 20.0
    assert combo.currentText() == "20 fps"


def test_snap_to_frames_is_on_by_default_and_saved_with_the_project(qtbot, animator, tmp_path):
    ed = animator
    doc = ed.document
    assert doc.snap_to_frames and ed.window.snap_action.isChecked()
    fps = doc.settings.fps
    vp = ed.window.timeline.view.viewport()
    t0 = doc.track[10].time
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, track_pos(ed, t0), track_pos(ed, t0) + QPoint(int(0.043 * x_per_second(ed)), 0))
    assert on_frame(doc.track[10].time, fps) and doc.track[10].time != t0
    click_menu(qtbot, ed.window.menuBar().actions()[1].menu(), "Snap to Frames")  # Edit > Snap to Frames: off
    assert not doc.snap_to_frames
    path = str(tmp_path / "take.vproj")
    ed.prompter.answer("save_path", path)
    focus_track(ed)
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)
    assert os.path.exists(path)
    from viseme_editor.io.project import load_project

    assert load_project(path).state.snap_to_frames is False
    ed.session.open_demo()
    assert ed.view_state.snap_to_frames
    assert ed.session.open_path(path)
    assert not ed.view_state.snap_to_frames and not ed.window.snap_action.isChecked()


def test_snap_all_keys_to_frames_is_one_undo_step(qtbot, animator):
    ed = animator
    doc = ed.document
    fps = doc.settings.fps
    before = doc.track
    assert not all(on_frame(k.time, fps) for k in before)
    steps = doc.undo_stack.count()
    click_menu(qtbot, ed.window.menuBar().actions()[1].menu(), "Snap All Keys to Frames")
    assert all(on_frame(k.time, fps) for k in doc.track)
    assert [k.label for k in doc.track] == [k.label for k in before]
    assert all(a.time < b.time for a, b in zip(doc.track, doc.track[1:]))
    assert doc.undo_stack.count() == steps + 1
    focus_track(ed)
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert doc.track == before
