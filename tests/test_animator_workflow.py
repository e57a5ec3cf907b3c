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


# ---------------------------------------------------------------------------- moving around


def test_arrows_step_the_playhead_by_frames_when_nothing_is_selected(qtbot, animator):
    ed = animator
    fps = ed.document.settings.fps
    view = focus_track(ed)
    ed.playhead.set_time(10.4 / fps)  # between frames 10 and 11
    qtbot.keyClick(view, Qt.Key.Key_Right)
    assert ed.playhead.time == pytest.approx(11 / fps)
    qtbot.keyClick(view, Qt.Key.Key_Right, Qt.KeyboardModifier.ShiftModifier)
    assert ed.playhead.time == pytest.approx(21 / fps)
    qtbot.keyClick(view, Qt.Key.Key_Left)
    assert ed.playhead.time == pytest.approx(20 / fps)
    qtbot.keyClick(view, Qt.Key.Key_Left, Qt.KeyboardModifier.ShiftModifier)
    assert ed.playhead.time == pytest.approx(10 / fps)
    qtbot.keyClick(view, Qt.Key.Key_Period)
    assert ed.playhead.time == pytest.approx(11 / fps)
    qtbot.keyClick(view, Qt.Key.Key_Comma)
    qtbot.keyClick(view, Qt.Key.Key_Comma)
    assert ed.playhead.time == pytest.approx(9 / fps)
    # with a selection, the arrows nudge it and the playhead stays
    vp = view.viewport()
    t5 = ed.document.track[5].time
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, t5))
    here = ed.playhead.time
    qtbot.keyClick(view, Qt.Key.Key_Right)
    assert ed.playhead.time == here and ed.document.track[5].time > t5
    # Escape clears the selection: the arrows step the playhead again
    qtbot.keyClick(view, Qt.Key.Key_Escape)
    assert ed.selection.indices == ()
    qtbot.keyClick(view, Qt.Key.Key_Right)
    assert ed.playhead.time > here


def test_keys_that_move_the_playhead_keep_it_in_view(qtbot, animator):
    ed = animator
    tl = ed.window.timeline
    view = focus_track(ed)
    tl.zoom_to(0.1, 0.4)
    qtbot.keyClick(view, Qt.Key.Key_End)
    x0, x1 = tl.visible_range()
    assert ed.playhead.time == pytest.approx(ed.document.duration)
    assert x0 <= ed.playhead.time <= x1 and x1 - x0 == pytest.approx(0.36, abs=0.01)
    qtbot.keyClick(view, Qt.Key.Key_Home)
    x0, x1 = tl.visible_range()
    assert ed.playhead.time == 0.0 and x0 <= 0.0 <= x1
    tl.zoom_to(1.0, 1.2)
    for _ in range(12):  # stepping right walks off the view: it scrolls along
        qtbot.keyClick(view, Qt.Key.Key_Right, Qt.KeyboardModifier.ShiftModifier)
    x0, x1 = tl.visible_range()
    assert x0 <= ed.playhead.time <= x1


def _play_and_wait_until(qtbot, ed, condition, timeout=8000):
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_Space)
    try:
        qtbot.waitUntil(condition, timeout=timeout)
    finally:
        if ed.player.is_playing:
            qtbot.keyClick(view, Qt.Key.Key_Space)


def test_the_view_follows_the_playhead_during_playback_by_page_or_continuously(qtbot, animator):
    ed = animator
    tl = ed.window.timeline
    assert ed.view_state.follow == "page"
    tl.zoom_to(0.0, 0.3)
    start = tl.visible_range()
    _play_and_wait_until(qtbot, ed, lambda: ed.playhead.time > start[1] + 0.1)
    x0, x1 = tl.visible_range()
    assert x0 > start[0] and x1 - x0 == pytest.approx(start[1] - start[0], rel=1e-6)
    assert x0 <= ed.playhead.time <= x1
    click_menu(qtbot, ed.window.view_menu, "Follow Playhead", "Continuously")
    assert ed.view_state.follow == "continuous"
    ed.playhead.set_time(0.0)
    tl.zoom_to(0.0, 0.3)
    _play_and_wait_until(qtbot, ed, lambda: ed.playhead.time > 0.6)
    x0, x1 = tl.visible_range()
    assert 0.5 * (x0 + x1) == pytest.approx(ed.playhead.time, abs=0.1)
    click_menu(qtbot, ed.window.view_menu, "Follow Playhead", "Off")
    ed.playhead.set_time(0.0)
    tl.zoom_to(0.0, 0.3)
    before = tl.visible_range()
    _play_and_wait_until(qtbot, ed, lambda: ed.playhead.time > 0.6)
    assert tl.visible_range() == before


def test_zoom_to_selection_zoom_to_fit_wheel_scroll_and_the_time_scroll_bar(qtbot, animator):
    ed = animator
    tl, doc = ed.window.timeline, ed.document
    vp = tl.view.viewport()
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[6].time))
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier,
                     pos=track_pos(ed, doc.track[8].time))
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_E, Qt.KeyboardModifier.ControlModifier)
    x0, x1 = tl.visible_range()
    assert x0 <= doc.track[6].span[0] and doc.track[8].span[1] <= x1 and x1 - x0 < 0.6
    bar = tl.time_bar
    assert bar.isVisible() and bar.pageStep() == pytest.approx((x1 - x0) * 1000, abs=2)
    assert bar.value() == pytest.approx(x0 * 1000, abs=2)
    # Shift+wheel scrolls time, the bar follows
    from PySide6.QtGui import QWheelEvent
    from PySide6.QtWidgets import QApplication

    pos = track_pos(ed, 0.5 * (x0 + x1))
    QApplication.sendEvent(vp, QWheelEvent(QPointF(pos), QPointF(vp.mapToGlobal(pos)), QPoint(0, 0), QPoint(0, -120),
                                           Qt.MouseButton.NoButton, Qt.KeyboardModifier.ShiftModifier,
                                           Qt.ScrollPhase.NoScrollPhase, False))
    y0, y1 = tl.visible_range()
    assert y0 == pytest.approx(x0 + 0.1 * (x1 - x0)) and y1 - y0 == pytest.approx(x1 - x0)
    assert bar.value() == pytest.approx(y0 * 1000, abs=2)
    # dragging the bar's handle scrolls the view
    handle = QPoint(int(bar.width() * (y0 + 0.5 * (y1 - y0)) / doc.duration), bar.height() // 2)
    qtbot.mousePress(bar, Qt.MouseButton.LeftButton, pos=handle)
    qtbot.mouseMove(bar, pos=handle - QPoint(bar.width() // 8, 0))
    qtbot.mouseRelease(bar, Qt.MouseButton.LeftButton, pos=handle - QPoint(bar.width() // 8, 0))
    z0, _ = tl.visible_range()
    assert z0 < y0 - 0.05
    qtbot.keyClick(view, Qt.Key.Key_0, Qt.KeyboardModifier.ControlModifier)  # zoom to fit
    f0, f1 = tl.visible_range()
    assert f0 <= 0.0 and f1 >= doc.duration
    assert bar.maximum() == bar.minimum() or bar.pageStep() >= (bar.maximum() - bar.minimum())


def test_dragging_the_playhead_scrubs_audio_grains(qtbot, animator):
    ed = animator
    tl = ed.window.timeline
    vp = tl.view.viewport()
    ed.playhead.set_time(0.5)
    qtbot.wait(20)
    played = []
    ed.player.grain_played.connect(played.append)
    start = wave_pos(ed, 0.5)
    drag(qtbot, vp, start, start + QPoint(int(0.4 * x_per_second(ed)), 0))
    assert len(played) >= 4, "dragging the playhead plays grains"
    assert played == sorted(played) and played[-1] == pytest.approx(ed.playhead.time)
    assert ed.playhead.time == pytest.approx(0.9, abs=0.03)
    n = len(played)
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=wave_pos(ed, 1.2))  # a click moves it, no grain
    assert len(played) == n and ed.playhead.time == pytest.approx(1.2, abs=0.02)


def test_loop_the_selection(qtbot, animator):
    ed = animator
    doc, vp = ed.document, ed.window.timeline.view.viewport()
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[6].time))
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier,
                     pos=track_pos(ed, doc.track[8].time))
    start, end = doc.track[6].span[0], doc.track[8].span[1]
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    assert ed.player.loop and ed.window.loop_action.isChecked()
    seen = []
    ed.playhead.time_changed.connect(seen.append)
    qtbot.keyClick(view, Qt.Key.Key_Space, Qt.KeyboardModifier.ShiftModifier)
    try:
        assert ed.player.is_playing
        qtbot.waitUntil(lambda: len(seen) > 3 and seen[-1] < seen[-2], timeout=8000)  # it came round again
        assert ed.player.is_playing
        assert min(seen) >= start - 1e-6 and max(seen) <= end + 1e-6
    finally:
        ed.player.stop()


def test_half_speed_playback(qtbot, animator):
    import time

    ed = animator
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_H, Qt.KeyboardModifier.ControlModifier)
    assert ed.player.speed == 0.5 and ed.window.half_speed_action.isChecked()
    ed.playhead.set_time(0.0)
    t0 = time.monotonic()
    qtbot.keyClick(view, Qt.Key.Key_Space)
    qtbot.wait(600)
    elapsed, moved = time.monotonic() - t0, ed.playhead.time
    qtbot.keyClick(view, Qt.Key.Key_Space)
    assert moved / elapsed == pytest.approx(0.5, abs=0.12)
    qtbot.keyClick(view, Qt.Key.Key_H, Qt.KeyboardModifier.ControlModifier)
    assert ed.player.speed == 1.0


def test_the_player_at_half_speed_on_a_fake_clock():
    from PySide6.QtMultimedia import QAudioDevice
    from viseme_editor.core.audio import Audio
    from viseme_editor.model.playhead import Playhead
    from viseme_editor.services.playback import FakeTime, Player

    clock, playhead = FakeTime(), Playhead()
    player = Player(playhead, device=QAudioDevice(), time_source=clock)
    player.set_audio(Audio(np.zeros((48000 * 2, 1), np.float32), 48000))
    player.play()
    clock.advance(0.5)
    player.tick()
    assert playhead.time == pytest.approx(0.5)
    player.set_speed(0.5)
    clock.advance(0.5)
    player.tick()
    assert playhead.time == pytest.approx(0.75)
    player.stop()


# ---------------------------------------------------------------------------- words


def _word_keys(doc, index):
    w = doc.words[index]
    return [k for k in doc.track if w.start <= k.time <= w.end]


def test_dragging_a_word_moves_its_phonemes_with_it(qtbot, animator):
    ed = animator
    doc, vp = ed.document, ed.window.timeline.view.viewport()
    fps = doc.settings.fps
    before_words, before_track = doc.words, doc.track
    baldy = before_words[4]
    inside = [i for i, k in enumerate(before_track) if baldy.start <= k.time <= baldy.end]
    start = words_pos(ed, 0.5 * (baldy.start + baldy.end))
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, start, start + QPoint(int(0.1 * x_per_second(ed)), 0))
    moved = doc.words[4]
    dt = moved.start - baldy.start
    assert dt == pytest.approx(0.1, abs=1 / fps) and on_frame(moved.start, fps)
    assert moved.end - moved.start == pytest.approx(baldy.end - baldy.start)
    for i, k in enumerate(doc.track):
        if i in inside:  # with snap on (the default) each key lands on the frame nearest its moved time
            assert k.time == pytest.approx(before_track[i].time + dt, abs=0.5 / fps + 1e-9) and on_frame(k.time, fps)
            assert k.label == before_track[i].label
            assert k.span[0] == pytest.approx(before_track[i].span[0] + dt)
        else:
            assert k == before_track[i], "keys outside the word stay"
    assert doc.words[:4] == before_words[:4]
    assert doc.undo_stack.undoText() == "Move word baldy"
    focus_track(ed)
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert doc.words == before_words and doc.track == before_track


def test_dragging_a_word_edge_rescales_its_phonemes_inside_it(qtbot, animator):
    ed = animator
    doc, vp = ed.document, ed.window.timeline.view.viewport()
    fps = doc.settings.fps
    before_words, before_track = doc.words, doc.track
    baldy = before_words[4]
    inside = [i for i, k in enumerate(before_track) if baldy.start <= k.time <= baldy.end]
    start = words_pos(ed, baldy.end)
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, start, start + QPoint(int(0.12 * x_per_second(ed)), 0))
    w = doc.words[4]
    assert w.start == baldy.start and w.end == pytest.approx(baldy.end + 0.12, abs=1 / fps) and on_frame(w.end, fps)
    scale = (w.end - w.start) / (baldy.end - baldy.start)
    for i in inside:  # rescaled, then on the nearest frame (snap is on by default)
        old, new = before_track[i], doc.track[i]
        assert new.time == pytest.approx(w.start + (old.time - baldy.start) * scale, abs=0.5 / fps + 1e-9)
        assert on_frame(new.time, fps) and w.start <= new.time <= w.end
    assert [doc.track[i].time for i in inside] == sorted({doc.track[i].time for i in inside})
    assert doc.track[inside[-1] + 1] == before_track[inside[-1] + 1]
    assert doc.undo_stack.count() == 1 and doc.undo_stack.undoText() == "Stretch word baldy"


def test_double_click_a_word_to_retype_it_or_its_pronunciation(qtbot, animator, tmp_path):
    ed = animator
    doc, vp, prompter = ed.document, ed.window.timeline.view.viewport(), ed.prompter
    before = doc.track
    word = doc.words[3]  # "not"
    assert [k.label for k in _word_keys(doc, 3)] == ["N", "AA1", "T"]
    prompter.answer("text", "bob")  # a new word: its phonemes from the dictionary
    double_click(qtbot, vp, words_pos(ed, 0.5 * (word.start + word.end)))
    assert doc.words[3].text == "bob" and doc.words[3].start == word.start and doc.words[3].end == word.end
    keys = _word_keys(doc, 3)
    assert [k.label for k in keys] == ["B", "AA1", "B"] and all(k.word == "bob" for k in keys)
    outside = [k for k in doc.track if not word.start <= k.time <= word.end]
    assert outside == [k for k in before if not word.start <= k.time <= word.end], "the rest of the track is untouched"
    assert doc.undo_stack.count() == 1
    # its pronunciation alone, typed in ARPAbet
    prompter.answer("text", "B AO1 B")
    double_click(qtbot, vp, words_pos(ed, 0.5 * (word.start + word.end)))
    assert doc.words[3].text == "bob" and [k.label for k in _word_keys(doc, 3)] == ["B", "AO1", "B"]
    assert doc.undo_stack.count() == 2
    # a bad phoneme: said, nothing changes
    prompter.answer("text", "bob = B XX B")
    double_click(qtbot, vp, words_pos(ed, 0.5 * (word.start + word.end)))
    assert prompter.errors and "XX" in prompter.errors[-1][1] and doc.undo_stack.count() == 2
    # the chosen pronunciation is saved with the project
    path = str(tmp_path / "bob.vproj")
    assert ed.session.save_as(path)
    from viseme_editor.io.project import load_project

    state = load_project(path).state
    assert state.words[3].text == "bob"
    assert [k.label for k in state.track if word.start <= k.time <= word.end] == ["B", "AO1", "B"]
    focus_track(ed)
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(ed.window.timeline.view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert doc.track == before and doc.words[3] == word


def test_rubber_band_and_shift_click_select_ranges(qtbot, animator):
    ed = animator
    doc, sel, vp = ed.document, ed.selection, ed.window.timeline.view.viewport()
    a = 0.5 * (doc.track[3].time + doc.track[4].time)
    b = 0.5 * (doc.track[6].time + doc.track[7].time)
    view_before = ed.window.timeline.visible_range()
    drag(qtbot, vp, track_pos(ed, a), track_pos(ed, b))  # a plain drag off the keys: a band
    assert sel.indices == (4, 5, 6)
    assert ed.window.timeline.visible_range() == view_before, "the band does not pan the view"
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[3].time))
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier,
                     pos=track_pos(ed, doc.track[6].time))
    assert sel.indices == (3, 4, 5, 6)
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier,
                     pos=track_pos(ed, doc.track[1].time))
    assert sel.indices == (1, 2, 3), "Shift+click reshapes the range from the first click"
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier,
                     pos=track_pos(ed, doc.track[8].time))
    assert sel.indices == (1, 2, 3, 8)


def test_a_new_viseme_asks_for_its_label(qtbot, animator):
    ed = animator
    doc, sel, vp, prompter = ed.document, ed.selection, ed.window.timeline.view.viewport(), ed.prompter
    n = len(doc.track)
    empty = 0.5 * (doc.track[15].time + doc.track[16].time)
    double_click(qtbot, vp, track_pos(ed, empty))  # no answer: cancelled, nothing inserted
    assert prompter.items[-1][0] == "Insert viseme" and len(doc.track) == n
    prompter.answer("item", "F")
    double_click(qtbot, vp, track_pos(ed, empty))
    assert len(doc.track) == n + 1 and [doc.track[i].label for i in sel.indices] == ["F"]
    assert on_frame(doc.track[sel.indices[0]].time, doc.settings.fps)  # snap is on
    # Insert at the playhead asks too: the typed label is taken
    ed.playhead.set_time(0.2)
    prompter.answer("item", "OW1")
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_Insert)
    assert [doc.track[i].label for i in sel.indices] == ["OW1"]
    prompter.answer("item", "QQ")  # not a label of the set: said, nothing inserted
    qtbot.keyClick(view, Qt.Key.Key_Insert)
    assert len(doc.track) == n + 2 and prompter.errors[-1][0] == "Cannot insert"


# ---------------------------------------------------------------------------- the rest of the window


def test_the_view_menu_brings_back_closed_panels_and_the_layout_is_saved(qtbot, isolated_settings, tmp_path):
    from PySide6.QtWidgets import QAbstractButton
    from viseme_editor.app import build_editor
    from qt_conftest import RecordingPrompter

    first = build_editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "a"), show=True)
    qtbot.addWidget(first.window)
    try:
        qtbot.waitExposed(first.window)
        w = first.window
        for dock in (w.inspector_dock, w.preview_dock):
            close = dock.findChild(QAbstractButton, "qt_dockwidget_closebutton")
            qtbot.mouseClick(close, Qt.MouseButton.LeftButton)
            assert not dock.isVisible()
        click_menu(qtbot, w.view_menu, "Panels", "Mouth preview")
        assert w.preview_dock.isVisible() and not w.inspector_dock.isVisible()
        assert w.close()  # as the title bar's close button: the layout is saved
        assert not w.isVisible()
    finally:
        first.close()
    second = build_editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path / "b"), show=True)
    qtbot.addWidget(second.window)
    try:
        qtbot.waitExposed(second.window)
        assert second.window.preview_dock.isVisible() and not second.window.inspector_dock.isVisible()
        click_menu(qtbot, second.window.view_menu, "Panels", "Inspector")
        assert second.window.inspector_dock.isVisible()
    finally:
        second.close()


def test_help_lists_every_shortcut_from_the_actions_with_f1_and_has_about(qtbot, animator):
    from PySide6.QtGui import QAction, QKeySequence

    ed = animator
    w = ed.window
    focus_track(ed)
    qtbot.keyClick(w.timeline.view, Qt.Key.Key_F1)
    title, html = ed.prompter.infos[-1]
    assert title == "Keyboard shortcuts"
    listed = 0
    for action in w.findChildren(QAction):
        for key in action.shortcuts():
            text = key.toString(QKeySequence.SequenceFormat.NativeText)
            if action.text() and any(action in m.actions() for m in w.findChildren(type(w.view_menu))):
                assert text in html, f"{action.text()} ({text}) is missing from the shortcuts"
                listed += 1
    assert listed > 20
    for expected in ("Zoom to Selection", "Ctrl+E", "Previous Frame", "Half Speed", "Undo", "F1"):
        assert expected in html
    # a new action with a shortcut shows up: the list is generated, not written
    extra = QAction("Frobnicate", w)
    extra.setShortcut(QKeySequence("Ctrl+Alt+F"))
    w.help_menu.addAction(extra)
    assert ("Help", "Frobnicate", "Ctrl+Alt+F") in w.shortcut_rows()
    click_menu(qtbot, w.help_menu, "About")
    assert ed.prompter.infos[-1][0] == "About Viseme Editor"


def test_the_mouth_preview_names_the_phone_whose_span_holds_the_playhead(qtbot, animator):
    ed = animator
    doc, vp = ed.document, ed.window.timeline.view.viewport()
    # two neighbours where the second's span starts before their midpoint: there the nearest key is
    # the first, the phone under the playhead the second
    aa, t = next((a, b) for a, b in zip(doc.track, doc.track[1:])
                 if b.span and b.span[0] < 0.5 * (a.time + b.time) - 0.03 and a.label != b.label)
    inside_t = t.span[0] + 0.5 * (0.5 * (aa.time + t.time) - t.span[0])  # in t's span, nearer to aa's key
    assert abs(inside_t - aa.time) < abs(inside_t - t.time)
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=wave_pos(ed, inside_t))
    assert ed.playhead.time == pytest.approx(inside_t, abs=0.005)
    assert ed.preview.label == t.label
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=wave_pos(ed, 0.5 * (aa.span[0] + aa.span[1])))
    assert ed.preview.label == aa.label


def test_the_inspector_shows_mixed_values_of_a_multi_selection(qtbot, animator):
    ed = animator
    doc, vp, insp = ed.document, ed.window.timeline.view.viewport(), ed.window.inspector
    doc.set_dominance([5], 0.5)
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[5].time))
    assert insp.dominance_value.text() == "50%"
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier,
                     pos=track_pos(ed, doc.track[6].time))
    assert insp.dominance_value.text() == "\u2014" and insp.sigma_value.text() == "x1.00"
    assert insp.label_combo.currentText() == "" and insp.label_combo.lineEdit().placeholderText() == "\u2014"
    assert any(lab.text() == "\u2014" for _, _, lab in insp.override_rows.values())
    doc.set_dominance([6], 0.5)
    assert insp.dominance_value.text() == "50%"


# ---------------------------------------------------------------------------- the README's walk-through


def test_first_lip_sync_walkthrough(qtbot, animator, tmp_path):
    """"A first lip-sync in five minutes" (README), step by step."""
    ed = animator
    doc, w, prompter = ed.document, ed.window, ed.prompter
    tl = w.timeline
    vp = tl.view.viewport()
    # 1. the demo: words, visemes, curves
    assert [x.text for x in doc.words] == ["my", "name", "is", "not", "baldy"] and ed.solution.result is not None
    # 2. frames; 24 fps from the inspector's list
    click_menu(qtbot, w.view_menu, "Time Display", "Frames")
    assert w.time_label.text() == "frame 0"
    combo = w.inspector.fps
    combo.showPopup()
    qtbot.waitExposed(combo.view())
    with wait_latest(qtbot, ed, mode="full"):
        qtbot.mouseClick(combo.view().viewport(), Qt.MouseButton.LeftButton,
                         pos=combo.view().visualRect(combo.model().index(combo.findData(24.0), 0)).center())
    fps = doc.settings.fps
    assert fps == 24.0 and ed.solution.result.fps == 24.0
    # 3. Space plays, Space pauses, Home
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_Space)
    qtbot.waitUntil(lambda: ed.playhead.time > 0.2, timeout=8000)
    qtbot.keyClick(view, Qt.Key.Key_Space)
    assert not ed.player.is_playing
    qtbot.keyClick(view, Qt.Key.Key_Home)
    assert ed.playhead.time == 0.0
    # 4. "baldy" two frames right, then its right edge two frames further
    baldy = doc.words[4]
    start = words_pos(ed, 0.5 * (baldy.start + baldy.end))
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, start, start + QPoint(int(2 / fps * x_per_second(ed)), 0))
    assert doc.words[4].start == pytest.approx(round((baldy.start + 2 / fps) * fps) / fps)
    edge = words_pos(ed, doc.words[4].end)
    before_end = doc.words[4].end
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, edge, edge + QPoint(int(2 / fps * x_per_second(ed)), 0))
    assert doc.words[4].end == pytest.approx(before_end + 2 / fps, abs=0.6 / fps)
    assert [k.label for k in _word_keys(doc, 4)] == ["B", "AO1", "L", "D", "IY0"]
    # 5. B .. IY0 selected, zoomed onto, the frame grid shows
    labels = [k.label for k in doc.track]
    b, iy = labels.index("B"), labels.index("IY0")
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[b].time))
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier,
                     pos=track_pos(ed, doc.track[iy].time))
    assert ed.selection.indices == tuple(range(b, iy + 1)) and w.selection_label.text().startswith("5 selected: frames")
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_E, Qt.KeyboardModifier.ControlModifier)
    vp.repaint()
    qtbot.waitUntil(lambda: tl.frame_grids[2].lines_drawn > 0, timeout=3000)
    # 6. AO1 one frame later, on a frame; Escape; the playhead by frames
    ao = b + 1
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[ao].time))
    t_ao = doc.track[ao].time
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_Right)
    assert on_frame(doc.track[ao].time, fps) and doc.track[ao].time > t_ao
    qtbot.keyClick(view, Qt.Key.Key_Escape)
    here = ed.playhead.time
    qtbot.keyClick(view, Qt.Key.Key_Right)
    qtbot.keyClick(view, Qt.Key.Key_Right)
    qtbot.keyClick(view, Qt.Key.Key_Comma)
    assert ed.playhead.time == pytest.approx((math.floor(here * fps + 1e-6) + 1) / fps)
    # 7. the whole clip again, "not" retyped
    qtbot.keyClick(view, Qt.Key.Key_0, Qt.KeyboardModifier.ControlModifier)
    prompter.answer("text", "knot = N AA1 T")
    nw = doc.words[3]
    double_click(qtbot, vp, words_pos(ed, 0.5 * (nw.start + nw.end)))
    assert doc.words[3].text == "knot" and [k.label for k in _word_keys(doc, 3)] == ["N", "AA1", "T"]
    # 8. the M of "my" firmer: dominance 150% with the keyboard on the inspector's slider
    m = [k.label for k in doc.track].index("M")
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[m].time))
    slider = w.inspector.dominance
    slider.setFocus()
    for _ in range(5):
        qtbot.keyClick(slider, Qt.Key.Key_PageUp)
    assert doc.track[m].dominance == pytest.approx(1.5)
    # 9. play the selection, looped, at half speed; Space pauses
    view = focus_track(ed)
    qtbot.keyClick(view, Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(view, Qt.Key.Key_H, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(view, Qt.Key.Key_Space, Qt.KeyboardModifier.ShiftModifier)
    assert ed.player.is_playing and ed.player.loop and ed.player.speed == 0.5
    qtbot.wait(300)
    qtbot.keyClick(view, Qt.Key.Key_Space)
    assert not ed.player.is_playing
    # 10. undo, save, export
    steps = doc.undo_stack.index()
    qtbot.keyClick(view, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert doc.undo_stack.index() == steps - 1 and doc.track[m].dominance == 1.0
    path = str(tmp_path / "first.vproj")
    prompter.answer("save_path", path)
    qtbot.keyClick(view, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)
    from viseme_editor.io.project import load_project

    saved = load_project(path).state
    assert saved.settings.fps == 24.0 and saved.snap_to_frames and saved.words[3].text == "knot"
    csv = str(tmp_path / "first.csv")
    prompter.answer("item", "arkit-csv")
    prompter.answer("save_path", csv)
    click_menu(qtbot, w.file_menu, "Export...")
    qtbot.waitUntil(lambda: os.path.exists(csv), timeout=15000)


def test_dragging_the_edge_two_words_share_moves_the_boundary_between_them(qtbot, animator):
    ed = animator
    doc, vp = ed.document, ed.window.timeline.view.viewport()
    fps = doc.settings.fps
    before_track = doc.track
    not_, baldy = doc.words[3], doc.words[4]
    assert not_.end == baldy.start
    start = words_pos(ed, not_.end)
    with wait_latest(qtbot, ed, mode="full"):
        drag(qtbot, vp, start, start + QPoint(int(0.1 * x_per_second(ed)), 0))
    a, b = doc.words[3], doc.words[4]
    assert a.end == b.start and on_frame(a.end, fps) and a.end == pytest.approx(not_.end + 0.1, abs=1 / fps)
    assert a.start == not_.start and b.end == baldy.end
    assert [k.label for k in _word_keys(doc, 3)] == ["N", "AA1", "T"]
    assert [k.label for k in _word_keys(doc, 4)] == ["B", "AO1", "L", "D", "IY0"]
    times = [k.time for k in doc.track]
    assert times == sorted(times) and len(times) == len(before_track)
    assert doc.undo_stack.count() == 1
