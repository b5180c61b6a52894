"""What silhouettes and optical flow add to 2D joints, on rendered held-out walks.

    python benchmarks/image_cues.py [--every 4] [--drop-runs 0.5] [--trials 35_01,10_04]

Model: the walks of CMU subjects 02, 06, 07, 08 (bundled). Each held-out sequence is rendered
through the protocol's 640x480 camera (its own body, a cluttered background, sensor noise);
masks come from background subtraction. The tracker is given the subject's own skeleton and
the full camera (the lab protocol); the joints are the paper's nine with 2 px noise and 30 %
dropped (in runs of ``--drop-runs`` seconds; 0: at random). Prints the mean 3D joint error
(mm) online and refined, and frames/s, per cue set.
"""

from __future__ import annotations

import argparse
import warnings

from eigenmotion import data
from eigenmotion.evaluation import evaluate_sequence
from eigenmotion.pipelines import learn

CUE_SETS = [
    ("joints",),
    ("joints", "silhouette"),
    ("joints", "silhouette", "flow"),
    ("silhouette",),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--drop-runs", type=float, default=0.5)
    ap.add_argument("--trials", default="35_01,10_04")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    model, _ = learn([t.path for t in data.select("walk") if t.subject not in {"35", "10"}], "walk")
    print(f"{'cues':28s} {'trial':6s} {'online mm':>10s} {'refined mm':>11s} {'frames/s':>9s}")
    for cues in CUE_SETS:
        for trial in args.trials.split(","):
            row = []
            for refinement in ("online", "refined"):
                joints = "paper9" if "joints" in cues else "all"
                res, _ = evaluate_sequence(
                    model,
                    data.trial(trial).path,
                    joints=joints,
                    noise_px=2.0,
                    drop=0.3,
                    drop_runs=args.drop_runs,
                    every=args.every,
                    cues=cues,
                    **({"refinement": None} if refinement == "online" else {}),
                )
                row.append(res)
            print(
                f"{'+'.join(cues):28s} {trial:6s} {row[0].mean_3d_mm:10.1f} {row[1].mean_3d_mm:11.1f} "
                f"{row[1].frames / row[1].seconds:9.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
