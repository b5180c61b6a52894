"""Detection from video: landmark cleaning, following one person, the keypoint file, the CLI.

The pose model is replaced by scripted estimators that return synthetic landmarks, so that
these run without the ``detect`` extra; ``test_mediapipe_on_real_frames`` runs the real one
when it is installed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from eigenmotion import MotionFileError
from eigenmotion.cli import main
from eigenmotion.detect import (
    MEDIAPIPE_MIRROR,
    Decision,
    FollowOptions,
    MissingExtraError,
    PersonFollower,
    clean_landmarks,
    detect_frames,
    detect_pose,
    open_frames,
)
from eigenmotion.io.keypoints import LAYOUTS, read_keypoints
from eigenmotion.retarget import CANONICAL_JOINTS
from tests.conftest import bundled

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata" / "pose2sim-balancing"
W, H = 320, 240


def _body(cx: float, cy: float, size: float = 0.5) -> np.ndarray:
    """33 landmarks (normalised x, y, z, visibility) of a stick figure centred at (cx, cy), ``size``
    of the image tall: landmark k at a fixed offset, so that frames can be compared point by point."""
    k = np.arange(33)
    lm = np.zeros((33, 4))
    lm[:, 0] = cx + size * 0.3 * np.sin(k)
    lm[:, 1] = cy + size * (k / 32 - 0.5)
    lm[:, 3] = 0.9
    return lm


class Scripted:
    """A pose estimator that returns the given landmarks (or None) frame after frame."""

    def __init__(self, script):
        self.script = list(script)
        self.calls = 0
        self.closed = False

    def estimate(self, image):
        assert image.dtype == np.uint8 and image.shape[2] == 3
        out = self.script[self.calls]
        self.calls += 1
        return out

    def close(self):
        self.closed = True


def _frames(n):
    return (np.zeros((H, W, 3), np.uint8) for _ in range(n))


# --- landmarks --------------------------------------------------------------------------------


def test_clean_landmarks_drops_guesses_outside_the_image_and_non_finite_points():
    raw = _body(0.5, 0.5)[:, [0, 1, 3]]  # x, y, visibility
    raw[3, 0] = np.nan
    raw[4, 1] = 1.6  # far below the image: a guess at an unseen foot
    raw[5, 1] = 1.1  # just below: kept
    raw[6, 2] = 1.7
    out = clean_landmarks(raw)
    assert out.shape == (33, 4) and np.isfinite(out).all()
    assert out[3, 3] == 0 and out[4, 3] == 0 and out[5, 3] == pytest.approx(0.9) and out[6, 3] == 1.0
    np.testing.assert_allclose(out[10, :2], raw[10, :2])
    with pytest.raises(ValueError, match=r"frame 7: pose estimator returned shape \(17, 3\)"):
        clean_landmarks(np.zeros((17, 3)), "frame 7: ")


# --- following one person ---------------------------------------------------------------------


def _offer(f: PersonFollower, t: int, lm: np.ndarray) -> bool:
    return f.offer(t, lm[:, :2] * (W, H), lm[:, 3]).accepted


def test_follower_keeps_a_walking_person_and_rejects_a_jump_to_someone_else():
    f = PersonFollower(fps=30)
    assert all(_offer(f, t, _body(0.3 + 0.005 * t, 0.5)) for t in range(10))  # walks right
    assert not _offer(f, 10, _body(0.8, 0.5))  # another person, far to the right
    assert _offer(f, 11, _body(0.3 + 0.005 * 11, 0.5))  # the person again
    assert not _offer(f, 12, _body(0.355, 0.5, size=0.9))  # same place, much bigger: someone nearer


def test_follower_allows_more_motion_after_a_longer_gap_and_reacquires():
    lm0, lm1 = _body(0.3, 0.5), _body(0.42, 0.5)  # 0.12 of the image = about 0.4 body sizes apart
    f = PersonFollower(fps=30)
    assert _offer(f, 0, lm0) and not _offer(f, 1, lm1)
    f = PersonFollower(fps=30)  # the same displacement over 5 frames (1/6 s) is a plausible move
    assert _offer(f, 0, lm0) and _offer(f, 5, lm1)
    f = PersonFollower(fps=30, options=FollowOptions(reacquire_after=1.0))
    assert _offer(f, 0, lm0) and not _offer(f, 1, _body(0.9, 0.5))
    assert _offer(f, 40, _body(0.9, 0.5))  # over a second without the person: take who is there
    f = PersonFollower(fps=30, options=FollowOptions(max_jump=2.0))
    assert _offer(f, 0, lm0) and _offer(f, 1, _body(0.9, 0.5))
    with pytest.raises(ValueError, match="max_scale"):
        FollowOptions(max_scale=0.5)


def _facing(cx: float, flip: bool = False) -> np.ndarray:
    """A person's 33 landmarks with left limbs at +0.08 of the image from the midline, right
    at -0.08 (the left/right pairs of MediaPipe's order); ``flip`` exchanges the labels."""
    lm = _body(cx, 0.5)
    mirror = np.array(MEDIAPIPE_MIRROR)
    side = np.zeros(33)
    side[mirror < np.arange(33)] = -1.0  # the second of each pair (right)
    side[mirror > np.arange(33)] = 1.0
    lm[:, 0] = cx + 0.08 * side
    return lm[mirror] if flip else lm


def test_follower_swaps_a_left_right_flip_back():
    f = PersonFollower(fps=30, mirror=MEDIAPIPE_MIRROR)
    assert f.offer(0, _facing(0.5)[:, :2] * (W, H), np.full(33, 0.9)) == Decision(True, False)
    flipped = _facing(0.501, flip=True)
    assert f.offer(1, flipped[:, :2] * (W, H), np.full(33, 0.9)) == Decision(True, True)
    assert f.offer(2, _facing(0.502)[:, :2] * (W, H), np.full(33, 0.9)) == Decision(True, False)
    # without the permutation (or with unswap off) the flip is a jump of a shoulder width: rejected
    for g in (PersonFollower(fps=30), PersonFollower(30, FollowOptions(unswap=False), MEDIAPIPE_MIRROR)):
        assert g.offer(0, _facing(0.5)[:, :2] * (W, H), np.full(33, 0.9))
        assert not g.offer(1, flipped[:, :2] * (W, H), np.full(33, 0.9))


def test_detect_frames_writes_flipped_frames_with_their_labels_swapped_back():
    script = [_facing(0.4 + 0.002 * t, flip=t in (3, 4)) for t in range(6)]
    det = detect_frames(_frames(6), (W, H), Scripted(script), fps=30.0)
    assert det.swapped_frames == [3, 4] and det.rejected_frames == [] and det.rate == 1.0
    np.testing.assert_allclose(det.landmarks[3], _facing(0.406))
    assert "left and right swapped back in frames 3-4" in det.summary()


# --- the detection loop and its file ----------------------------------------------------------


def _script():
    """12 frames: a person moving right, nobody at 3-4, a far-away jump at 8."""
    script = [_body(0.3 + 0.01 * t, 0.5) for t in range(12)]
    script[3] = script[4] = None
    script[8] = _body(0.85, 0.4)
    return script


def test_detect_frames_follows_lists_missing_frames_and_reports_progress():
    est, calls = Scripted(_script()), []
    det = detect_frames(_frames(12), (W, H), est, fps=30.0, progress=lambda d, n: calls.append((d, n)), total=12)
    assert det.frames == 12 and est.calls == 12
    assert det.missing_frames == [3, 4, 8] and det.rejected_frames == [8]
    assert det.rate == pytest.approx(9 / 12)
    assert calls[0] == (1, 12) and calls[-1] == (12, 12) and len(calls) == 12
    assert "9/12 frames" in det.summary() and "3-4, 8" in det.summary()


def test_keypoint_file_is_read_as_it_is_one_entry_per_frame(tmp_path):
    det = detect_frames(_frames(12), (W, H), Scripted(_script()), fps=30.0)
    path = det.write(tmp_path / "sub" / "kp.json")
    assert not list(tmp_path.glob("sub/*.part"))
    frames = json.loads(path.read_text())
    assert len(frames) == 12 and frames[3]["landmarks"] == [] and frames[0]["image_size"] == [W, H]
    kp = read_keypoints(path, image_size=(W, H))  # layout guessed
    assert kp.layout == "mediapipe33" and kp.points.shape == (12, len(LAYOUTS["mediapipe33"]), 2)
    assert kp.missing_frames == [3, 4, 8]
    lm = _body(0.3 + 0.01 * 5, 0.5)
    col = list(kp.joints).index(CANONICAL_JOINTS.index("l_knee"))  # MediaPipe landmark 25
    np.testing.assert_allclose(kp.points[5, col], lm[25, :2] * (W, H), atol=0.01)  # 5 decimals in the file
    np.testing.assert_allclose(kp.confidence[5, col], 0.9)
    pts, vis = det.pixels()
    np.testing.assert_allclose(pts[5, 25], lm[25, :2] * (W, H))
    assert np.isnan(pts[3]).all() and (vis[3] == 0).all()


def test_nobody_detected_writes_nothing(tmp_path):
    det = detect_frames(_frames(4), (W, H), Scripted([None] * 4), fps=30.0, source="empty.mp4")
    assert det.rate == 0 and det.missing_frames == [0, 1, 2, 3]
    with pytest.raises(MotionFileError, match=r"empty\.mp4: no person detected in any of its 4 frames"):
        det.write(tmp_path / "kp.json")
    assert not list(tmp_path.iterdir())


def test_estimator_failure_names_the_frame():
    class Broken(Scripted):
        def estimate(self, image):
            if self.calls == 2:
                raise RuntimeError("graph error")
            return super().estimate(image)

    with pytest.raises(MotionFileError, match=r"clip\.mp4: frame 2: pose estimator failed \(graph error\)"):
        detect_frames(_frames(4), (W, H), Broken(_script()), source="clip.mp4")


# --- frame sources ----------------------------------------------------------------------------


def _video(path, n, fps=25.0):
    from eigenmotion.io.video import write_video

    return write_video((np.full((H, W, 3), 60 + 5 * t, np.uint8) for t in range(n)), path, fps)


def test_detect_pose_on_a_video_and_on_a_folder_of_frames(tmp_path):
    pytest.importorskip("av")
    plt = pytest.importorskip("matplotlib.pyplot")
    _video(tmp_path / "clip.mp4", 12)
    est = Scripted(_script())
    det = detect_pose(tmp_path / "clip.mp4", est)
    assert det.frames == 12 and det.fps == pytest.approx(25.0) and det.image_size == (W, H)
    assert det.missing_frames == [3, 4, 8] and not est.closed  # a caller's estimator is the caller's to close
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(5):
        plt.imsave(folder / f"f{t:03d}.png", np.full((H, W, 3), 40 * t, np.uint8))
    src = open_frames(folder)
    assert (src.frames, src.width, src.height, src.fps) == (5, W, H, None)
    images = list(src)
    assert images[2].shape == (H, W, 3) and images[2].dtype == np.uint8 and abs(int(images[2][0, 0, 0]) - 80) <= 1
    plt.imsave(folder / "f999.png", np.zeros((H // 2, W, 3), np.uint8))
    with pytest.raises(MotionFileError, match=rf"f999\.png: {W} x {H // 2} pixels, the first frame is {W} x {H}"):
        detect_pose(folder, Scripted(_script()))
    with pytest.raises(MotionFileError, match="no such video file or folder"):
        open_frames(tmp_path / "nothing.mp4")
    (tmp_path / "empty").mkdir()
    with pytest.raises(MotionFileError, match="folder holds no"):
        open_frames(tmp_path / "empty")


# --- command line -----------------------------------------------------------------------------


@pytest.fixture
def scripted_mediapipe(monkeypatch):
    """Replace MediaPipe Pose by a scripted estimator (set ``.script`` on the returned holder)."""
    import eigenmotion.detect.mediapipe_pose as mpp

    holder = type("Holder", (), {"script": []})()

    class Fake(Scripted):
        def __init__(self, video=True, min_detection=0.5, min_tracking=0.5):
            super().__init__(holder.script)

    monkeypatch.setattr(mpp, "MediaPipePose", Fake)
    return holder


def test_cli_detect_writes_the_file_and_prints_the_rate(tmp_path, capsys, scripted_mediapipe, monkeypatch):
    pytest.importorskip("av")
    monkeypatch.setenv("EIGENMOTION_PROGRESS", "1")  # bars on a captured stderr
    _video(tmp_path / "clip.mp4", 12)
    scripted_mediapipe.script = _script()
    assert main(["detect", str(tmp_path / "clip.mp4"), "-o", str(tmp_path / "kp.json")]) == 0
    out = capsys.readouterr()
    assert "detected a person in 9/12 frames (75.0 %)" in out.out and "3-4, 8" in out.out
    assert f"--keypoints {tmp_path / 'kp.json'} --fps 25 " in out.out
    assert "detecting [" in out.err and "12/12" in out.err
    assert read_keypoints(tmp_path / "kp.json", image_size=(W, H)).missing_frames == [3, 4, 8]
    scripted_mediapipe.script = [None] * 12
    assert main(["detect", str(tmp_path / "clip.mp4"), "-o", str(tmp_path / "none.json")]) == 2
    assert "no person detected" in capsys.readouterr().err and not (tmp_path / "none.json").exists()


def test_cli_detect_without_the_extra_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    pytest.importorskip("av")
    _video(tmp_path / "clip.mp4", 3)
    monkeypatch.setitem(sys.modules, "mediapipe", None)  # import mediapipe -> ImportError
    assert main(["detect", str(tmp_path / "clip.mp4"), "-o", str(tmp_path / "kp.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err == "eigenmotion: error: detecting people needs the 'detect' extra (MediaPipe Pose): "
        "pip install 'eigenmotion[detect]'"
    )
    assert not (tmp_path / "kp.json").exists()
    with pytest.raises(MissingExtraError):
        detect_pose(tmp_path / "clip.mp4")


@pytest.fixture(scope="module")
def walk_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("m") / "walk.npz"
    args = [
        "learn",
        "--activity",
        "walk",
        str(bundled("07_01")),
        str(bundled("08_01")),
        str(bundled("02_01")),
        "-o",
        str(out),
    ]
    assert main(args) == 0
    return out


def test_cli_track_video_detects_first(walk_model, tmp_path, capsys, scripted_mediapipe, monkeypatch):
    """``track MODEL --video FILE`` without keypoints: detection, tracking and the overlay video."""
    pytest.importorskip("av")
    monkeypatch.setenv("EIGENMOTION_PROGRESS", "1")  # bars on a captured stderr
    from eigenmotion.evaluation.protocol import synthetic_sequence
    from eigenmotion.io import write_camera
    from eigenmotion.io.video import read_video_frames, write_video

    seq = synthetic_sequence(bundled("07_01"), every=8)
    n, cam = 16, seq.camera
    uv = cam.project(seq.truth[:n])  # canonical joints' pixels
    script = []
    for t in range(n):
        lm = np.zeros((33, 4))
        lm[:, :2] = 0.5
        for i, name in LAYOUTS["mediapipe33"].items():
            lm[i, :2] = uv[t, CANONICAL_JOINTS.index(name)] / (cam.width, cam.height)
            lm[i, 3] = 0.95
        script.append(lm)
    script[6] = None
    scripted_mediapipe.script = script
    write_camera(tmp_path / "cam.json", cam)
    write_video((np.full((cam.height, cam.width, 3), 90, np.uint8) for _ in range(n)), tmp_path / "clip.mp4", 15.0)
    out = tmp_path / "out" / "walk"
    args = [
        "track",
        str(walk_model),
        "--camera",
        str(tmp_path / "cam.json"),
        "-o",
        str(out),
        "--video",
        str(tmp_path / "clip.mp4"),
        "--online",
    ]
    assert main(args) == 0
    printed = capsys.readouterr()
    assert "detected a person in 15/16 frames" in printed.out and "detecting [" in printed.err
    kp = read_keypoints(tmp_path / "out" / "walk_keypoints.json", image_size=(cam.width, cam.height))
    assert kp.missing_frames == [6]
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["frames"] == n and summary["missing_frames"] == [6] and summary["layout"] == "mediapipe33"
    assert len(list(read_video_frames(tmp_path / "out" / "walk_overlay.mp4"))) == n
    assert main(["track", str(walk_model), "--camera", str(tmp_path / "cam.json"), "-o", str(out)]) == 2
    assert "--keypoints" in capsys.readouterr().err


# --- the real detector ------------------------------------------------------------------------


def test_mediapipe_on_real_frames():
    pytest.importorskip("mediapipe")
    pytest.importorskip("av")
    if not REALDATA.is_dir():
        pytest.skip("the Pose2Sim balancing capture is not staged here")
    from eigenmotion.detect.mediapipe_pose import MediaPipePose

    src = open_frames(REALDATA / "videos" / "cam01.mp4")

    def first(k):
        for t, image in enumerate(src):
            if t >= k:
                return
            yield image

    est = MediaPipePose()
    try:
        det = detect_frames(first(5), (src.width, src.height), est, fps=src.fps)
    finally:
        est.close()
    assert det.frames == 5 and det.rate == 1.0
    pts, vis = det.pixels()
    # the person stands upright in the portrait image: nose above hips above ankles, all inside it
    nose, hip, ankle = pts[:, 0, 1].mean(), pts[:, [23, 24], 1].mean(), pts[:, [27, 28], 1].mean()
    assert nose < hip < ankle and 0 < nose and ankle < src.height
    assert vis[:, [11, 12, 23, 24]].min() > 0.5
    # close to OpenPose's BODY_25B detections of the same frames (tens of pixels on a 1920-pixel image)
    op = read_keypoints(REALDATA / "pose" / "cam01_json", "body25b")
    col = list(op.joints).index(CANONICAL_JOINTS.index("l_hip"))
    assert np.median(np.linalg.norm(op.points[:5, col] - pts[:, 23], axis=1)) < 60


def test_a_mediapipe_without_the_bundled_model_is_refused(monkeypatch, tmp_path):
    import types

    from eigenmotion.detect.mediapipe_pose import import_mediapipe

    fake = types.ModuleType("mediapipe")
    fake.__file__ = str(tmp_path / "mediapipe" / "__init__.py")
    fake.__version__ = "0.10.30"  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "mediapipe", fake)
    with pytest.raises(MissingExtraError, match=r"mediapipe 0\.10\.30 does not carry the pose_landmark_full model"):
        import_mediapipe()


def test_the_detector_start_up_noise_is_silenced_and_stderr_restored(capfd):
    import os

    from eigenmotion.detect.mediapipe_pose import _quiet_stderr

    with _quiet_stderr():
        os.write(2, b"graph log line\n")
    os.write(2, b"after\n")
    err = capfd.readouterr().err
    assert "graph log line" not in err and "after" in err
