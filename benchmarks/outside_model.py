"""Outside the model: calibrate the per-frame trust scores on training walks, measure the flags.

    python benchmarks/outside_model.py --calibrate [--every 4] [--json OUT]   # thresholds, then the targets
    python benchmarks/outside_model.py [--every 4] [--real DIR] [--json OUT]  # the targets with CALIBRATION

Calibration (training data only): leave one training subject out — each of CMU 02, 06, 07,
08 has all its bundled walks tracked (synthetic protocol, ``evaluate_sequence``, refined)
through a walk model learned from the other three, so that the calibration sees walkers the
model has not seen, as a user's walker would be. Each threshold is ``MARGIN`` x the
``QUANTILE`` of its score over the frames of the walks the tracker got right (mean 3D error
below ``TRACKED_MM``): a lost walk (two of the 26 at 30 fps) is what the flag is for, so it is
reported, not calibrated on. Subjects 35 and 10 are never used here. The printed thresholds
are what :data:`eigenmotion.tracking.trust.CALIBRATION` holds.

Targets, through the walk model learned from all four training subjects: the held-out walks
35_01 and 10_04 (few frames flagged), and motions no walk model describes (most frames
flagged): the bundled golf swings (subject 64), the bundled runs (02_03, 09_*, 35_17),
subject 35's jogs from ``cmu35WalkJog.mat`` (30 fps already, tracked at that rate) and, with
``--real DIR``, the Pose2Sim balancing capture (four real cameras, OpenPose BODY_25B
detections mapped onto the canonical joints here, the calibration's Z-up world turned Y-up;
each camera tracked alone at 60 fps with the model's mean skeleton).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from eigenmotion import data
from eigenmotion.evaluation import evaluate_sequence
from eigenmotion.pipelines import learn
from eigenmotion.tracking import RefineOptions, TrackerOptions
from eigenmotion.tracking.trust import SCORES, TrustThresholds, classify

TRAINING_SUBJECTS = ("02", "06", "07", "08")
HELD_OUT = ("35_01", "10_04")
QUANTILE = 0.99
MARGIN = 1.25
TRACKED_MM = 50.0


def walk_model(subjects):
    return learn([t.path for t in data.select("walk") if t.subject in subjects], "walk")[0]


def run(model, path, every: int):
    """Evaluate one sequence; returns its SequenceResult and the per-frame scores."""
    seq, _ = evaluate_sequence(model, path, TrackerOptions(), every=every, refinement=RefineOptions())
    return seq, {k: seq.arrays[f"trust_{k}"] for k in SCORES}


def training_scores(every: int) -> list[dict]:
    """Leave one training subject out: each subject's bundled walks through a model of the others."""
    rows = []
    for subject in TRAINING_SUBJECTS:
        model = walk_model(set(TRAINING_SUBJECTS) - {subject})
        for trial in data.select("walk", subjects={subject}):
            seq, scores = run(model, trial.path, every)
            rows.append(
                {
                    "subject": subject,
                    "trial": trial.name,
                    "frames": seq.frames,
                    "fps": seq.fps,
                    "mean_3d_mm": seq.mean_3d_mm,
                    "scores": scores,
                }
            )
            print(
                f"  {subject} {trial.name}: {seq.frames} frames, 3D {seq.mean_3d_mm:.1f} mm, "
                f"{len(seq.reinitialised)} restarts, q99 "
                + " ".join(f"{k} {np.nanquantile(scores[k], 0.99):.2f}" for k in SCORES),
                flush=True,
            )
    return rows


def thresholds_from(rows: list[dict]) -> TrustThresholds:
    """Per score, ``MARGIN`` x the ``QUANTILE`` of the frames of the walks the tracker got right
    (mean 3D error below ``TRACKED_MM``): what a correctly tracked walk of an unseen walker looks
    like. The walks it lost are what the flag is for; they are reported, not calibrated on."""
    good = [r for r in rows if r["mean_3d_mm"] < TRACKED_MM]
    thr = {}
    for k in SCORES:
        pooled = np.concatenate([r["scores"][k] for r in good])
        thr[k] = round(MARGIN * float(np.nanquantile(pooled, QUANTILE)), 2)
    return TrustThresholds(**thr)


def calibrate(every: int, out: dict) -> TrustThresholds:
    rows = training_scores(every)
    thr = thresholds_from(rows)
    good = sum(r["mean_3d_mm"] < TRACKED_MM for r in rows)
    print(
        f"calibration: {good} of {len(rows)} training walks tracked within {TRACKED_MM:g} mm; thresholds "
        + ", ".join(f"{k}={thr.of(k):g}" for k in SCORES)
    )
    for r in rows:  # the training walks' own flags under these thresholds (leave-one-subject-out)
        r["outside_model_fraction"] = classify(r["scores"], r["fps"], thr).outside_model_fraction
    for subject in TRAINING_SUBJECTS:
        mine = [r for r in rows if r["subject"] == subject]
        print(
            f"  training {subject}: "
            + ", ".join(
                f"{r['trial']} {100 * r['outside_model_fraction']:.0f} % ({r['mean_3d_mm']:.0f} mm)" for r in mine
            )
        )
    out["calibration"] = {
        "every": every,
        "quantile": QUANTILE,
        "margin": MARGIN,
        "tracked_mm": TRACKED_MM,
        "thresholds": {k: thr.of(k) for k in SCORES},
        "training": [{k: v for k, v in r.items() if k != "scores"} for r in rows],
    }
    return thr


def targets(every: int, thresholds: TrustThresholds | None, out: dict, only: str | None = None) -> None:
    model = walk_model(set(TRAINING_SUBJECTS))
    groups: dict[str, list] = {
        "held-out walks": [("", data.trial(n).path) for n in HELD_OUT],
        "golf": [("", t.path) for t in data.select("golf")],
        "runs": [("", t.path) for t in data.select("run")],
    }
    # the file's motions are at 30 fps already: tracked at their own rate
    jogs = [m for label, m in data.subject35_walks_and_jogs() if label == "run"]
    groups["subject 35 jogs"] = [("mat", replace(m, source=f"35_jog{k + 1}")) for k, m in enumerate(jogs)]
    if only:  # "group" or "group:N" (its first N sequences), comma-separated
        picked = {}
        for spec in only.split(","):
            name, _, count = spec.partition(":")
            picked[name] = groups[name][: int(count)] if count else groups[name]
        groups = picked
    out["targets"] = {}
    for group, items in groups.items():
        rows = []
        for kind, path in items:
            # the jogs are stored at 30 fps already: track them at their own rate
            step = 1 if kind == "mat" else every
            seq, scores = run(model, path, step)
            res = classify(scores, seq.fps, thresholds) if thresholds is not None else None
            frac = res.outside_model_fraction if res is not None else seq.outside_model_fraction
            name = Path(str(seq.path)).name.split(".")[0]
            reasons = res.reasons() if res is not None else {}
            rows.append(
                {
                    "sequence": name,
                    "frames": seq.frames,
                    "fps": seq.fps,
                    "outside_model_fraction": frac,
                    "mean_3d_mm": seq.mean_3d_mm,
                    "reinitialised": len(seq.reinitialised),
                }
            )
            print(
                f"  {group:16s} {name:12s} {seq.frames:4d} frames at {seq.fps:g} fps: outside {100 * frac:5.1f} %"
                f" (3D {seq.mean_3d_mm:.0f} mm, {len(seq.reinitialised)} restarts"
                + (", " + " ".join(f"{k} {100 * v:.0f}%" for k, v in reasons.items()) if reasons else "")
                + ")"
                + "  median "
                + " ".join(f"{k} {np.nanmedian(scores[k]):.2f}" for k in SCORES),
                flush=True,
            )
        total = sum(r["frames"] for r in rows)
        frac = sum(r["outside_model_fraction"] * r["frames"] for r in rows) / max(total, 1)
        print(f"{group}: {100 * frac:.1f} % of {total} frames outside the model")
        out["targets"][group] = {"outside_model_fraction": frac, "frames": total, "sequences": rows}


# OpenPose BODY_25B (COCO-17's order, then 17 neck, 18 head top, 19-21 left big toe / small toe /
# heel, 22-24 right) -> canonical joints; the pelvis is the middle of the hips
BODY25B = {
    0: "head",
    17: "chest",
    5: "l_shoulder",
    6: "r_shoulder",
    7: "l_elbow",
    8: "r_elbow",
    9: "l_wrist",
    10: "r_wrist",
    11: "l_hip",
    12: "r_hip",
    13: "l_knee",
    14: "r_knee",
    15: "l_ankle",
    16: "r_ankle",
    19: "l_toe",
    22: "r_toe",
}
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # (x, y, z)_Y-up = (x, z, -y)_Z-up


def body25b_term(folder: Path, camera):
    """A projection term of one camera's OpenPose BODY_25B JSON folder (the most confident
    person per frame; confidence 0 = missing)."""
    from eigenmotion.retarget import CANONICAL_JOINTS
    from eigenmotion.tracking import JointProjectionTerm

    names = [*BODY25B.values(), "pelvis"]
    joints = np.array([CANONICAL_JOINTS.index(n) for n in names])
    files = sorted(folder.glob("*.json"))
    kp = np.full((len(files), len(names), 2), np.nan)
    conf = np.zeros((len(files), len(names)))
    for t, f in enumerate(files):
        people = json.loads(f.read_text()).get("people", [])
        if not people:
            continue
        rows = [np.asarray(p["pose_keypoints_2d"], float).reshape(-1, 3) for p in people]
        best = max(rows, key=lambda r: float(r[:, 2].sum()))
        for k, i in enumerate(BODY25B):
            if best[i, 2] > 0:
                kp[t, k], conf[t, k] = best[i, :2], best[i, 2]
        if best[11, 2] > 0 and best[12, 2] > 0:
            kp[t, -1], conf[t, -1] = 0.5 * (best[11, :2] + best[12, :2]), min(best[11, 2], best[12, 2])
    return JointProjectionTerm(camera, kp, joints, conf), len(files)


def real_capture(root: Path, out: dict, model) -> None:
    """The Pose2Sim balancing capture: each camera tracked monocularly through the walk model
    (60 frames/s, its calibration's world turned Y-up with the floor at y = 0)."""
    from eigenmotion.cameras import Camera
    from eigenmotion.io import read_cameras
    from eigenmotion.tracking import Tracker, outside_model, refine

    rows = []
    for cam in read_cameras(root / "calibration" / "Calib_qualisys.toml"):
        cam = Camera(
            cam.K, cam.R_cam_world @ Z_UP_TO_Y_UP.T, cam.t_cam_world, cam.width, cam.height, cam.dist, cam.name
        )
        folder = root / "pose" / f"cam{cam.name[-2:]}_json"
        term, n = body25b_term(folder, cam)
        tracker = Tracker(model, model.skeleton, TrackerOptions())
        started = time.perf_counter()
        result = refine(tracker, [term], tracker.track([term], n, 60.0), RefineOptions())
        flags = outside_model(tracker, [term], result)
        head, pelvis = result.joints3d[:, 12, 1], result.joints3d[:, 0, 1]  # canonical head, pelvis
        upright = float(np.mean(head > pelvis))
        floor = float(np.median(result.joints3d[:, [4, 8], 1].min(axis=1)))  # lower toe's height, median
        rows.append(
            {
                "camera": cam.name,
                "frames": n,
                "fps": 60.0,
                "outside_model_fraction": flags.outside_model_fraction,
                "restarts": len(result.reinitialised),
                "upright_fraction": upright,
                "toe_height_m": floor,
            }
        )
        print(
            f"  real balancing   {cam.name:12s} {n:4d} frames at 60 fps: outside {100 * flags.outside_model_fraction:5.1f} %"
            f" ({len(result.reinitialised)} restarts, head above pelvis in {100 * upright:.0f} % of frames, "
            f"lower toe at y = {floor:.2f} m, {time.perf_counter() - started:.0f} s; "
            + " ".join(f"{k} {100 * v:.0f}%" for k, v in flags.reasons().items())
            + ")",
            flush=True,
        )
    total = sum(r["frames"] for r in rows)
    frac = sum(r["outside_model_fraction"] * r["frames"] for r in rows) / max(total, 1)
    print(f"real balancing: {100 * frac:.1f} % of {total} frames outside the model")
    out["targets"]["real balancing"] = {"outside_model_fraction": frac, "frames": total, "sequences": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--every", type=int, default=4, help="every k-th mocap frame (4: 30 fps)")
    ap.add_argument("--calibrate", action="store_true", help="set the thresholds from the training walks first")
    ap.add_argument("--real", help="the Pose2Sim balancing capture's folder (real data; BODY_25B detections)")
    ap.add_argument("--real-only", action="store_true", help="only the real capture")
    ap.add_argument("--only", help='target groups, e.g. "held-out walks,golf:2" (default: all)')
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    started = time.perf_counter()
    out: dict = {"every": args.every}
    thresholds = calibrate(args.every, out) if args.calibrate else None
    if not args.real_only:
        targets(args.every, thresholds, out, args.only)
    if args.real:
        out.setdefault("targets", {})
        real_capture(Path(args.real), out, walk_model(set(TRAINING_SUBJECTS)))
    print(f"{time.perf_counter() - started:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
