"""The pure pose function: geometry per viseme class, from the bundled viseme set's real means."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from viseme_editor.mouth import CLOSED_APERTURE, PARAMETER_NAMES, REST, MouthTrack, mouth_pose, polygon_area
from viseme_editor.mouth.track import intervals_from_keys, sample_trajectory
from viseme_editor.visemes import load_viseme_set

ROOT = Path(__file__).resolve().parents[1]
VS = load_viseme_set()


def mean_pose(name):
    return mouth_pose(dict(VS.visemes[name].mean))


def test_mouth_parameters_match_the_parameter_space():
    space = json.loads((ROOT / "resources/visemes/parameters.json").read_text())
    assert tuple(p["name"] for p in space["parameters"]) == PARAMETER_NAMES
    assert {p["name"]: p["rest"] for p in space["parameters"]} == dict(REST)


def test_mouth_pose_module_imports_no_qt():
    code = ("import sys, viseme_editor.mouth, viseme_editor.mouth.pose, viseme_editor.mouth.track; "
            "print([m for m in sys.modules if m.startswith(('PySide6', 'shiboken'))])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("name", ["P", "B", "M"])
def test_mouth_bilabials_close_the_lips(name):
    pose = mean_pose(name)
    # the inner contours touch everywhere: zero opening, zero area
    assert np.max(np.abs(pose.lower_inner_y - pose.upper_inner_y)) < 1e-12
    assert polygon_area(pose.inner) < 1e-12
    assert pose.opening_area == pytest.approx(0.0, abs=1e-12)
    # and the lips are still drawn: both have thickness
    assert polygon_area(pose.upper_lip) > 0.1 and polygon_area(pose.lower_lip) > 0.1


def test_mouth_lips_stay_closed_below_the_closure_bound_and_open_above():
    closed = mouth_pose({**dict(VS.visemes["M"].mean), "lip_aperture": CLOSED_APERTURE})
    undershoot = mouth_pose({**dict(VS.visemes["M"].mean), "lip_aperture": -0.05})  # solver undershoot, clipped
    opened = mouth_pose({**dict(VS.visemes["M"].mean), "lip_aperture": 0.1})
    assert closed.opening_height == 0.0 and undershoot.opening_height == 0.0
    assert opened.opening_height > 0.05


@pytest.mark.parametrize("name", ["F", "V"])
def test_mouth_labiodentals_put_the_lower_lip_under_the_upper_teeth(name):
    pose = mean_pose(name)
    incisal = pose.incisal_edge
    lower_top = pose.at_centre(pose.lower_inner_y)
    upper_edge = pose.at_centre(pose.upper_inner_y)
    # the lower lip's top edge is above (smaller y) the upper teeth's cutting edge: the teeth overlap it
    assert lower_top < incisal - 0.03
    # the upper lip clears the teeth: a band of upper teeth is visible above the lower lip
    assert upper_edge < lower_top - 0.005
    assert upper_edge < incisal - 0.05
    # unlike a bilabial, where the teeth are hidden behind closed lips
    m = mean_pose("M")
    assert m.at_centre(m.upper_inner_y) > m.incisal_edge


@pytest.mark.parametrize("name", ["UW", "W", "OW"])
def test_mouth_rounded_vowels_have_a_small_round_opening(name):
    pose, aa, rest = mean_pose(name), mean_pose("AA"), mouth_pose({})
    assert pose.opening_area > 0.0                          # open, not closed
    assert pose.opening_area < 0.3 * aa.opening_area        # small
    assert pose.half_width < 0.75 * rest.half_width         # corners drawn in
    aspect = pose.opening_width / pose.opening_height
    assert aspect < 2.0                                     # round, not a slit
    assert aspect < aa.opening_width / aa.opening_height


def test_mouth_aa_is_wide_open():
    aa = mean_pose("AA")
    areas = {n: mean_pose(n).opening_area for n in VS.visemes}
    assert max(areas, key=areas.get) == "AA"                # the widest opening of the set
    assert aa.opening_height > 0.6
    # the jaw drops: the lower teeth sit far below the upper teeth, and both show through the opening
    lower_teeth_top = aa.lower_teeth[:, 1].min()
    assert lower_teeth_top - aa.incisal_edge > 0.4
    assert aa.at_centre(aa.upper_inner_y) < aa.incisal_edge < aa.at_centre(aa.lower_inner_y)
    assert aa.jaw[:, 1].max() > mouth_pose({}).jaw[:, 1].max() + 0.3


def test_mouth_spread_vowel_is_wider_than_rounded():
    assert mean_pose("IY").half_width > mouth_pose({}).half_width > mean_pose("UW").half_width


def test_mouth_tongue_between_the_teeth_for_th():
    th, rest = mean_pose("TH"), mouth_pose({})
    tip = th.tongue[:, 1].min()
    assert tip < rest.tongue[:, 1].min()
    assert th.incisal_edge <= tip < th.lower_teeth[:, 1].min() + 0.05


def test_mouth_shapes_are_valid_for_random_vectors():
    rng = np.random.default_rng(5)
    for v in rng.uniform(-0.2, 1.2, size=(300, len(PARAMETER_NAMES))):
        pose = mouth_pose(v)
        assert np.all(pose.lower_inner_y >= pose.upper_inner_y - 1e-12)   # the lips never cross
        assert np.all(pose.upper_outer_y <= pose.upper_inner_y + 1e-12)
        assert np.all(pose.lower_outer_y >= pose.lower_inner_y - 1e-12)
        for poly in (pose.outer, pose.inner, pose.upper_teeth, pose.lower_teeth, pose.tongue, pose.jaw):
            assert np.all(np.isfinite(poly))
        assert np.all(pose.values >= 0) and np.all(pose.values <= 1)


def test_mouth_pose_inputs():
    assert mouth_pose({}) == mouth_pose(dict(REST))
    assert mouth_pose([REST[n] for n in PARAMETER_NAMES]) == mouth_pose({})
    assert mouth_pose({"jaw_open": 0.5, "not_drawn": 3.0}) == mouth_pose({"jaw_open": 0.5})
    assert mouth_pose([0.5], names=["jaw_open"]) == mouth_pose({"jaw_open": 0.5})
    with pytest.raises(ValueError, match="names"):
        mouth_pose([0.5, 0.1], names=["jaw_open"])
    with pytest.raises(ValueError, match="jaw_open"):
        mouth_pose({"jaw_open": float("nan")})


def test_mouth_track_samples_as_the_solver_does():
    traj = np.array([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]])
    assert np.array_equal(sample_trajectory(traj, 10.0, 0.1), traj[1])
    assert np.allclose(sample_trajectory(traj, 10.0, 0.05), [0.5, 0.5])
    assert np.array_equal(sample_trajectory(traj, 10.0, -1.0), traj[0])
    assert np.array_equal(sample_trajectory(traj, 10.0, 9.0), traj[2])
    track = MouthTrack(traj, 10.0, ("jaw_open", "lip_aperture"), [(0.0, 0.1, "M"), (0.1, 0.2, "AA")])
    assert track.label_at(0.05) == "M" and track.label_at(0.1) == "AA" and track.label_at(0.2) == "AA"
    assert track.label_at(0.5) == "" and track.label_at(-0.1) == ""
    assert track.pose_at(0.1) == mouth_pose({"jaw_open": 1.0, "lip_aperture": 0.0})
    with pytest.raises(ValueError, match="columns"):
        MouthTrack(traj, 10.0, ("jaw_open",))
    with pytest.raises(ValueError, match="fps"):
        MouthTrack(traj, 0.0, ("jaw_open", "lip_aperture"))


def test_mouth_track_labels_from_editor_keys():
    assert intervals_from_keys([(0.5, "AA"), (0.1, "M"), (0.9, "sil")], end=1.2) == (
        (0.0, 0.3, "M"), (0.3, 0.7, "AA"), (0.7, 1.2, "sil"))

    class Result:
        trajectory = np.zeros((13, 1))
        fps = 10.0
        parameter_names = ("jaw_open",)

    class Key:
        def __init__(self, time, label):
            self.time, self.label = time, label

    track = MouthTrack.from_result(Result(), keys=[Key(0.2, "P"), Key(0.6, "IY")])
    assert track.label_at(0.1) == "P" and track.label_at(0.5) == "IY" and track.label_at(1.2) == "IY"
