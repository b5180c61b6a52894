"""Keypoint files and camera files: formats, mapping onto the canonical joints, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eigenmotion import MotionFileError
from eigenmotion.cameras import Camera
from eigenmotion.io import read_camera, write_camera
from eigenmotion.io.keypoints import LAYOUTS, read_keypoints
from eigenmotion.retarget import CANONICAL_JOINTS


def _coco(tmp_path, frames=4, skip=()):
    anns = []
    for t in range(frames):
        if t in skip:
            continue
        kp = np.zeros((17, 3))
        kp[:, 0] = 100 + t + np.arange(17)
        kp[:, 1] = 200 + np.arange(17)
        kp[:, 2] = 0.8
        kp[3, 2] = 0.0  # an undetected ear
        anns.append({"image_id": 10 + t, "keypoints": kp.reshape(-1).tolist()})
    p = tmp_path / "coco.json"
    p.write_text(json.dumps(anns))
    return p


def test_coco_maps_onto_canonical_joints_and_fills_missing_frames(tmp_path):
    kp = read_keypoints(_coco(tmp_path, skip=(2,)))
    assert kp.layout == "coco17"
    assert kp.points.shape == (4, len(LAYOUTS["coco17"]), 2)
    assert kp.missing_frames == [2]
    assert np.isnan(kp.points[2]).all()
    i = list(kp.joints).index(CANONICAL_JOINTS.index("l_knee"))
    np.testing.assert_allclose(kp.points[1, i], [100 + 1 + 13, 200 + 13])


def test_openpose_folder_picks_the_most_confident_person(tmp_path):
    for t in range(3):
        people = []
        for conf in (0.2, 0.9):
            kp = np.zeros((25, 3))
            kp[:, :2] = conf * 100
            kp[:, 2] = conf
            people.append({"pose_keypoints_2d": kp.reshape(-1).tolist()})
        (tmp_path / f"f_{t:04d}_keypoints.json").write_text(json.dumps({"people": people}))
    kp = read_keypoints(tmp_path)
    assert kp.layout == "body25" and kp.points.shape[0] == 3
    np.testing.assert_allclose(kp.points[0, 0], [90, 90])


def test_mediapipe_needs_image_size_and_33_landmarks(tmp_path):
    frame = {"landmarks": [{"x": 0.5, "y": 0.25, "visibility": 0.9}] * 33}
    p = tmp_path / "mp.json"
    p.write_text(json.dumps([frame, {"landmarks": []}]))
    with pytest.raises(MotionFileError, match="image size"):
        read_keypoints(p, "mediapipe33")
    kp = read_keypoints(p, "mediapipe33", image_size=(640, 480))
    np.testing.assert_allclose(kp.points[0, 0], [320, 120])
    assert kp.missing_frames == [1]
    p.write_text(json.dumps([{"landmarks": [{"x": 0.5, "y": 0.5}] * 20}]))
    with pytest.raises(MotionFileError, match="20 landmarks"):
        read_keypoints(p, "mediapipe33", image_size=(640, 480))


def test_keypoint_bad_input(tmp_path):
    p = tmp_path / "k.json"
    p.write_text('[{"image_id": 0, "keypoints": [1, 2, 3]}]')
    with pytest.raises(MotionFileError, match=r"k\.json: image_id 0: 3 numbers, a coco17 pose needs 51"):
        read_keypoints(p)
    p.write_text('{"something": 1}')
    with pytest.raises(MotionFileError, match="unknown keypoint layout"):
        read_keypoints(p)
    p.write_text("[{")
    with pytest.raises(MotionFileError, match="not JSON"):
        read_keypoints(p)


def test_nan_inf_and_null_keypoints_are_missing_detections(tmp_path):
    """Detectors write NaN (or null) for joints they did not find: those joints are missing, a
    frame with none left is a missing frame, and the rest of the file is read."""
    p = _coco(tmp_path, frames=3)
    anns = json.loads(p.read_text())
    anns[0]["keypoints"][5 * 3] = None  # l_shoulder x
    anns[0]["keypoints"][11 * 3 + 2] = None  # l_hip confidence
    anns[1]["keypoints"] = [None] * 51  # nothing at all in frame 1
    p.write_text(json.dumps(anns).replace("null", "NaN", 2))
    kp = read_keypoints(p)
    col = {CANONICAL_JOINTS[j]: i for i, j in enumerate(kp.joints)}
    assert np.isnan(kp.points[0, col["l_shoulder"]]).all() and kp.confidence[0, col["l_shoulder"]] == 0
    assert np.isnan(kp.points[0, col["l_hip"]]).all()
    assert np.isfinite(kp.points[0, col["r_hip"]]).all() and np.isfinite(kp.points[2]).all()
    assert kp.missing_frames == [1]


def test_keypoints_in_another_layout_or_empty_are_named(tmp_path):
    coco = _coco(tmp_path)
    with pytest.raises(MotionFileError, match="these are coco17 keypoints, not body25: give --layout coco17"):
        read_keypoints(coco, "body25")
    empty = tmp_path / "empty.json"
    for text in ("[]", "{}", '{"annotations": []}'):
        empty.write_text(text)
        with pytest.raises(MotionFileError, match=r"empty\.json: holds no keypoints"):
            read_keypoints(empty, "coco17")
    empty.write_text('[{"image_id": 0, "keypoints": ["a", "b"]}]')
    with pytest.raises(MotionFileError, match="flat list of numbers"):
        read_keypoints(empty)


def test_wrong_image_size_is_detected(tmp_path):
    kp = read_keypoints(_coco(tmp_path))
    kp.check_image(640, 480)
    with pytest.raises(MotionFileError, match="outside the camera's 64 x 48 image"):
        kp.check_image(64, 48)


@pytest.mark.parametrize("suffix", [".json", ".yml", ".toml"])
def test_camera_files_round_trip(tmp_path, suffix):
    cam = Camera.look_at([4, 1.2, 1], [0, 1, 0], 520, 800, 600)
    cam = Camera(cam.K, cam.R_cam_world, cam.t_cam_world, 800, 600, dist=[0.05, -0.01, 0.001, 0.0, 0.0], name="side")
    write_camera(tmp_path / f"c{suffix}", cam)
    back = read_camera(tmp_path / f"c{suffix}")
    pts = np.array([[0.1, 1.0, 0.2], [0.0, 0.2, -0.3]])
    np.testing.assert_allclose(back.project(pts), cam.project(pts), atol=1e-9)
    assert (back.width, back.height) == (800, 600)


def test_distorted_projection_jacobian():
    base = Camera.look_at([3, 1, 1], [0, 1, 0], 500)
    cam = Camera(base.K, base.R_cam_world, base.t_cam_world, dist=[0.2, -0.1, 0.01, -0.01, 0.05])
    pts = np.random.default_rng(0).normal(size=(6, 3)) * 0.4 + [0, 1, 0]
    _, jac, _ = cam.project_with_jacobian(pts)
    for k in range(3):
        d = np.zeros(3)
        d[k] = 1e-6
        np.testing.assert_allclose(jac[:, :, k], (cam.project(pts + d) - cam.project(pts - d)) / 2e-6, atol=1e-4)


def test_undistort_inverts_the_distortion_and_refuses_beyond_its_fold():
    base = Camera.look_at([3, 1, 1], [0, 1, 0], 500)
    cam = Camera(base.K, base.R_cam_world, base.t_cam_world, dist=[0.2, -0.1, 0.01, -0.01, 0.05])
    pts = np.random.default_rng(1).normal(size=(200, 3)) * 0.5 + [0, 1, 0]
    pc = cam.to_camera(pts)
    xy = cam.undistort(cam.project(pts))
    np.testing.assert_allclose(xy, pc[:, :2] / pc[:, 2:], atol=1e-10)
    rays = cam.pixel_rays(cam.project(pts))
    np.testing.assert_allclose(rays, pc / pc[:, 2:], atol=1e-10)  # through the point, scaled to depth 1
    plain = Camera(base.K, base.R_cam_world, base.t_cam_world)
    np.testing.assert_allclose(plain.undistort(plain.project(pts)), pc[:, :2] / pc[:, 2:], atol=1e-12)
    # strong barrel: the distorted radius r (1 + k1 r^2) peaks at r^2 = 1 / (3 |k1|) (here 272 px
    # from the centre); pixels beyond it are no ray's image
    barrel = Camera(base.K, base.R_cam_world, base.t_cam_world, dist=[-0.5])
    corner, middle = barrel.undistort(np.array([[630.0, 470.0], [330.0, 250.0]]))
    assert np.all(np.isnan(corner)) and np.all(np.isfinite(middle))
    grid = np.stack(np.meshgrid(np.arange(0, 640, 7.0), np.arange(0, 480, 7.0)), -1).reshape(-1, 2)
    xy = barrel.undistort(grid)
    ok = np.all(np.isfinite(xy), axis=1)
    assert ok.mean() > 0.5
    back = barrel.project(
        np.column_stack([xy[ok], np.ones(ok.sum())]) @ barrel.R_cam_world - barrel.R_cam_world.T @ barrel.t_cam_world
    )
    np.testing.assert_allclose(back, grid[ok], atol=1e-6)
    r = np.hypot(grid[:, 0] - 320, grid[:, 1] - 240)
    assert np.all(ok[r < 260]) and not np.any(ok[r > 280])


def test_bad_camera_files(tmp_path):
    p = tmp_path / "c.json"
    p.write_text(
        '{"K": [[500, 0, 320], [0, 500, 240], [0, 0, 1]], "R": [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "t": [0, 0, 1]}'
    )
    with pytest.raises(MotionFileError, match="impossible camera: R_cam_world must be a rotation"):
        read_camera(p)
    p.write_text(
        '{"K": [[-5, 0, 320], [0, 500, 240], [0, 0, 1]], "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 1]}'
    )
    with pytest.raises(MotionFileError, match="focal lengths must be positive"):
        read_camera(p)
    y = tmp_path / "c.yml"
    y.write_text("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1, 2 ]\n")
    with pytest.raises(MotionFileError, match="camera_matrix needs 9 numbers"):
        read_camera(y)


def test_dropped_joints_hide_in_runs():
    from eigenmotion.evaluation.protocol import hidden_runs

    mask = hidden_runs(np.random.default_rng(0), (300, 9), 0.3, 15)
    assert abs(mask.mean() - 0.3) < 0.03
    for j in range(9):  # every hidden stretch is at least a run long (runs may merge)
        edges = np.diff(np.concatenate([[0], mask[:, j].astype(int), [0]]))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        assert np.all(ends - starts >= 15)
