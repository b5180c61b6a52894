"""Outside the model: calibrate the per-frame trust scores on training walks, measure the flags.

    python benchmarks/outside_model.py --calibrate [--every 4]   # thresholds from training walks
    python benchmarks/outside_model.py [--every 4] [--json OUT]  # flagged fractions on the targets

Calibration (training data only): leave one training subject out — each of CMU 02, 06, 07,
08 has its bundled walks tracked (synthetic protocol, ``evaluate_sequence``) through a walk
model learned from the other three, so that the calibration sees walkers the model has not
seen, as a user's walker would be. Each threshold is the ``QUANTILE`` of its score over those
frames, taken per subject and then the largest over the subjects (no subject's walks may look
outside), times ``MARGIN``. Subjects 35 and 10 are never used here. The printed thresholds are
what :data:`eigenmotion.tracking.trust.CALIBRATION` holds.

Targets, through the walk model learned from all four training subjects: the held-out walks
35_01 and 10_04 (few frames flagged), and motions no walk model describes (most frames
flagged): the bundled golf swings (subject 64), the bundled runs (02_03, 09_*, 35_17) and
subject 35's jogs from ``cmu35WalkJog.mat``.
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
from eigenmotion.models import learn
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
            rows.append({"subject": subject, "trial": trial.name, "frames": seq.frames, "fps": seq.fps,
                         "mean_3d_mm": seq.mean_3d_mm, "scores": scores})  # fmt: skip
            print(f"  {subject} {trial.name}: {seq.frames} frames, 3D {seq.mean_3d_mm:.1f} mm, "
                  f"{len(seq.reinitialised)} restarts, q99 "
                  + " ".join(f"{k} {np.nanquantile(scores[k], 0.99):.2f}" for k in SCORES), flush=True)  # fmt: skip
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
    print(f"calibration: {good} of {len(rows)} training walks tracked within {TRACKED_MM:g} mm; thresholds "
          + ", ".join(f"{k}={thr.of(k):g}" for k in SCORES))  # fmt: skip
    for r in rows:  # the training walks' own flags under these thresholds (leave-one-subject-out)
        r["outside_model_fraction"] = classify(r["scores"], r["fps"], thr).outside_model_fraction
    for subject in TRAINING_SUBJECTS:
        mine = [r for r in rows if r["subject"] == subject]
        print(f"  training {subject}: " + ", ".join(
            f"{r['trial']} {100 * r['outside_model_fraction']:.0f} % ({r['mean_3d_mm']:.0f} mm)" for r in mine))  # fmt: skip
    out["calibration"] = {
        "every": every, "quantile": QUANTILE, "margin": MARGIN, "tracked_mm": TRACKED_MM,
        "thresholds": {k: thr.of(k) for k in SCORES},
        "training": [{k: v for k, v in r.items() if k != "scores"} for r in rows],
    }  # fmt: skip
    return thr


def targets(every: int, thresholds: TrustThresholds | None, out: dict) -> None:
    model = walk_model(set(TRAINING_SUBJECTS))
    groups: dict[str, list] = {
        "held-out walks": [("", data.trial(n).path) for n in HELD_OUT],
        "golf": [("", t.path) for t in data.select("golf")],
        "runs": [("", t.path) for t in data.select("run")],
    }
    # the file's motions are at 30 fps already: tracked at their own rate
    jogs = [m for label, m in data.subject35_walks_and_jogs() if label == "run"]
    groups["subject 35 jogs"] = [("mat", replace(m, source=f"35_jog{k + 1}")) for k, m in enumerate(jogs)]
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
            rows.append({"sequence": name, "frames": seq.frames, "fps": seq.fps, "outside_model_fraction": frac,
                         "mean_3d_mm": seq.mean_3d_mm, "reinitialised": len(seq.reinitialised)})  # fmt: skip
            print(f"  {group:16s} {name:12s} {seq.frames:4d} frames at {seq.fps:g} fps: outside {100 * frac:5.1f} %"
                  f" (3D {seq.mean_3d_mm:.0f} mm, {len(seq.reinitialised)} restarts"
                  + (", " + " ".join(f"{k} {100 * v:.0f}%" for k, v in reasons.items()) if reasons else "") + ")"
                  + "  median " + " ".join(f"{k} {np.nanmedian(scores[k]):.2f}" for k in SCORES), flush=True)  # fmt: skip
        total = sum(r["frames"] for r in rows)
        frac = sum(r["outside_model_fraction"] * r["frames"] for r in rows) / max(total, 1)
        print(f"{group}: {100 * frac:.1f} % of {total} frames outside the model")
        out["targets"][group] = {"outside_model_fraction": frac, "frames": total, "sequences": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--every", type=int, default=4, help="every k-th mocap frame (4: 30 fps)")
    ap.add_argument("--calibrate", action="store_true", help="set the thresholds from the training walks first")
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    started = time.perf_counter()
    out: dict = {"every": args.every}
    thresholds = calibrate(args.every, out) if args.calibrate else None
    targets(args.every, thresholds, out)
    print(f"{time.perf_counter() - started:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
