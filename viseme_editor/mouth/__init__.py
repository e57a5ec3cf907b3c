"""The 2D mouth: a pure pose function (``pose``, numpy only), sampling of solved curves at a time
(``track``, numpy only), the drawing of a mouth set each frame shows (``shapes``, numpy only), and
with Qt, imported on demand: QPainter drawing (``render``), the animator's mouth folders (``folder``)
and the image-per-frame export (``png_sequence``).

    from viseme_editor.mouth import mouth_pose, MouthTrack
    track = MouthTrack.from_result(result, phones=alignment.phones)
    pose = track.pose_at(0.91)          # == mouth_pose(trajectory sampled at 0.91 s)
"""

from .pose import CLOSED_APERTURE, PARAMETER_NAMES, REST, MouthPose, as_vector, mouth_pose, polygon_area, view_box
from .track import MouthTrack, intervals_from_keys, sample_trajectory

__all__ = ["CLOSED_APERTURE", "PARAMETER_NAMES", "REST", "MouthPose", "MouthTrack", "as_vector", "mouth_pose",
           "polygon_area", "intervals_from_keys", "sample_trajectory", "view_box"]
