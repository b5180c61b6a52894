"""MediaPipe Pose (``eigenmotion detect``) against OpenPose BODY_25B on real footage.

    python benchmarks/realdata_detection.py [--realdata DIR] [--save DIR] [--json OUT] [--static]
                                            [--track MODEL --save DIR]

Data: the Pose2Sim demo capture (Pagnon, Domalain, Reveret, Sensors 2021/2022; BSD-3-Clause),
four calibrated portrait videos (60 fps, about 100 frames) of one person balancing on a beam,
with the OpenPose BODY_25B detections that Pose2Sim ships (one JSON per frame). It is read
from ``../shared/realdata/pose2sim-balancing`` beside the repository (or ``--realdata``);
the benchmark exits with a message when it is absent. Needs the ``detect`` extra.

Per camera: the detection rate of each detector, and the median pixel distance between
MediaPipe's landmarks and OpenPose's keypoints per common joint and over all of them (joints
where OpenPose's confidence is >= 0.3 and MediaPipe's visibility >= 0.5; in each frame the
OpenPose person nearest to MediaPipe's). The OpenPose files are matched to the video frames by
the number in their names, shifted by an offset; offsets -5..5 are tried and the one with the
smallest median distance is reported (files without a number, such as the two empty
``del_*.json`` files of cameras 3 and 4, match no frame).

``--track MODEL`` then tracks each camera monocularly from its MediaPipe keypoints, as
``eigenmotion track`` does, and writes the results and overlay videos into ``--save``. The
calibration's world is Z-up; its cameras are turned into the tracker's Y-up world first
(world (x, y, z) -> (y, z, x), the axes of Pose2Sim's own TRC), with the image size of each
video (cameras 1 and 2 are 1080 pixels wide, the calibration says 1088).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO.parent / "shared" / "realdata" / "pose2sim-balancing"

# MediaPipe Pose landmark -> OpenPose BODY_25B keypoint, for the joints both have
COMMON = {
    "nose": (0, 0),
    "l_eye": (2, 1),
    "r_eye": (5, 2),
    "l_ear": (7, 3),
    "r_ear": (8, 4),
    "l_shoulder": (11, 5),
    "r_shoulder": (12, 6),
    "l_elbow": (13, 7),
    "r_elbow": (14, 8),
    "l_wrist": (15, 9),
    "r_wrist": (16, 10),
    "l_hip": (23, 11),
    "r_hip": (24, 12),
    "l_knee": (25, 13),
    "r_knee": (26, 14),
    "l_ankle": (27, 15),
    "r_ankle": (28, 16),
    "l_heel": (29, 21),
    "r_heel": (30, 24),
    "l_big_toe": (31, 19),
    "r_big_toe": (32, 22),
}
GROUPS = ["nose", "eye", "ear", "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "heel", "big_toe"]
OP_CONF, MP_VIS = 0.3, 0.5
OFFSETS = range(-5, 6)


class Timed:
    """Wraps a pose estimator and keeps the time of each call."""

    def __init__(self, estimator):
        self.estimator, self.ms = estimator, []

    def estimate(self, image):
        start = time.perf_counter()
        out = self.estimator.estimate(image)
        self.ms.append(1000 * (time.perf_counter() - start))
        return out

    def close(self):
        self.estimator.close()


def read_openpose(folder: Path) -> dict[int, list[np.ndarray]]:
    """{frame number in the file name: [(25, 3) array per person]}; files without a number are left out."""
    out: dict[int, list[np.ndarray]] = {}
    for f in sorted(folder.glob("*.json")):
        m = re.fullmatch(r".*?\.(\d+)", f.stem)
        if m is None:
            continue
        people = json.loads(f.read_text()).get("people", [])
        out[int(m.group(1))] = [np.asarray(p["pose_keypoints_2d"], float).reshape(25, 3) for p in people]
    return out


def pair_distances(mp_px, mp_vis, op: dict[int, list[np.ndarray]], offset: int):
    """Per common joint, the distances over frames where both see it (OpenPose file i <-> frame i + offset)."""
    mp_idx = np.array([a for a, _ in COMMON.values()])
    op_idx = np.array([b for _, b in COMMON.values()])
    dists: list[list[float]] = [[] for _ in COMMON]
    frames = not_most_confident = 0
    for i, people in op.items():
        t = i + offset
        if not (0 <= t < len(mp_px)) or not people or not np.isfinite(mp_px[t]).any():
            continue
        best, best_d, nearest = None, np.inf, -1
        for n, p in enumerate(people):
            ok = (p[op_idx, 2] >= OP_CONF) & (mp_vis[t, mp_idx] >= MP_VIS)
            if ok.sum() < 3:
                continue
            d = np.linalg.norm(p[op_idx, :2] - mp_px[t, mp_idx], axis=1)
            if np.median(d[ok]) < best_d:
                best, best_d, nearest = (d, ok), float(np.median(d[ok])), n
        if best is None:
            continue
        frames += 1
        not_most_confident += int(nearest != int(np.argmax([p[:, 2].sum() for p in people])))
        for j in np.flatnonzero(best[1]):
            dists[j].append(float(best[0][j]))
    return dists, frames, not_most_confident


def median_or_nan(values) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--realdata", type=Path, default=DEFAULT)
    ap.add_argument("--save", type=Path, help="folder for the MediaPipe keypoint files (camNN_mediapipe33.json)")
    ap.add_argument("--json", type=Path, help="write the figures as JSON")
    ap.add_argument("--static", action="store_true", help="MediaPipe in image mode (no tracking across frames)")
    ap.add_argument("--track", type=Path, metavar="MODEL", help="also track each camera with this model (needs --save)")
    args = ap.parse_args()
    if args.track and not args.save:
        ap.error("--track writes its results into --save DIR")
    videos = sorted((args.realdata / "videos").glob("cam0*.mp4"))
    if not videos:
        print(f"no videos under {args.realdata / 'videos'}: the Pose2Sim balancing capture is not staged here")
        return 0
    from eigenmotion.detect import detect_pose
    from eigenmotion.detect.mediapipe_pose import MediaPipePose

    results = []
    for video in videos:
        cam = video.stem
        timed = Timed(MediaPipePose(video=not args.static))
        try:
            det = detect_pose(video, timed)
        finally:
            timed.close()
        if args.save:
            det.write(args.save / f"{cam}_mediapipe33.json")
        mp_px, mp_vis = det.pixels()
        op = read_openpose(args.realdata / "pose" / f"{cam}_json")
        n_files = len(list((args.realdata / "pose" / f"{cam}_json").glob("*.json")))
        by_offset = {}
        for k in OFFSETS:
            d, frames, _ = pair_distances(mp_px, mp_vis, op, k)
            by_offset[k] = (median_or_nan([x for j in d for x in j]), frames)
        best = min(by_offset, key=lambda k: by_offset[k][0])
        dists, frames, other = pair_distances(mp_px, mp_vis, op, best)
        per_joint = {name: median_or_nan(d) for name, d in zip(COMMON, dists, strict=True)}
        groups = {
            g: median_or_nan([x for name, d in zip(COMMON, dists, strict=True) if name.endswith(g) for x in d])
            for g in GROUPS
        }
        results.append(
            {
                "camera": cam,
                "frames": det.frames,
                "image_size": list(det.image_size),
                "mediapipe_rate": det.rate,
                "mediapipe_missing": det.missing_frames,
                "rejected": det.rejected_frames,
                "swapped": det.swapped_frames,
                "openpose_files": n_files,
                "openpose_numbered": len(op),
                "openpose_rate": sum(1 for p in op.values() if p) / max(len(op), 1),
                "ms_per_frame_median": float(np.median(timed.ms[1:])),
                "ms_first_frame": timed.ms[0],
                "offset": best,
                "offset_medians_px": {k: round(v[0], 2) for k, v in by_offset.items()},
                "frames_compared": frames,
                "nearest_not_most_confident": other,
                "median_px": median_or_nan([x for d in dists for x in d]),
                "median_px_per_joint": per_joint,
                "median_px_per_group": groups,
            }
        )
        r = results[-1]
        print(
            f"{cam}: {det.frames} frames {det.image_size[0]}x{det.image_size[1]}, "
            f"{r['ms_per_frame_median']:.1f} ms/frame (first {r['ms_first_frame']:.0f} ms), {det.summary()}",
            file=sys.stderr,
        )

    print(
        f"\nMediaPipe Pose ({'image' if args.static else 'video'} mode) against OpenPose BODY_25B, "
        f"Pose2Sim balancing capture (median pixel distance; OpenPose conf >= {OP_CONF}, MediaPipe visibility >= {MP_VIS})"
    )
    print("\nalignment: OpenPose file N <-> video frame N + offset, overall median px per offset")
    print("camera  files  " + " ".join(f"{k:>+6d}" for k in OFFSETS) + "   best")
    for r in results:
        meds = " ".join(f"{r['offset_medians_px'][k]:6.1f}" for k in OFFSETS)
        print(f"{r['camera']:<7} {r['openpose_files']:>5}  {meds}   {r['offset']:+d}")
    print(
        "\ncamera  frames  MP rate  OP rate  ms/frame  offset  compared  overall  "
        + " ".join(f"{g:>8}" for g in GROUPS)
    )
    for r in results:
        groups = " ".join(f"{r['median_px_per_group'][g]:8.1f}" for g in GROUPS)
        print(
            f"{r['camera']:<7} {r['frames']:>6}  {100 * r['mediapipe_rate']:6.1f}%  {100 * r['openpose_rate']:6.1f}%  "
            f"{r['ms_per_frame_median']:8.1f}  {r['offset']:>+6d}  {r['frames_compared']:>8}  {r['median_px']:7.1f}  {groups}"
        )
    for r in results:
        if r["mediapipe_missing"]:
            print(
                f"{r['camera']}: MediaPipe frames without an accepted detection {r['mediapipe_missing']} "
                f"(rejected as jumps {r['rejected']})"
            )
        if r["swapped"]:
            print(f"{r['camera']}: MediaPipe's left and right swapped back in frames {r['swapped']}")
        if r["nearest_not_most_confident"]:
            print(
                f"{r['camera']}: in {r['nearest_not_most_confident']} frames the OpenPose person nearest to "
                "MediaPipe's is not OpenPose's most confident one"
            )
    if args.track:
        tracked = track_cameras(args.track, args.realdata, args.save, videos, results)
        print("\nmonocular tracking from the MediaPipe keypoints (" + str(args.track) + ")")
        print("camera  frames  mean cost px^2  restarts  overlay")
        for r in tracked:
            print(f"{r['camera']:<7} {r['frames']:>6}  {r['mean_cost_px2']:14.1f}  {r['restarts']:>8}  {r['overlay']}")
        for r, t in zip(results, tracked, strict=True):
            r["tracking"] = t
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


def track_cameras(model: Path, realdata: Path, out: Path, videos: list[Path], results: list[dict]) -> list[dict]:
    """``eigenmotion track`` on each camera's MediaPipe keypoints, with its camera turned Y-up."""
    from eigenmotion.cameras import Camera
    from eigenmotion.cli import main as cli
    from eigenmotion.io import read_cameras, write_camera

    rig = read_cameras(realdata / "calibration" / "Calib_qualisys.toml")
    to_y_up = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # (x, y, z) -> (y, z, x)
    tracked = []
    for video, r, cam in zip(videos, results, rig, strict=True):
        w, h = r["image_size"]
        y_up = Camera(cam.K, cam.R_cam_world @ to_y_up.T, cam.t_cam_world, w, h, dist=cam.dist, name=cam.name)
        cam_file = write_camera(out / f"{video.stem}_camera_y_up.json", y_up)
        prefix = out / video.stem
        args = [
            "track",
            str(model),
            "--keypoints",
            str(out / f"{video.stem}_mediapipe33.json"),
            "--camera",
            str(cam_file),
            "--video",
            str(video),
            "--fps",
            "60",
            "-o",
            str(prefix),
        ]
        if cli(args) != 0:
            raise SystemExit(f"tracking {video.stem} failed")
        summary = json.loads(prefix.with_suffix(".json").read_text())
        tracked.append(
            {
                "camera": video.stem,
                "frames": summary["frames"],
                "mean_cost_px2": summary["mean_cost_px2"],
                "restarts": len(summary["reinitialised_frames"]),
                "overlay": str(prefix.with_name(prefix.name + "_overlay.mp4")),
            }
        )
    return tracked


if __name__ == "__main__":
    sys.exit(main())
