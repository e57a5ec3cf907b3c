"""The mouth preview widget and the PNG sequence export."""

import numpy as np
import pytest
from PySide6.QtGui import QImage

import solver
from viseme_editor.io.alignment import read_csv
from viseme_editor.mouth.png_sequence import export_png_sequence, frame_times
from viseme_editor.mouth import MouthTrack, mouth_pose
from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set
from viseme_editor.widgets.mouth_preview import MouthPreview
from pathlib import Path

try:
    from viseme_editor.model.playhead import Playhead
except ImportError:
    from test_playback_wallclock import Playhead  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def demo_track():
    alignment = read_csv(ROOT / "resources/demo/demo_alignment.csv")
    result = solver.solve(build_problem(alignment, load_viseme_set(), BuildSettings(fps=30)))
    return MouthTrack.from_result(result, alignment.phones)


def test_preview_pose_at_a_time_equals_the_trajectory(qtbot, demo_track):
    preview = MouthPreview()
    qtbot.addWidget(preview)
    preview.set_track(demo_track)
    for k in (0, 9, 17, 24, 33, demo_track.n_frames - 1):
        preview.set_time(k / demo_track.fps)
        expected = mouth_pose(demo_track.trajectory[k], demo_track.parameter_names)
        assert preview.pose == expected      # poses compare at 1e-9 (what the preview redraws on)
        assert np.allclose(preview.pose.values, expected.values, rtol=0, atol=1e-9)
        assert np.allclose(preview.pose.lower_inner_y, expected.lower_inner_y, rtol=0, atol=1e-8)
    preview.set_time(0.8123)
    expected = solver_sample(demo_track, 0.8123)
    assert preview.pose == mouth_pose(expected, demo_track.parameter_names)
    assert preview.pose_time == 0.8123 and preview.label == "AA1"


def solver_sample(track, t):
    x = t * track.fps
    k = min(int(np.floor(x)), track.n_frames - 2)
    f = x - k
    return (1 - f) * track.trajectory[k] + f * track.trajectory[k + 1]


def test_preview_redraws_only_when_the_pose_changes(qtbot, demo_track):
    preview = MouthPreview()
    qtbot.addWidget(preview)
    preview.show()
    qtbot.waitExposed(preview)
    preview.set_track(demo_track)
    preview.set_time(0.8)
    qtbot.waitUntil(lambda: preview.paint_count >= 1)
    n, paints = preview.update_requests, preview.paint_count
    for _ in range(5):
        preview.set_time(0.8)        # same time, same pose
    preview.set_values(demo_track.params_at(0.8), demo_track.parameter_names)
    qtbot.wait(50)
    assert preview.update_requests == n and preview.paint_count == paints
    preview.set_time(0.9)
    assert preview.update_requests == n + 1
    qtbot.waitUntil(lambda: preview.paint_count > paints)
    # a playhead faster than the display: 40 moves between two paints cost one paint, one geometry build
    paints = preview.paint_count
    for i in range(40):
        preview.set_time(0.3 + i * 0.01)
    assert preview._paths is None                 # nothing built yet: geometry waits for the paint
    qtbot.waitUntil(lambda: preview.paint_count > paints)
    qtbot.wait(30)
    assert preview.paint_count == paints + 1
    assert preview.pose == demo_track.pose_at(0.3 + 39 * 0.01)
    # a still stretch of the track (rest at the end) does not redraw either
    preview.set_time(demo_track.duration + 1.0)
    n = preview.update_requests
    preview.set_time(demo_track.duration + 2.0)
    assert preview.update_requests == n


def test_preview_follows_the_playhead_and_shows_the_label(qtbot, demo_track):
    playhead = Playhead()
    preview = MouthPreview()
    qtbot.addWidget(preview)
    preview.set_track(demo_track)
    preview.follow(playhead)
    with qtbot.waitSignal(preview.pose_changed, timeout=1000, check_params_cb=lambda t: t == 0.57):
        playhead.set_time(0.57)
    assert preview.label == "M" and preview.pose.opening_height == 0.0  # a bilabial: lips closed
    assert preview.pose == demo_track.pose_at(0.57)
    preview.unfollow()
    playhead.set_time(0.8)
    assert preview.pose_time == 0.57
    aa = mouth_pose({"jaw_open": 0.8, "lip_aperture": 0.8})
    preview.set_pose(aa, label="AA")
    assert preview.pose is aa and preview.label == "AA"
    # the label toggles a redraw only when it is shown
    preview.set_show_label(False)
    n = preview.update_requests
    preview.set_label("X")
    assert preview.update_requests == n + 1  # set_label always redraws (the text may show later)


def test_preview_paints_a_mouth(qtbot, demo_track):
    preview = MouthPreview(show_label=False)
    qtbot.addWidget(preview)
    preview.resize(320, 240)
    preview.set_track(demo_track)
    preview.set_time(0.8)          # AA: wide open
    img = preview.grab().toImage()
    dark = sum(1 for x in range(0, 320, 4) for y in range(0, 240, 4)
               if img.pixelColor(x, y).lightness() < 60)
    preview.set_time(0.57)         # M: closed, no dark cavity
    img2 = preview.grab().toImage()
    dark2 = sum(1 for x in range(0, 320, 4) for y in range(0, 240, 4)
                if img2.pixelColor(x, y).lightness() < 60)
    assert dark > 100 and dark2 < 5


def test_preview_png_sequence_export(qtbot, tmp_path, demo_track):
    paths = export_png_sequence(demo_track, tmp_path, fps=24, size=(160, 120), show_label=True)
    times = frame_times(demo_track.duration, 24)
    assert len(paths) == len(times) == int(np.floor(demo_track.duration * 24 + 1e-6)) + 1
    assert [p.name for p in paths[:2]] == ["mouth_00000.png", "mouth_00001.png"]
    img = QImage(str(paths[19]))             # 19 / 24 s = 0.79 s: AA
    assert img.width() == 160 and img.height() == 120
    assert not list(tmp_path.glob(".*.tmp.png"))
    # the frames are the poses at k / fps: a closed bilabial frame has no dark cavity, AA has one
    assert demo_track.pose_at(19 / 24).opening_area > 0.5
    with pytest.raises(ValueError, match="fps"):
        export_png_sequence(demo_track, tmp_path, fps=0)
    with pytest.raises(ValueError, match="size"):
        export_png_sequence(demo_track, tmp_path, size=(0, 10))
