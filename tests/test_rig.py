"""Camera rigs: the Rig value and its one transform, the Qualisys / EasyMocap / TOML readers,
synchronised multi-camera keypoints, and the errors for bad rigs."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from eigenmotion.cameras import Camera
from eigenmotion.errors import MotionFileError
from eigenmotion.io import combine_views, read_cameras, read_rig, read_rig_keypoints, write_cameras
from eigenmotion.io.camera_files import _parse_opencv_yaml
from eigenmotion.io.keypoints import Keypoints2D
from eigenmotion.rig import UP_AXES, Rig, image_up_axis, up_rotation
from eigenmotion.triangulation import reprojection_errors, triangulate
from tests.conftest import DATA

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata" / "pose2sim-balancing"
QCA = DATA / "qualisys.qca.txt"


def _z_up_cameras():
    cams = [
        Camera.look_at([4.0, 0.5, 1.5], [0, 0, 1.0], 1000, 1280, 720, up=(0, 0, 1)),
        Camera.look_at([-0.5, 4.0, 1.6], [0, 0, 1.0], 1200, 1920, 1080, up=(0, 0, 1)),
        Camera.look_at([-3.0, -3.0, 2.5], [0, 0, 1.0], 800, 1280, 720, up=(0, 0, 1)),
    ]
    return [replace(c, name=n) for c, n in zip(cams, "abc", strict=True)]


# --------------------------------------------------------------------------- Rig
@pytest.mark.parametrize("up", UP_AXES)
def test_up_rotation_is_an_exact_rotation_taking_up_to_y(up):
    r = up_rotation(up)
    np.testing.assert_array_equal(r @ r.T, np.eye(3))
    assert np.linalg.det(r) == 1.0
    axis = np.zeros(3)
    axis["xyz".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
    np.testing.assert_array_equal(r @ axis, [0.0, 1.0, 0.0])
    assert set(np.abs(r).reshape(-1)) == {0.0, 1.0}  # a permutation: no rounding


def test_z_up_world_is_seen_as_the_trackers_y_up_world():
    np.testing.assert_array_equal(up_rotation("z") @ [1.0, 2.0, 3.0], [2.0, 3.0, 1.0])  # (x, y, z) -> (y, z, x)


def test_the_rigs_one_transform_keeps_every_projection():
    cams = _z_up_cameras()
    rig = Rig.from_cameras(cams, up="z", names=["a", "b", "c"])
    x = np.random.default_rng(0).normal(size=(20, 3)) * 0.4 + [0, 0, 1]
    xt = rig.to_tracking(x)
    np.testing.assert_allclose(rig.to_world(xt), x, atol=1e-12)
    assert np.all(xt[:, 1] > 0)  # the people stand on the tracker's floor, y up
    for world_cam, track_cam in zip(rig.cameras, rig.tracking_cameras(), strict=True):
        np.testing.assert_allclose(track_cam.project(xt), world_cam.project(x), atol=1e-9)
        np.testing.assert_allclose(rig.to_world(track_cam.center_world), world_cam.center_world, atol=1e-12)
    hom = rig.world_from_tracking @ np.c_[xt, np.ones(len(xt))].T
    np.testing.assert_allclose(hom[:3].T, x, atol=1e-12)
    # a translated tracking frame too
    moved = Rig(rig.cameras, rig.R_track_world, np.array([0.5, -1.0, 2.0]))
    np.testing.assert_allclose(moved.to_world(moved.to_tracking(x)), x, atol=1e-12)
    np.testing.assert_allclose(moved.tracking_cameras()[1].project(moved.to_tracking(x)), cams[1].project(x), atol=1e-9)


def test_rig_names_select_and_refuse_bad_rigs():
    cams = _z_up_cameras()
    rig = Rig.from_cameras(cams, up="z", names=["a", "b", "c"])
    assert rig.names == ("a", "b", "c") and len(rig) == 3
    assert rig.select(["c", "a"]).names == ("c", "a")
    with pytest.raises(KeyError, match="no camera named 'd'"):
        rig.camera("d")
    with pytest.raises(ValueError, match="at least two cameras"):
        Rig.from_cameras(cams[:1])
    with pytest.raises(ValueError, match="'a' given twice"):
        Rig.from_cameras(cams, names=["a", "b", "a"])
    with pytest.raises(ValueError, match="up must be one of"):
        Rig.from_cameras(cams, up="up")


def test_the_up_axis_is_read_off_upright_cameras():
    assert image_up_axis(_z_up_cameras()) == "z"
    y_up = [Camera.look_at([4, 1.5, 0], [0, 1, 0], 800), Camera.look_at([0, 1.5, 4], [0, 1, 0], 800)]
    assert image_up_axis(y_up) == "y"
    down = [Camera.look_at([4, 0, 1.5], [0, 0, 1.0], 800, up=(0, 0, -1))] * 2
    assert image_up_axis(down) == "-z"


# ---------------------------------------------------------------------- triangulation
def test_triangulation_undistorts_and_recovers_points():
    cams = [
        Camera(np.array([[1000, 0, 640], [0, 1002, 360], [0, 0, 1.0]]), c.R_cam_world, c.t_cam_world, dist=d)
        for c, d in zip(_z_up_cameras(), ([-0.2, 0.08, 0.001, -0.002, 0.01], None, [0.05, 0, 0, 0, 0]), strict=True)
    ]
    x = np.random.default_rng(1).normal(size=(6, 4, 3)) * 0.4 + [0, 0, 1]
    uv = np.stack([c.project(x) for c in cams])
    pc = cams[0].to_camera(x)
    np.testing.assert_allclose(cams[0].undistort(uv[0]), pc[..., :2] / pc[..., 2:], atol=1e-12)
    np.testing.assert_allclose(triangulate(cams, uv), x, atol=1e-9)
    assert np.nanmax(reprojection_errors(cams, triangulate(cams, uv), uv)) < 1e-6
    uv[1:, 0, 0] = np.nan  # seen by one camera only: not triangulated
    w = np.ones(uv.shape[:-1])
    w[0, 0, 1] = 0.0  # a zero weight is not a view
    w[1, 0, 1] = 0.0
    out = triangulate(cams, uv, w)
    assert np.isnan(out[0, 0]).all() and np.isnan(out[0, 1]).all()
    np.testing.assert_allclose(out[1:], x[1:], atol=1e-9)


# ---------------------------------------------------------------------- Qualisys
def test_qualisys_reader_converts_the_conventions():
    """The hand-written file holds two cameras built with look_at in a Z-up world (millimetres,
    sub-pixels, the video window offset by 20 and 10 pixels) and one inactive camera."""
    rig = read_rig(QCA)
    assert rig.names == ("cam_A", "cam_B") and rig.up == "z"
    a = rig.camera("cam_A")
    ref = Camera.look_at([3.0, -2.0, 1.8], [0, 0, 1.0], 1000, 1280, 720, up=(0, 0, 1))
    np.testing.assert_allclose(a.R_cam_world, ref.R_cam_world, atol=1e-12)
    np.testing.assert_allclose(a.center_world, [3.0, -2.0, 1.8], atol=1e-12)
    np.testing.assert_allclose(a.K, [[1000, 0, 643], [0, 1002, 355], [0, 0, 1]])
    np.testing.assert_allclose(a.dist, np.array([-0.064, 0.032, 0.0064, -0.0032, 0.0]) / 64)
    assert (a.width, a.height) == (1280, 720)
    # the point looked at is near the principal point, image up is the world's up
    uv = a.project(np.array([[0, 0, 1.0], [0, 0, 1.5]]))
    np.testing.assert_allclose(uv[0], [643, 355], atol=1e-9)
    assert uv[1, 1] < uv[0, 1]


def test_qualisys_video_resolution_scales_the_image(tmp_path):
    p = tmp_path / "scaled.qca.txt"
    p.write_text(QCA.read_text().replace('serial="cam_A"', 'serial="cam_A" video_resolution="720p"'))
    a, b = read_rig(p).cameras[0], read_rig(QCA).cameras[0]
    np.testing.assert_allclose(a.K[:2], b.K[:2] * 720 / 1080)
    assert (a.width, a.height) == (round(1280 * 2 / 3), 480)


@pytest.mark.skipif(not REALDATA.is_dir(), reason="the Pose2Sim balancing capture is not staged here")
def test_qualisys_reader_agrees_with_pose2sims_conversion():
    """Pose2Sim's own TOML conversion of the capture's .qca.txt: K, distortion, R and t of
    every camera agree to 1e-8 (the TOML's printed digits)."""
    rig = read_rig(REALDATA / "calibration" / "Calib.qca.txt")
    toml = read_cameras(REALDATA / "calibration" / "Calib_qualisys.toml")
    assert rig.names == tuple(c.name for c in toml) == ("cam_01", "cam_02", "cam_03", "cam_04")
    for ours, theirs in zip(rig.cameras, toml, strict=True):
        np.testing.assert_allclose(ours.K, theirs.K, rtol=0, atol=1e-8)
        np.testing.assert_allclose(ours.dist, theirs.dist, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ours.R_cam_world, theirs.R_cam_world, rtol=0, atol=1e-8)
        np.testing.assert_allclose(ours.t_cam_world, theirs.t_cam_world, rtol=0, atol=1e-8)
        assert (ours.width, ours.height) == (theirs.width, theirs.height) == (1088, 1920)
    # the TOML's world is Z up too: its cameras are upright about z
    assert read_rig(REALDATA / "calibration" / "Calib_qualisys.toml").up == "z"


# ---------------------------------------------------------------------- EasyMocap
def test_easymocap_pair_is_read_with_its_names_and_conventions():
    rig = read_rig(DATA / "easymocap")
    assert rig.names == ("01", "02") and rig.up == "z"
    assert any("twice the principal point" in n for n in rig.notes)
    a, b = rig.cameras
    np.testing.assert_allclose(a.K, [[1000, 0, 640], [0, 1002, 360], [0, 0, 1]])
    np.testing.assert_allclose(a.dist, [-0.12, 0.05, 0.001, -0.002, 0.0])
    assert b.dist is None and (a.width, a.height) == (1280, 720) and (b.width, b.height) == (1920, 1080)
    np.testing.assert_allclose(a.center_world, [4.0, 0.5, 1.5], atol=1e-9)
    np.testing.assert_allclose(b.center_world, [-0.5, 4.0, 1.6], atol=1e-9)
    assert read_rig(DATA / "easymocap" / "extri.yml").names == rig.names  # either file finds its partner


def test_easymocap_rotation_vector_alone_and_image_size(tmp_path):
    for name in ("intri.yml", "extri.yml"):
        (tmp_path / name).write_text((DATA / "easymocap" / name).read_text())
    extri = (tmp_path / "extri.yml").read_text()
    extri = re.sub(r"Rot_0\d: !!opencv-matrix\n(   .*\n)+?(?=T_)", "", extri)  # keep R_ (Rodrigues) only
    assert "Rot_" not in extri
    (tmp_path / "extri.yml").write_text(extri)
    intri = (tmp_path / "intri.yml").read_text() + "W_01: 1300\nH_01: 740\nW_02: 1920\nH_02: 1080\n"
    (tmp_path / "intri.yml").write_text(intri)
    rig, ref = read_rig(tmp_path), read_rig(DATA / "easymocap")
    for a, b in zip(rig.cameras, ref.cameras, strict=True):
        np.testing.assert_allclose(a.R_cam_world, b.R_cam_world, atol=1e-9)
    assert (rig.cameras[0].width, rig.cameras[0].height) == (1300, 740)
    assert not any("principal point" in n for n in rig.notes)


def test_opencv_yaml_sequences():
    d = _parse_opencv_yaml('%YAML:1.0\n---\nnames:\n   - "01"\n   - cam2\n\nother: [ a, "b" ]\nx: 3.5\n', "f.yml")
    assert d == {"names": ["01", "cam2"], "other": ["a", "b"], "x": 3.5}


def test_toml_and_json_rigs(tmp_path):
    cams = _z_up_cameras()
    write_cameras(tmp_path / "rig.toml", cams)
    write_cameras(tmp_path / "rig.json", cams)
    for name in ("rig.toml", "rig.json"):
        rig = read_rig(tmp_path / name)
        assert rig.up == "z" and len(rig) == 3
        np.testing.assert_allclose(rig.cameras[2].center_world, [-3, -3, 2.5], atol=1e-9)
    assert read_rig(tmp_path / "rig.toml", up="y").up == "y"


# ---------------------------------------------------------------------- bad rigs
def _without_transform_of_b(qca: str) -> str:
    head, tail = qca.split('serial="cam_B"')
    return head + 'serial="cam_B"' + re.sub(r"\n *<transform[^>]*/>", "", tail, count=1)


def _bad(tmp_path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_bad_rigs_get_one_error_naming_file_and_camera(tmp_path):
    qca = QCA.read_text()
    one = re.sub(r'    <camera active="1" model="Miqus Video" serial="cam_B".*?</camera>\n', "", qca, flags=re.S)
    cases = [
        (_bad(tmp_path, "one.qca.txt", one), "at least two cameras"),
        (_bad(tmp_path, "twice.qca.txt", qca.replace('serial="cam_B"', 'serial="cam_A"')), "'cam_A' given twice"),
        (_bad(tmp_path, "focal.qca.txt", qca.replace('focalLengthU="57600"', 'focalLengthU="-57600"')), "cam_B"),
        (_bad(tmp_path, "aspect.qca.txt", qca.replace('focalLengthU="57600"', 'focalLengthU="576000"')), "cam_B"),
        (_bad(tmp_path, "centre.qca.txt", qca.replace('centerPointU="24512.0"', 'centerPointU="245120.0"')), "cam_B"),
        (_bad(tmp_path, "nan.qca.txt", qca.replace('x="-2500.0"', 'x="nan"')), "cam_B"),
        (_bad(tmp_path, "word.qca.txt", qca.replace('x="-2500.0"', 'x="far"')), "cam_B"),
        (_bad(tmp_path, "rot.qca.txt", qca.replace('r11="-0.7071067811865475"', 'r11="0.3"')), "cam_B"),
        (_bad(tmp_path, "notransform.qca.txt", _without_transform_of_b(qca)), ""),
        (_bad(tmp_path, "broken.qca.txt", qca[:400]), "XML"),
        (_bad(tmp_path, "other.xml", "<?xml version='1.0'?><svg/>"), "<svg>"),
        (_bad(tmp_path, "none.qca.txt", "<calibration><cameras/></calibration>"), "no active"),
        (_bad(tmp_path, "rig.txt", "hello"), "unknown rig format"),
        (tmp_path / "missing.toml", "not found"),
        (
            _bad(
                tmp_path,
                "one.toml",
                '[cam_0]\nname = "a"\nsize = [640, 480]\nmatrix = [[500, 0, 320], [0, 500, 240], [0, 0, 1]]\n',
            ),
            "at least two",
        ),
        (
            _bad(
                tmp_path,
                "centre.toml",
                '[a]\nname = "a"\nsize = [640, 480]\nmatrix = [[500, 0, 3200], [0, 500, 240], [0, 0, 1]]\n[b]\nname = "b"\nsize = [640, 480]\nmatrix = [[500, 0, 320], [0, 500, 240], [0, 0, 1]]\n',
            ),
            "camera 'a'",
        ),
        (
            _bad(
                tmp_path,
                "neg.toml",
                '[a]\nname = "a"\nsize = [640, 480]\nmatrix = [[-500, 0, 320], [0, 500, 240], [0, 0, 1]]\n',
            ),
            "camera 'a'",
        ),
    ]  # (file, what the message must say)
    (tmp_path / "emo").mkdir()
    (tmp_path / "emo" / "intri.yml").write_text((DATA / "easymocap" / "intri.yml").read_text())
    cases.append((tmp_path / "emo", "extri.yml"))
    (tmp_path / "emo2").mkdir()
    (tmp_path / "emo2" / "intri.yml").write_text((DATA / "easymocap" / "intri.yml").read_text().replace("K_02", "K_03"))
    (tmp_path / "emo2" / "extri.yml").write_text((DATA / "easymocap" / "extri.yml").read_text())
    cases.append((tmp_path / "emo2", "K_02"))
    for path, what in cases:
        with pytest.raises(MotionFileError) as info:
            read_rig(path)
        message = str(info.value)
        assert "\n" not in message
        assert path.name in message, message
        assert what in message, message
    with pytest.raises(MotionFileError, match="unknown up axis"):
        read_rig(QCA, up="upwards")


def test_the_up_axis_must_be_clear(tmp_path):
    rolled = [
        replace(Camera.look_at([4, 0, 1.5], [0, 0, 1.0], 800, up=u), name=str(i))
        for i, u in enumerate(((0, 0, 1), (0, 1, 0), (0, 1, 1)))
    ]
    write_cameras(tmp_path / "rolled.toml", rolled)
    with pytest.raises(MotionFileError, match="cannot tell the world's up axis"):
        read_rig(tmp_path / "rolled.toml")
    assert read_rig(tmp_path / "rolled.toml", up="z").up == "z"


# ---------------------------------------------------------------------- keypoints of several cameras
def _kp(t: int, missing=(), layout="coco17", k=13) -> Keypoints2D:
    pts = np.random.default_rng(t).uniform(100, 500, size=(t, k, 2))
    conf = np.full((t, k), 0.9)
    pts[list(missing)] = np.nan
    conf[list(missing)] = 0.0
    return Keypoints2D(pts, conf, np.arange(k), layout, list(missing))


def test_views_with_the_same_frames_combine():
    rk = combine_views({"a": _kp(10), "b": _kp(10, missing=[3, 4])})
    assert rk.points.shape == (2, 10, 13, 2) and rk.cameras == ("a", "b") and not rk.notes
    assert rk.missing_frames == {"a": [], "b": [3, 4]}
    np.testing.assert_array_equal(rk.frames_seen, [2, 2, 2, 1, 1, 2, 2, 2, 2, 2])
    np.testing.assert_array_equal(rk.view("b").points, _kp(10, missing=[3, 4]).points)


def test_trailing_frames_without_detection_are_left_out():
    rk = combine_views({"a": _kp(10), "b": _kp(12, missing=[10, 11])})
    assert rk.n_frames == 10 and rk.missing_frames["b"] == []
    assert "camera 'b': its last 2 frames hold no detection" in rk.notes[0]


def test_views_that_disagree_are_refused_naming_the_camera():
    with pytest.raises(MotionFileError, match=r"b\.json: camera 'b': 12 frames, camera 'a' \(a\.json\) 10"):
        combine_views({"a": _kp(10), "b": _kp(12)}, {"a": "a.json", "b": "b.json"})
    other = _kp(10)
    other = Keypoints2D(other.points, other.confidence, other.joints + 1, "body25", [])
    with pytest.raises(MotionFileError, match="camera 'b': body25 keypoints, camera 'a' has coco17"):
        combine_views({"a": _kp(10), "b": other})
    with pytest.raises(ValueError, match="at least two cameras"):
        combine_views({"a": _kp(10)})
    with pytest.raises(MotionFileError, match="no keypoint is detected"):
        combine_views({"a": _kp(3, missing=[0, 1, 2]), "b": _kp(3, missing=[0, 1, 2])})


def _coco(path: Path, frames: int, missing=()) -> Path:
    rng = np.random.default_rng(frames)
    anns = []
    for t in range(frames):
        kp = [v for _ in range(17) for v in (*rng.uniform(100, 400, 2).tolist(), 0.0 if t in missing else 0.9)]
        anns.append({"image_id": t, "keypoints": kp})
    path.write_text(json.dumps(anns))
    return path


def test_keypoint_files_per_camera(tmp_path):
    a, b = _coco(tmp_path / "a.json", 6), _coco(tmp_path / "b.json", 6, missing=[2])
    rk = read_rig_keypoints([("cam_a", a), ("cam_b", b)])
    assert rk.layout == "coco17" and rk.missing_frames["cam_b"] == [2] and rk.n_frames == 6
    (tmp_path / "bad.json").write_text("{ not json")
    with pytest.raises(MotionFileError, match=r"bad\.json.*camera 'cam_b': not JSON"):
        read_rig_keypoints([("cam_a", a), ("cam_b", tmp_path / "bad.json")])
    with pytest.raises(MotionFileError, match="camera 'cam_a' is given two keypoint sources"):
        read_rig_keypoints([("cam_a", a), ("cam_a", b)])


@pytest.mark.skipif(not REALDATA.is_dir(), reason="the Pose2Sim balancing capture is not staged here")
def test_the_real_capture_reads_as_one_rig_of_four_cameras():
    rig = read_rig(REALDATA / "calibration" / "Calib.qca.txt")
    rk = read_rig_keypoints([(n, REALDATA / "pose" / f"cam0{i + 1}_json") for i, n in enumerate(rig.names)], "body25b")
    # cameras 3 and 4 hold two empty files more (del_*.json, after the others in name order)
    assert rk.n_frames == 100 and len(rk.notes) == 2
    assert (rk.frames_seen == 4).all()
    # triangulated through the rig, the detections reproject within tens of pixels (frame 10,
    # confident joints: the README's ~12 px mean)
    pts = np.where((rk.confidence >= 0.3)[..., None], rk.points, np.nan)[:, 10]
    x = triangulate(rig.cameras, pts, rk.confidence[:, 10])
    err = reprojection_errors(rig.cameras, x, pts)
    assert np.nanmean(err) < 20.0
    assert 0.7 < np.nanmedian(x[:, 2]) < 1.3  # the world is Z up: the body's middle about 1 m up
