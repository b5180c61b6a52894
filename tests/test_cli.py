"""The command line on the bundled data: learn, sample, report, evaluate, track."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from eigenmotion import load_motion
from eigenmotion.cli import main
from eigenmotion.io import write_camera
from eigenmotion.models import MotionModel
from tests.conftest import bundled


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("m") / "walk.npz"
    args = [
        "learn",
        "--activity",
        "walk",
        str(bundled("07_01")),
        str(bundled("07_02")),
        str(bundled("08_01")),
        str(bundled("02_01")),
        "-o",
        str(out),
    ]
    assert main(args) == 0
    return out


def test_learn_writes_a_loadable_model(model_file):
    model = MotionModel.load(model_file)
    assert model.activity == "walk" and model.n_components >= 1


def test_learn_reports_each_bad_cycle_and_keeps_them_on_request(tmp_path, capsys):
    names = ("07_12", "07_01", "07_02", "07_03", "07_04", "07_06", "08_01", "08_02", "02_01")
    paths = [str(bundled(n)) for n in names]
    assert main(["learn", "--activity", "walk", *paths, "-o", str(tmp_path / "a.npz")]) == 0
    err = capsys.readouterr().err
    assert "rejected the cycle of 07_12 frames" in err and "reconstruction outlier" in err
    assert main(["learn", "--activity", "walk", *paths, "-o", str(tmp_path / "b.npz"), "--keep-outliers"]) == 0
    assert "kept the cycle of 07_12" in capsys.readouterr().err
    kept = {t["trial"] for t in MotionModel.load(tmp_path / "b.npz").training}
    assert "07_12" in kept and "07_12" not in {t["trial"] for t in MotionModel.load(tmp_path / "a.npz").training}


def test_sample_is_seeded_and_playable(model_file, tmp_path):
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    assert main(["sample", str(model_file), "-o", str(a), "--seed", "3", "--cycles", "2"]) == 0
    assert main(["sample", str(model_file), "-o", str(b), "--seed", "3", "--cycles", "2"]) == 0
    assert a.read_text() == b.read_text()
    m = load_motion(a)
    assert len(m) > 60 and np.isfinite(m.positions()).all()


def test_report_writes_figures(model_file, tmp_path):
    assert main(["report", str(model_file), "-o", str(tmp_path / "fig")]) == 0
    names = {p.name for p in (tmp_path / "fig").glob("*.png")}
    assert {
        "q_curve.png",
        "style_alpha12.png",
        "eigen_motions_legs.png",
        "samples_near_far.png",
        "samples_alpha_plane.png",
        "pose_pca_contrast.png",
    } <= names


def test_evaluate_json_and_npz(model_file, tmp_path):
    out = tmp_path / "ev.json"
    args = [
        "evaluate",
        str(model_file),
        str(bundled("07_01")),
        "--every",
        "4",
        "--json",
        str(out),
        "--output",
        str(tmp_path / "npz"),
    ]
    assert main(args) == 0
    res = json.loads(out.read_text())
    for key in ("mean_2d_px", "mean_3d_mm", "mean_angle_rad", "frames", "tracking_fps", "sequences"):
        assert key in res
    assert "fps" not in res and res["sequences"][0]["fps"] == 30.0  # the frame rate, per sequence
    assert res["frames"] == 79 and res["mean_3d_mm"] < 200
    assert 0.0 <= res["sequences"][0]["outside_model_fraction"] <= 1.0
    z = np.load(tmp_path / "npz" / "07_01.npz")
    assert z["joints3d"].shape == z["joints3d_true"].shape == (79, 19, 3)
    assert "lfemur" in list(z["joint_names"])
    assert z["outside_model"].shape == (79,) and z["outside_model"].dtype == bool


def _write_coco(path, uv):
    """COCO-17 annotations (one per frame, confidence 0.9) of canonical joint pixels (T, 19, 2)."""
    from eigenmotion.io.keypoints import LAYOUTS
    from eigenmotion.retarget import CANONICAL_JOINTS

    anns = []
    for t in range(len(uv)):
        kp = np.zeros((17, 3))
        for i, name in LAYOUTS["coco17"].items():
            kp[i] = [*uv[t, CANONICAL_JOINTS.index(name)], 0.9]
        anns.append({"image_id": t, "keypoints": kp.reshape(-1).tolist()})
    path.write_text(json.dumps(anns))


def _track_walk(model_file, tmp_path, *extra):
    """``track`` a walk's COCO keypoints (07_01 seen by the protocol's camera, 30 fps): the
    synthetic sequence and the written JSON summary."""
    from eigenmotion.evaluation.protocol import synthetic_sequence

    seq = synthetic_sequence(bundled("07_01"), every=4)
    write_camera(tmp_path / "cam.json", seq.camera)
    _write_coco(tmp_path / "kp.json", seq.camera.project(seq.truth))
    args = [
        "track",
        str(model_file),
        "--keypoints",
        str(tmp_path / "kp.json"),
        "--camera",
        str(tmp_path / "cam.json"),
        "-o",
        str(tmp_path / "out" / "walk"),
        "--fps",
        "30",
        *extra,
    ]
    assert main(args) == 0
    return seq, json.loads((tmp_path / "out" / "walk.json").read_text())


def test_track_from_coco_keypoints(model_file, tmp_path, capsys):
    from eigenmotion.evaluation.protocol import procrustes_aligned

    seq, summary = _track_walk(model_file, tmp_path)
    assert summary["frames"] == seq.n_frames and summary["layout"] == "coco17"
    assert len(load_motion(tmp_path / "out" / "walk.bvh")) == seq.n_frames
    # the tracked 3D against the truth (mean over frames and joints, mm). Measured: tracked 29.8
    # pelvis-aligned, 10.2 Procrustes-aligned, 217 absolute (a body 5 % small, 21 cm nearer the
    # camera); broken trackers with the tracked root: the model's mean pose 165 / 138 / 294, its mean
    # motion at the tracked phases (no style) 42 / 22 / 219, the truth's own average pose 90 / 90 / 90,
    # the tracked frames shifted by half the sequence 131 / 133 / 1788
    joints = np.array(summary["joints3d"])
    assert joints.shape == seq.truth.shape
    pelvis_aligned = np.linalg.norm((joints - joints[:, :1]) - (seq.truth - seq.truth[:, :1]), axis=-1).mean()
    procrustes = np.linalg.norm(procrustes_aligned(joints, seq.truth) - seq.truth, axis=-1).mean()
    absolute = np.linalg.norm(joints - seq.truth, axis=-1).mean()
    assert pelvis_aligned < 0.045 and procrustes < 0.016 and absolute < 0.3
    # a walk through a walk model: per-frame flags, few of them set, and no warning
    flags = summary["outside_model"]
    assert len(flags) == seq.n_frames and all(isinstance(f, bool) for f in flags)
    assert summary["outside_model_fraction"] == pytest.approx(np.mean(flags)) and np.mean(flags) <= 0.05
    assert "outside the walk model" not in capsys.readouterr().err


def test_track_warns_when_frames_are_outside_the_model(model_file, tmp_path, capsys, monkeypatch):
    from eigenmotion.cli import commands
    from eigenmotion.tracking import CALIBRATION, outside_model

    # thresholds no walk can meet (every score far below its calibrated value counts as evidence):
    # the flags, the warning and the shaded overlay go through the command
    strict = replace(CALIBRATION, style=-50.0, phase=-1.0, residual=-1.0, angles=-1.0, restarts=-1.0)
    monkeypatch.setattr(commands, "outside_model", lambda *a, **k: outside_model(*a, **k, thresholds=strict))
    _, summary = _track_walk(model_file, tmp_path, "--overlay")
    assert summary["outside_model_fraction"] == 1.0 and all(summary["outside_model"])
    err = capsys.readouterr().err
    assert "100 % of the frames look outside the walk model (frames 0-" in err
    assert (tmp_path / "out" / "walk_overlay.png").exists()


def test_track_rejects_wrong_image_size(model_file, tmp_path, capsys):
    cam = {
        "K": [[50, 0, 32], [0, 50, 24], [0, 0, 1]],
        "R": np.eye(3).tolist(),
        "t": [0, 0, 5],
        "width": 64,
        "height": 48,
    }
    (tmp_path / "cam.json").write_text(json.dumps(cam))
    kp = np.zeros((17, 3))
    kp[:, :2] = 400
    kp[:, 2] = 1
    (tmp_path / "kp.json").write_text(json.dumps([{"image_id": 0, "keypoints": kp.reshape(-1).tolist()}]))
    code = main(
        [
            "track",
            str(model_file),
            "--keypoints",
            str(tmp_path / "kp.json"),
            "--camera",
            str(tmp_path / "cam.json"),
            "-o",
            str(tmp_path / "o"),
        ]
    )
    assert code == 2
    assert "wrong image size" in capsys.readouterr().err


def test_overlay_on_video_frames(tmp_path):
    import matplotlib.pyplot as plt

    from eigenmotion.cameras import Camera
    from eigenmotion.retarget import canonical_skeleton
    from eigenmotion.viz.report import frame_images, overlay_frames

    for t in range(3):
        plt.imsave(tmp_path / f"f{t}.png", np.full((48, 64, 3), 0.5))
    skel = canonical_skeleton()
    joints = np.repeat(skel.rest_positions()[None] + [0, 1.0, 0], 3, axis=0)
    cam = Camera.look_at([5, 1, 0], [0, 1, 0], 30, 64, 48)
    written = overlay_frames(cam, joints, None, skel.parents, frame_images(tmp_path), tmp_path / "out")
    assert len(written) == 3
    img = plt.imread(written[0])
    assert img.shape[:2] == (48, 64)
    assert np.abs(img[..., :3] - 0.5).max() > 0.1  # the skeleton was drawn over the frame
    # frames flagged outside the model are shaded red; the others are not
    shaded = overlay_frames(
        cam, joints, None, skel.parents, frame_images(tmp_path), tmp_path / "flag", flagged=[True, False]
    )
    red = [plt.imread(p)[..., 0].mean() - plt.imread(p)[..., 2].mean() for p in shaded]
    assert red[0] > 0.05 and abs(red[1]) < 0.02 and abs(red[2]) < 0.02


def _gray_video(path, n, width, height, fps=30.0):
    from eigenmotion.io.video import write_video

    return write_video((np.full((height, width, 3), 100 + t, np.uint8) for t in range(n)), path, fps)


def test_video_round_trip(tmp_path):
    from eigenmotion.io.video import read_video_frames, video_info

    _gray_video(tmp_path / "v.mp4", 12, 64, 48)
    info = video_info(tmp_path / "v.mp4")
    assert (info["width"], info["height"], info["frames"]) == (64, 48, 12)
    assert info["fps"] == pytest.approx(30.0)
    frames = list(read_video_frames(tmp_path / "v.mp4"))
    assert len(frames) == 12 and frames[0].shape == (48, 64, 3) and frames[0].dtype == np.uint8
    assert abs(float(frames[5].mean()) - 105) < 4  # lossy, but the content survives
    assert not list(tmp_path.glob("*.part*"))  # written through a temporary file


def test_bad_video_files_get_clear_errors(tmp_path):
    from eigenmotion.errors import MotionFileError
    from eigenmotion.io.video import read_video_frames, video_info

    with pytest.raises(MotionFileError, match="no such video"):
        video_info(tmp_path / "missing.mp4")
    (tmp_path / "junk.mp4").write_text("not a video\n")
    with pytest.raises(MotionFileError, match=r"junk\.mp4"):
        list(read_video_frames(tmp_path / "junk.mp4"))


def test_track_draws_the_overlay_on_a_video(model_file, tmp_path):
    from eigenmotion.evaluation.protocol import synthetic_sequence
    from eigenmotion.io.video import read_video_frames

    seq = synthetic_sequence(bundled("07_01"), every=8)
    n = 20
    write_camera(tmp_path / "cam.json", seq.camera)
    _write_coco(tmp_path / "kp.json", seq.camera.project(seq.truth[:n]))
    _gray_video(tmp_path / "clip.mp4", n, seq.camera.width, seq.camera.height, fps=15.0)
    args = [
        "track",
        str(model_file),
        "--keypoints",
        str(tmp_path / "kp.json"),
        "--camera",
        str(tmp_path / "cam.json"),
        "-o",
        str(tmp_path / "out" / "walk"),
        "--video",
        str(tmp_path / "clip.mp4"),
        "--online",
    ]
    assert main(args) == 0
    summary = json.loads((tmp_path / "out" / "walk.json").read_text())
    assert summary["fps"] == pytest.approx(15.0)  # taken from the video
    drawn = list(read_video_frames(tmp_path / "out" / "walk_overlay.mp4"))
    assert len(drawn) == n and drawn[0].shape == (seq.camera.height, seq.camera.width, 3)
    assert np.abs(drawn[3].astype(float) - 103).max() > 60  # the skeleton was drawn over the frame
    assert (tmp_path / "out" / "walk_overlay.png").exists()
    both = [*args, "--frames", str(tmp_path)]
    assert main(both) == 2


@pytest.fixture(scope="module")
def walk_run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("wr") / "walkrun.npz"
    walks = [f"walk={bundled(n)}" for n in ("08_01", "08_02", "07_03")]
    runs = [f"run={bundled(n)}" for n in ("09_01", "09_02", "09_03")]
    assert main(["learn", "--activity", "walk+run", *walks, *runs, "-o", str(out)]) == 0
    return out


def test_recognise_the_activity_of_held_out_trials(walk_run_file, capsys):
    assert (
        main(["recognise", str(walk_run_file), str(bundled("07_04")), str(bundled("09_05")), "--by", "activity"]) == 0
    )
    lines = capsys.readouterr().out.splitlines()
    assert any("07_04" in ln and "activity walk" in ln for ln in lines)
    assert any("09_05" in ln and "activity run" in ln for ln in lines)


def test_track_with_a_walk_run_model_reports_activity_segments(walk_run_file, tmp_path):
    seq, summary = _track_walk(walk_run_file, tmp_path)
    segs = summary["activity_segments"]
    assert segs[0]["start"] == 0 and segs[-1]["end"] == seq.n_frames
    walking = sum(s["end"] - s["start"] for s in segs if s["activity"] == "walk")
    assert walking > 0.8 * seq.n_frames  # a walk is recognised as walking


def _walk_files(tmp_path, camera: dict | None, frames: int = 45):
    """07_01's first frames (30 fps) as COCO keypoints, and a camera file holding ``camera``."""
    from eigenmotion.evaluation.protocol import synthetic_sequence

    seq = synthetic_sequence(bundled("07_01"), every=4)
    _write_coco(tmp_path / "kp.json", seq.camera.project(seq.truth[:frames]))
    if camera is not None:
        (tmp_path / "cam.json").write_text(json.dumps(camera))
    return seq, frames


def test_track_with_intrinsics_only_estimates_the_camera_and_the_body(model_file, tmp_path):
    from eigenmotion.cameras import Camera
    from eigenmotion.shape import stature

    seq, n = _walk_files(tmp_path, None)
    (tmp_path / "cam.json").write_text(json.dumps({"K": seq.camera.K.tolist(), "width": 640, "height": 480}))
    height = stature(seq.truth_canonical.skeleton)
    args = [
        "track",
        str(model_file),
        "--keypoints",
        str(tmp_path / "kp.json"),
        "--camera",
        str(tmp_path / "cam.json"),
        "-o",
        str(tmp_path / "out" / "walk"),
        "--fps",
        "30",
        "--height",
        f"{height:.3f}",
    ]
    assert main(args) == 0
    summary = json.loads((tmp_path / "out" / "walk.json").read_text())
    assert summary["camera_estimated"] and not summary["intrinsics_guessed"]
    assert summary["body"]["estimated"] and summary["body"]["stature_m"] == pytest.approx(height, abs=0.005)
    assert any("camera pose estimated" in note for note in summary["notes"])
    d = summary["camera"]
    cam = Camera(np.array(d["K"]), np.array(d["R"]), np.array(d["t"]), d["width"], d["height"])
    assert cam.center_world[1] == pytest.approx(seq.camera.center_world[1], abs=0.1)
    joints = cam.to_camera(np.array(summary["joints3d"]))
    err = np.linalg.norm(joints - seq.camera.to_camera(seq.truth[:n]), axis=-1).mean()
    assert err < 0.08  # metres, in the camera's coordinates
    head_up = np.array(summary["joints3d"])[:, 12, 1] - np.array(summary["joints3d"])[:, 0, 1]
    assert np.all(head_up > 0.3)  # upright in the estimated world


def test_track_without_a_camera_guesses_intrinsics_and_says_so(model_file, tmp_path, capsys):
    _walk_files(tmp_path, None, frames=30)
    args = [
        "track",
        str(model_file),
        "--keypoints",
        str(tmp_path / "kp.json"),
        "--image-size",
        "640x480",
        "-o",
        str(tmp_path / "out" / "walk"),
        "--fps",
        "30",
        "--online",
    ]
    assert main(args) == 0
    summary = json.loads((tmp_path / "out" / "walk.json").read_text())
    assert summary["intrinsics_guessed"] and summary["camera_estimated"]
    assert "intrinsics guessed" in capsys.readouterr().err
    assert main(["track", str(model_file), "--keypoints", str(tmp_path / "kp.json"), "-o", str(tmp_path / "o2")]) == 2
    assert "--image-size" in capsys.readouterr().err


def test_track_refuses_a_camera_that_turns_the_person_upside_down(model_file, tmp_path, capsys):
    seq, _ = _walk_files(tmp_path, None, frames=30)
    flip = np.diag([-1.0, -1.0, 1.0])  # the image turned by 180 degrees: the world's up points down
    cam = {
        "K": seq.camera.K.tolist(),
        "R": (flip @ seq.camera.R_cam_world).tolist(),
        "t": (flip @ seq.camera.t_cam_world).tolist(),
        "width": 640,
        "height": 480,
    }
    (tmp_path / "cam.json").write_text(json.dumps(cam))
    args = [
        "track",
        str(model_file),
        "--keypoints",
        str(tmp_path / "kp.json"),
        "--camera",
        str(tmp_path / "cam.json"),
        "-o",
        str(tmp_path / "out" / "walk"),
        "--fps",
        "30",
        "--online",
        "--height",
        "1.7",
    ]
    assert main(args) == 2
    assert "not upright" in capsys.readouterr().err
    assert not (tmp_path / "out" / "walk.json").exists()


def test_evaluate_from_rendered_silhouettes(model_file, tmp_path):
    """The protocol renders the walk and tracks it from its silhouettes and the paper's nine
    joints (noisy, a third dropped)."""
    out = tmp_path / "sil.json"
    args = [
        "evaluate",
        str(model_file),
        str(bundled("07_01")),
        "--every",
        "8",
        "--joints",
        "paper9",
        "--noise-px",
        "2",
        "--drop",
        "0.3",
        "--cues",
        "joints,silhouette",
        "--json",
        str(out),
    ]
    assert main(args) == 0
    res = json.loads(out.read_text())
    seq = res["sequences"][0]
    assert seq["inputs"]["cues"] == ["joints", "silhouette"]
    # measured: 23.1 mm; the same input without the silhouette: 29.6 mm
    assert res["mean_3d_mm"] < 27


def test_track_with_masks_or_a_background(model_file, tmp_path, capsys):
    """``track`` reads the silhouettes of rendered frames: mask images, or the frames and the
    empty background; a mask of the wrong size is one clear error."""
    from eigenmotion.evaluation.protocol import procrustes_aligned

    render = tmp_path / "r"
    assert main(["render", str(bundled("07_01")), "-o", str(render), "--frames", "0:160", "--every", "8"]) == 0
    truth = np.load(render / "truth.npz")
    noisy = truth["joints2d"] + np.random.default_rng(0).normal(size=truth["joints2d"].shape) * 3.0
    _write_coco(tmp_path / "kp.json", noisy)
    base = [
        "track",
        str(model_file),
        "--keypoints",
        str(tmp_path / "kp.json"),
        "--camera",
        str(render / "camera.json"),
        "--fps",
        "15",
        "--height",
        "1.7",
    ]
    for name, extra in (
        ("masks", ["--masks", str(render / "masks")]),
        ("subtracted", ["--background", str(render / "background.png"), "--frames", str(render / "frames")]),
    ):
        assert main([*base, "-o", str(tmp_path / name / "walk"), *extra]) == 0
        est = np.array(json.loads((tmp_path / name / "walk.json").read_text())["joints3d"])
        pa = np.linalg.norm(procrustes_aligned(est, truth["joints3d"]) - truth["joints3d"], axis=-1).mean()
        # measured at 30 fps (40 frames): Procrustes-aligned 8.0 mm with the masks, 8.1 subtracted, 8.7 joints only
        assert pa < 0.015, (name, pa)
    (tmp_path / "small").mkdir()
    from eigenmotion.io.images import write_png

    for k in range(20):
        write_png(tmp_path / "small" / f"{k:06d}.png", np.zeros((100, 100), np.uint8))
    capsys.readouterr()
    assert main([*base, "-o", str(tmp_path / "bad" / "walk"), "--masks", str(tmp_path / "small")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "100x100 mask for a 640x480 camera" in err[0]
    assert not (tmp_path / "bad").exists()


def test_track_from_point_clouds_in_a_z_up_world(model_file, tmp_path, capsys):
    from eigenmotion.body import BodyVolume
    from eigenmotion.evaluation.protocol import synthetic_sequence
    from eigenmotion.kinematics import pose_body

    seq = synthetic_sequence(bundled("07_01"), every=4)
    m = seq.truth_canonical[:24]
    body = pose_body(m.skeleton, m.root_position, m.root_rotation, m.angles)
    vol = BodyVolume.from_skeleton(m.skeleton)
    rng = np.random.default_rng(0)
    parts = rng.integers(0, vol.n_parts, size=(len(m), 500))
    sphere = rng.normal(size=(len(m), 500, 3))
    sphere /= np.linalg.norm(sphere, axis=-1, keepdims=True)
    x, _ = vol.place(body).points_at(parts, sphere)
    x = x + rng.normal(scale=0.01, size=x.shape)
    to_user = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # the user's world is z up
    clouds = tmp_path / "clouds"
    clouds.mkdir()
    for t in range(len(m)):
        np.save(clouds / f"frame_{t}.npy", x[t] @ to_user.T)
    out = tmp_path / "out" / "walk"
    assert main(["track", str(model_file), "--points", str(clouds), "--up", "z", "-o", str(out)]) == 0
    summary = json.loads((tmp_path / "out" / "walk.json").read_text())
    joints = np.array(summary["joints3d"])
    truth = body.positions @ to_user.T
    # measured: 11.4 mm; the stature estimated from the clouds 1.664 m against the walker's 1.675
    assert joints.shape == truth.shape and np.linalg.norm(joints - truth, axis=-1).mean() < 0.03
    assert summary["points"]["up"] == "z" and summary["body"]["estimated"]
    assert any("its height too" in n for n in summary["notes"])
    assert len(load_motion(tmp_path / "out" / "walk.bvh")) == len(m)
    # what does not go with clouds, and a folder without any, are refused
    cam = tmp_path / "cam.json"
    write_camera(cam, seq.camera)
    assert main(["track", str(model_file), "--points", str(clouds), "--camera", str(cam), "-o", str(out)]) == 2
    assert "--camera does not go with --points" in capsys.readouterr().err
    (tmp_path / "none").mkdir()
    assert main(["track", str(model_file), "--points", str(tmp_path / "none"), "-o", str(tmp_path / "x")]) == 2
    assert "no point cloud files" in capsys.readouterr().err
