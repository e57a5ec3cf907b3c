"""The playback keys on the editor as `viseme-editor` builds it, with no audio device (the player
falls back to the wall clock): real key events sent to the focused timeline view, both when the
window is active and when the window system has not activated it yet (right after it is shown, as
on Xvfb without a window manager: there Qt delivers no shortcut, only the key press)."""

from __future__ import annotations

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QWidget

from qt_conftest import *  # noqa: F401,F403 - fixtures
from test_animator_workflow import animator, focus_track  # noqa: F401 - the fixture
from test_editor_gui import track_pos


@pytest.fixture(params=["active", "not yet active"])
def track_view(request, qtbot, animator):
    """The focused timeline view; for "not yet active" another window holds the activation."""
    ed = animator
    view = focus_track(ed)
    if request.param == "active":
        qtbot.waitUntil(ed.window.isActiveWindow, timeout=3000)
        return view
    other = QWidget()
    qtbot.addWidget(other)
    other.show()
    qtbot.waitExposed(other)
    other.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is other, timeout=3000)
    view.setFocus()
    assert not ed.window.isActiveWindow() and ed.window.focusWidget() is view
    return view


def test_no_audio_device_here():
    from viseme_editor.services.playback import default_device

    assert default_device() is None, "these tests need a machine without an audio output"


def test_the_first_space_after_opening_plays_on_the_wall_clock(qtbot, animator, track_view):
    ed = animator
    assert ed.playhead.time == 0.0 and not ed.player.is_playing
    qtbot.keyClick(track_view, Qt.Key.Key_Space)
    try:
        qtbot.wait(1200)
        assert ed.player.is_playing and ed.player.clock == "wall"
        assert ed.playhead.time > 0.5
        assert "no audio output was found" in ed.window.statusBar().currentMessage().lower()
    finally:
        ed.player.stop()
    qtbot.keyClick(track_view, Qt.Key.Key_Space)  # and the next Space plays again
    try:
        assert ed.player.is_playing
    finally:
        ed.player.stop()


def test_shift_space_plays_the_selected_viseme(qtbot, animator, track_view):
    ed = animator
    doc, vp = ed.document, ed.window.timeline.view.viewport()
    qtbot.mouseClick(vp, Qt.MouseButton.LeftButton, pos=track_pos(ed, doc.track[6].time))
    assert list(ed.selection.indices) == [6]
    start, end = doc.track[6].span
    if end - start < 0.1:  # a short viseme plays with 50 ms either side
        start, end = start - 0.05, end + 0.05
    track_view.setFocus()
    seen = []
    ed.playhead.time_changed.connect(seen.append)
    qtbot.keyClick(track_view, Qt.Key.Key_Space, Qt.KeyboardModifier.ShiftModifier)
    try:
        assert ed.player.is_playing
        qtbot.waitUntil(lambda: len(seen) > 2 and seen[-1] > start + 0.02, timeout=3000)
        assert min(seen) >= start - 1e-6 and max(seen) <= end + 1e-6
        qtbot.waitUntil(lambda: not ed.player.is_playing, timeout=3000)  # the viseme played out
    finally:
        ed.player.stop()


def test_ctrl_l_and_ctrl_h_on_the_timeline_toggle_loop_and_half_speed(qtbot, animator, track_view):
    ed = animator
    window, player = ed.window, ed.player
    qtbot.keyClick(track_view, Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    assert window.loop_action.isChecked() and player.loop  # once: not toggled twice
    qtbot.keyClick(track_view, Qt.Key.Key_H, Qt.KeyboardModifier.ControlModifier)
    assert window.half_speed_action.isChecked() and player.speed == 0.5
    qtbot.keyClick(track_view, Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(track_view, Qt.Key.Key_H, Qt.KeyboardModifier.ControlModifier)
    assert not window.loop_action.isChecked() and not player.loop and player.speed == 1.0
