"""Monocular tracking as a user meets it: what the tracker is given, row by row.

    python benchmarks/user_path.py [--every K] [--rows NAME,...] [--json OUT]

Model: walks of CMU subjects 02, 06, 07, 08 (bundled). Training sequences: one walk of each
(the body prior then leaves that subject out, so their bodies are unknown too); held out:
subjects 35 and 10 (never used for training or to choose a setting). Each row is the
synthetic protocol (``evaluate_sequence``) with the inputs it names: ``own``/``estimated``
skeleton (estimated: proportions from the 2D joints, only the subject's height given),
``full``/``intrinsics``/``guess`` camera, a focal length off by a factor, a camera looking down,
2 px noise with 10 % of the joints dropped. Errors: absolute 3D, pelvis-aligned MPJPE and
Procrustes-aligned PA-MPJPE (mm, camera coordinates), 2D (px).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

from eigenmotion import data
from eigenmotion.evaluation import aggregate, evaluate_sequence
from eigenmotion.pipelines import learn

TRAIN = ["07_01", "02_01", "08_01", "06_01"]
TEST = ["35_01", "10_04"]
ROWS = {
    "lab": dict(skeleton="own", camera="full"),
    "estimated": dict(skeleton="estimated", camera="full"),
    "estimated+intrinsics": dict(skeleton="estimated", camera="intrinsics"),
    "estimated+intrinsics 20deg-down": dict(skeleton="estimated", camera="intrinsics", elevation=20.0),
    "estimated+intrinsics noisy": dict(skeleton="estimated", camera="intrinsics", noise_px=2.0, drop=0.1),
    "estimated+guess": dict(skeleton="estimated", camera="guess"),
    "estimated+intrinsics focal-x0.8": dict(skeleton="estimated", camera="intrinsics", focal_scale=0.8),
    "estimated+intrinsics focal-x1.2": dict(skeleton="estimated", camera="intrinsics", focal_scale=1.2),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--every", type=int, default=1, help="every k-th mocap frame (1: 120 fps, 4: 30 fps)")
    ap.add_argument("--rows", default=",".join(ROWS), help="comma-separated row names (default: all)")
    ap.add_argument("--groups", default="training,held_out")
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    model, rep = learn([t.path for t in data.select("walk") if t.subject not in {"35", "10"}], "walk")
    print(
        f"walk model: {len(rep.segments)} cycles, m={model.n_components}, learned in {time.perf_counter() - t0:.1f} s"
    )
    groups = {"training": TRAIN, "held_out": TEST}
    table: dict = {}
    print(f"{'':36s}| {'group':9s}| {'3D mm':>7s} {'MPJPE':>6s} {'PA':>6s} {'2D px':>6s} | per sequence 3D mm")
    for name in args.rows.split(","):
        kw = ROWS[name]
        table[name] = {}
        for group in args.groups.split(","):
            res = [evaluate_sequence(model, data.trial(t).path, every=args.every, **kw)[0] for t in groups[group]]
            agg = aggregate(res)
            table[name][group] = agg
            per = " ".join(f"{r['path'].split('/')[-1].split('.')[0]} {r['mean_3d_mm']:.1f}" for r in agg["sequences"])
            print(
                f"{name:36s}| {group:9s}| {agg['mean_3d_mm']:7.1f} {agg['mpjpe_mm']:6.1f} {agg['pa_mpjpe_mm']:6.1f} "
                f"{agg['mean_2d_px']:6.2f} | {per}",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(table, fh, indent=2)


if __name__ == "__main__":
    main()
