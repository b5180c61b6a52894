"""Detecting one person's 2D keypoints in a video, for :func:`eigenmotion.io.read_keypoints`.

``detect_pose(video)`` runs MediaPipe Pose (the optional ``detect`` extra: ``pip install
'eigenmotion[detect]'``) on every frame, follows one person, and returns
:class:`Detections`, whose ``write(path)`` gives a ``mediapipe33`` keypoint file with one entry
per frame. The estimator is pluggable (anything with ``estimate(image)`` and ``close()``).
"""

from __future__ import annotations

from .detector import Detections, PoseEstimator, clean_landmarks, detect_frames, detect_pose
from .follow import MEDIAPIPE_MIRROR, Decision, FollowOptions, PersonFollower
from .frames import FrameSource, MissingExtraError, open_frames, read_image

__all__ = [
    "MEDIAPIPE_MIRROR",
    "Decision",
    "Detections",
    "FollowOptions",
    "FrameSource",
    "MissingExtraError",
    "PersonFollower",
    "PoseEstimator",
    "clean_landmarks",
    "detect_frames",
    "detect_pose",
    "open_frames",
    "read_image",
]
