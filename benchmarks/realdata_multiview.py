"""Four real cameras: the Pose2Sim balancing capture tracked through its Qualisys calibration,
scored by leave-one-camera-out reprojection.

    python benchmarks/realdata_multiview.py [--realdata DIR] [--model walk.npz] [--skeleton estimated|model]
                                            [--min-confidence 0.3] [--online] [--json OUT]

Data: the Pose2Sim demo capture (Pagnon, Domalain, Reveret, Sensors 2021/2022; BSD-3-Clause):
four calibrated portrait cameras (60 fps, 100 frames) of one person balancing on a beam, its
Qualisys calibration (``Calib.qca.txt``) and Pose2Sim's OpenPose BODY_25B detections, read from
``../shared/realdata/pose2sim-balancing`` beside the repository (or ``--realdata``); the script
exits with a message when it is absent. There is no ground truth: each method is fitted to
three cameras and its 3D joints are projected into the fourth (leave-one-camera-out), and the
median pixel distance to that camera's detections (joints with confidence >= 0.3) is reported,
beside the in-sample reprojection with all four cameras.

Methods, on the same detections (confidence below ``--min-confidence`` dropped):

- ``triangulation``: each joint by confidence-weighted linear triangulation (DLT), frame by frame —
  the geometry alone;
- ``walk model``: ``eigenmotion track --rig`` (the sliding window and the whole-sequence
  refinement, the body and its height estimated) with a walk model (``--model``, default: learned
  from the bundled walks of CMU 02, 06, 07, 08) — no model of ours describes balancing on one leg;
- ``per frame``: the no-prior tracker (:func:`eigenmotion.baselines.no_prior.track_no_prior`:
  every frame's root and joint angles by LM, warm-started from the previous frame) with the same
  multi-view term and the walk model's estimated body;
- ``Pose2Sim TRC`` (in-sample only): Pose2Sim's own triangulation of these detections (its axes
  (X, Y, Z) are the calibration's (y, z, x)).

Also printed: the Qualisys reader against Pose2Sim's TOML conversion of the same file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO.parent / "shared" / "realdata" / "pose2sim-balancing"
SCORE_CONFIDENCE = 0.3
TRC_NAMES = {
    "Nose": "head",
    "Neck": "chest",
    "RShoulder": "r_shoulder",
    "LShoulder": "l_shoulder",
    "RElbow": "r_elbow",
    "LElbow": "l_elbow",
    "RWrist": "r_wrist",
    "LWrist": "l_wrist",
    "RHip": "r_hip",
    "LHip": "l_hip",
    "RKnee": "r_knee",
    "LKnee": "l_knee",
    "RAnkle": "r_ankle",
    "LAnkle": "l_ankle",
    "RBigToe": "r_toe",
    "LBigToe": "l_toe",
}


def median_px(camera, joints3d, keypoints, confidence) -> float:
    """Median distance (px) between projected joints (T, K, 3) and confident keypoints (T, K, 2)."""
    d = np.linalg.norm(camera.project(joints3d) - keypoints, axis=-1)
    d = d[(confidence >= SCORE_CONFIDENCE) & np.isfinite(d)]
    return float(np.median(d)) if d.size else float("nan")


def signed_bias(camera, joints3d, keypoints, confidence) -> tuple[float, float]:
    """Median signed (dx, dy) projection - detection, px."""
    d = camera.project(joints3d) - keypoints
    ok = (confidence >= SCORE_CONFIDENCE) & np.isfinite(d).all(-1)
    return float(np.median(d[ok][:, 0])), float(np.median(d[ok][:, 1]))


def read_trc(path: Path, joints, names) -> np.ndarray:
    """Pose2Sim's TRC as (T, K, 3) in the calibration's world (NaN for joints it lacks)."""
    lines = path.read_text().splitlines()
    markers = [m for m in lines[3].split("\t")[2:] if m]
    rows = [r.split("\t") for r in lines[5:] if r.strip()]
    data = np.array([[float(v) for v in r[2 : 2 + 3 * len(markers)]] for r in rows]).reshape(len(rows), -1, 3)
    calib = data[..., [2, 0, 1]]  # TRC (X, Y, Z) = calibration (y, z, x)
    out = np.full((len(data), len(joints), 3), np.nan)
    for k, j in enumerate(joints):
        for m, canon in TRC_NAMES.items():
            if canon == names[j] and m in markers:
                out[:, k] = calib[:, markers.index(m)]
    return out


def per_frame(skeleton, term, n_frames: int, fps: float, headings: int = 8):
    """The no-prior tracker from the best of ``headings`` starts at the first frame's root guess."""
    from eigenmotion.baselines.no_prior import track_no_prior

    root = term.locate(skeleton, 0)
    if root is None:
        raise SystemExit("the person is not seen in the first frame")
    best = None
    for h in np.arange(headings) * 2 * np.pi / headings:
        x0 = np.concatenate([root, [h, 0.0, 0.0], np.zeros(skeleton.n_dofs)])
        first = track_no_prior(skeleton, [term.subset(np.arange(1))], x0, 1, fps, iterations=30)
        if best is None or first.cost[0] < best.cost[0]:
            best = first
    assert best is not None
    x0 = np.concatenate([best.g[0], best.angles[0]])
    return track_no_prior(skeleton, [term], x0, n_frames, fps, iterations=15)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--realdata", type=Path, default=DEFAULT)
    ap.add_argument("--model", type=Path, help="walk model (default: learned from the bundled walks)")
    ap.add_argument("--skeleton", choices=["estimated", "model"], default="estimated")
    ap.add_argument("--min-confidence", type=float, default=0.3, help="drop detections less confident than this")
    ap.add_argument("--online", action="store_true", help="the sliding window alone (no refinement)")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    args = ap.parse_args()
    calib = args.realdata / "calibration" / "Calib.qca.txt"
    if not calib.is_file():
        print(f"no {calib}: the Pose2Sim balancing capture is not staged here")
        return 0
    from eigenmotion import data
    from eigenmotion.io import read_cameras, read_rig, read_rig_keypoints
    from eigenmotion.models import MotionModel
    from eigenmotion.pipelines import learn
    from eigenmotion.retarget import CANONICAL_JOINTS
    from eigenmotion.shape import BodyPrior
    from eigenmotion.tracking import BodyFit, MultiViewJointTerm, RefineOptions
    from eigenmotion.tracking.pipeline import track_calibrated
    from eigenmotion.triangulation import triangulate

    rig = read_rig(calib)
    toml = read_cameras(args.realdata / "calibration" / "Calib_qualisys.toml")
    diff = max(
        max(
            np.abs(a.K - b.K).max(),
            np.abs(a.R_cam_world - b.R_cam_world).max(),
            np.abs(a.t_cam_world - b.t_cam_world).max(),
        )
        for a, b in zip(rig.cameras, toml, strict=True)
    )
    print(f"Qualisys reader vs Pose2Sim's TOML: largest difference in K, R, t over the cameras {diff:.1e}")
    sources = [(name, args.realdata / "pose" / f"cam0{i + 1}_json") for i, name in enumerate(rig.names)]
    kp = read_rig_keypoints(sources, "body25b")
    for note in kp.notes:
        print(f"note: {note}")
    conf = np.where(kp.confidence >= args.min_confidence, kp.confidence, 0.0)
    points = np.where((conf > 0)[..., None], kp.points, np.nan)
    fps = 60.0
    n = kp.n_frames
    names = CANONICAL_JOINTS
    track_cams = rig.tracking_cameras()  # the tracker's Y-up world; scores are computed there
    if args.model:
        model = MotionModel.load(args.model)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model, _ = learn([t.path for t in data.select("walk") if t.subject not in {"35", "10"}], "walk")
    refinement = None if args.online else RefineOptions()
    body = BodyFit(BodyPrior.bundled()) if args.skeleton == "estimated" and refinement is not None else None
    skeleton = None if body is not None else model.skeleton

    def track(cams, pts, cf):
        term = MultiViewJointTerm(tuple(cams), pts, kp.joints, cf)
        started = time.perf_counter()
        out = track_calibrated(model, [term], n, fps, skeleton=skeleton, body=body, refinement=refinement)
        walk_s = time.perf_counter() - started
        started = time.perf_counter()
        frame = per_frame(out.result.skeleton, term, n, fps)
        return out, frame, walk_s, time.perf_counter() - started

    results: dict = {"cameras": list(rig.names), "loo": {}, "all": {}, "bias": {}, "seconds": {}}
    trc = read_trc(args.realdata / "reference" / "Balancing_for_IK.trc", kp.joints, names)
    all_out, all_frame, walk_s, frame_s = track(track_cams, points, conf)
    results["seconds"]["all"] = {"walk model": walk_s, "per frame": frame_s}
    tri_all = triangulate(rig.cameras, points, conf)
    print(
        f"all four cameras: walk model {walk_s:.0f} s ({n / walk_s:.1f} frames/s; restarts "
        f"{len(all_out.result.reinitialised)}, stature {all_out.stature:.2f} m), per frame {frame_s:.0f} s"
    )
    for c, name in enumerate(rig.names):
        cam, tcam = rig.cameras[c], track_cams[c]
        obs, cf = kp.points[c], kp.confidence[c]
        results["all"][name] = {
            "triangulation": median_px(cam, tri_all, obs, cf),
            "walk model": median_px(tcam, all_out.result.joints3d[:, kp.joints], obs, cf),
            "per frame": median_px(tcam, all_frame.joints3d[:, kp.joints], obs, cf),
            "Pose2Sim TRC": median_px(cam, trc[: len(obs)], obs, cf),
        }
        keep = [i for i in range(len(rig)) if i != c]
        tri = triangulate([rig.cameras[i] for i in keep], points[keep], conf[keep])
        out, frame, walk_s, frame_s = track([track_cams[i] for i in keep], points[keep], conf[keep])
        results["seconds"][name] = {"walk model": walk_s, "per frame": frame_s}
        results["loo"][name] = {
            "triangulation": median_px(cam, tri, obs, cf),
            "walk model": median_px(tcam, out.result.joints3d[:, kp.joints], obs, cf),
            "per frame": median_px(tcam, frame.joints3d[:, kp.joints], obs, cf),
        }
        results["bias"][name] = signed_bias(cam, tri, obs, cf)
        print(f"{name} left out: walk model {walk_s:.0f} s, per frame {frame_s:.0f} s", file=sys.stderr)

    methods = ["triangulation", "walk model", "per frame"]
    print(
        f"\nmedian reprojection error (px; joints with confidence >= {SCORE_CONFIDENCE}; detections below "
        f"{args.min_confidence} dropped; {'online' if args.online else 'refined'}, skeleton {args.skeleton})"
    )
    print(
        f"{'camera':<8}"
        + "".join(f"{'LOO ' + m:>20}" for m in methods)
        + "".join(f"{'all 4: ' + m:>22}" for m in [*methods, "Pose2Sim TRC"])
    )
    for name in rig.names:
        loo, full = results["loo"][name], results["all"][name]
        print(
            f"{name:<8}"
            + "".join(f"{loo[m]:20.1f}" for m in methods)
            + "".join(f"{full[m]:22.1f}" for m in [*methods, "Pose2Sim TRC"])
        )
    print("\nleave-one-camera-out triangulation, median signed offset projection - detection (px):")
    for name in rig.names:
        dx, dy = results["bias"][name]
        print(f"{name:<8} dx {dx:+6.1f}  dy {dy:+6.1f}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
