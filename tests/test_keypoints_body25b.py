"""OpenPose BODY_25B keypoints (COCO-17 order, then neck, head top, feet), and MediaPipe files
whose first frames have no detection."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from eigenmotion import MotionFileError
from eigenmotion.io.keypoints import LAYOUTS, read_keypoints
from eigenmotion.retarget import CANONICAL_JOINTS

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata" / "pose2sim-balancing"


def _pose(t: int) -> np.ndarray:
    """25 keypoints whose x encodes the keypoint index, y the frame."""
    kp = np.zeros((25, 3))
    kp[:, 0] = 10 * np.arange(25) + 1
    kp[:, 1] = 100 + t
    kp[:, 2] = 0.7
    return kp


def _column(kp, joint: str) -> int:
    return list(kp.joints).index(CANONICAL_JOINTS.index(joint))


def test_body25b_folder_maps_coco_order_neck_and_toes(tmp_path):
    for t in range(3):
        people = [] if t == 1 else [{"pose_keypoints_2d": _pose(t).reshape(-1).tolist()}]
        (tmp_path / f"cam.{t:04d}.json").write_text(json.dumps({"people": people}))
    kp = read_keypoints(tmp_path, "body25b")
    assert kp.layout == "body25b" and kp.points.shape == (3, len(LAYOUTS["body25b"]), 2)
    assert kp.missing_frames == [1]
    expected = {
        "head": 0,
        "l_shoulder": 5,
        "r_wrist": 10,
        "l_hip": 11,
        "r_hip": 12,
        "l_ankle": 15,
        "r_ankle": 16,
        "chest": 17,
        "l_toe": 19,
        "r_toe": 22,
    }
    for joint, index in expected.items():
        np.testing.assert_allclose(kp.points[2, _column(kp, joint)], [10 * index + 1, 102], err_msg=joint)
    # the same files read as BODY_25 put other points on the joints: the layout matters
    as25 = read_keypoints(tmp_path)
    assert as25.layout == "body25"
    assert as25.points[2, _column(as25, "l_hip")][0] != kp.points[2, _column(kp, "l_hip")][0]


def test_body25b_single_file_and_bad_input(tmp_path):
    p = tmp_path / "b.json"
    p.write_text(json.dumps([{"people": [{"pose_keypoints_2d": _pose(t).reshape(-1).tolist()}]} for t in range(2)]))
    kp = read_keypoints(p, "body25b")
    np.testing.assert_allclose(kp.points[1, _column(kp, "r_knee")], [141, 101])
    p.write_text(json.dumps([{"people": [{"pose_keypoints_2d": [1.0, 2.0, 0.5] * 24}]}]))
    with pytest.raises(MotionFileError, match=r"b\.json: frame 0: 72 numbers, a body25b pose needs 75"):
        read_keypoints(p, "body25b")
    with pytest.raises(MotionFileError, match="not mediapipe33"):
        read_keypoints(tmp_path, "mediapipe33")
    with pytest.raises(MotionFileError, match="unknown keypoint layout 'body25c'"):
        read_keypoints(tmp_path, "body25c")


def test_mediapipe_file_starting_without_detection_is_recognised(tmp_path):
    lm = {"x": 0.25, "y": 0.5, "visibility": 0.8}
    p = tmp_path / "mp.json"
    p.write_text(json.dumps([None, {"landmarks": []}, {"landmarks": [lm] * 33}]))
    kp = read_keypoints(p, image_size=(400, 200))
    assert kp.layout == "mediapipe33" and kp.missing_frames == [0, 1]
    np.testing.assert_allclose(kp.points[2, 0], [100, 100])
    np.testing.assert_allclose(kp.confidence[2], 0.8)


@pytest.mark.skipif(not REALDATA.is_dir(), reason="the Pose2Sim balancing capture is not staged here")
def test_pose2sim_body25b_detections_read():
    kp = read_keypoints(REALDATA / "pose" / "cam01_json", "body25b")
    assert kp.points.shape[0] == 100 and not kp.missing_frames
    # an upright person in a portrait image: head above hips above ankles
    head, hip, ankle = (np.nanmedian(kp.points[:, _column(kp, j), 1]) for j in ("head", "l_hip", "l_ankle"))
    assert head < hip < ankle
