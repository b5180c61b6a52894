"""The paper's synthetic-protocol table (Figs. 20-21) for eigenmotion's walk model.

    python benchmarks/paper_table.py [--json OUT] [--every K]

Model: walks of CMU subjects 02, 06, 07, 08 (bundled). Training sequences: one walk of each
of those subjects; held-out sequences: subjects 35 and 10, never used for training (10_04
starts with the subject standing for about a second, which no walking model describes).
Rows: window f = 3 / 5, all joints / the paper's 9, observation-to-prior weight ratio
0.1 / 1 / 10, and 2 px noise with 10 % of the joints dropped; each for the online
sliding-window tracker alone and with the whole-sequence refinement after it. ``--loso`` adds a
leave-one-subject-out pass over the six walking subjects (model from the other five).
The last column is frames per second of the slowest group (tracking time only; at 120 fps
the window runs on every 4th frame and is interpolated, see ``TrackerOptions.max_rate``).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

from eigenmotion import data
from eigenmotion.evaluation import aggregate, evaluate_sequence
from eigenmotion.pipelines import learn
from eigenmotion.tracking import RefineOptions, TrackerOptions

TRAIN = ["07_01", "02_01", "08_01", "06_01"]
TEST = ["35_01", "10_04"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json")
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--loso", action="store_true", help="also leave each walking subject out in turn")
    ap.add_argument("--mirror", action="store_true", help="learn the walk models with mirrored trials too")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    model, rep = learn(
        [t.path for t in data.select("walk") if t.subject not in {"35", "10"}], "walk", mirror=args.mirror
    )
    print(
        f"walk model: {len(rep.segments)} cycles, m={model.n_components}, learned in {time.perf_counter() - t0:.1f} s"
    )
    rows = [
        ("all, f=3", dict(window=3), "all", 0.0, 0.0),
        ("paper9, f=3", dict(window=3), "paper9", 0.0, 0.0),
        ("all, f=5", dict(window=5), "all", 0.0, 0.0),
        ("paper9, f=5", dict(window=5), "paper9", 0.0, 0.0),
        ("w_obs/w_s = 0.1", dict(obs_weight_ratio=0.1), "all", 0.0, 0.0),
        ("w_obs/w_s = 10", dict(obs_weight_ratio=10.0), "all", 0.0, 0.0),
        ("2 px noise, 10 % dropped", dict(window=3), "all", 2.0, 0.1),
    ]
    table = {}
    print(f"{'':34s}| {'training: 2D px   3D mm  angle rad':36s}| {'held-out: 2D px   3D mm  angle rad':36s}| fps")
    for name, opt, joints, noise, drop in rows:
        for mode, refinement in (("online", None), ("refined", RefineOptions())):
            entry = {}
            fps = []
            for group, trials in (("training", TRAIN), ("held_out", TEST)):
                res = [
                    evaluate_sequence(
                        model,
                        data.trial(t).path,
                        TrackerOptions(**opt),
                        joints=joints,
                        noise_px=noise,
                        drop=drop,
                        every=args.every,
                        refinement=refinement,
                    )[0]
                    for t in trials
                ]
                agg = aggregate(res)
                entry[group] = agg
                fps.append(agg["tracking_fps"])
            table[f"{name} ({mode})"] = entry
            tr, te = entry["training"], entry["held_out"]
            label = f"{name} ({mode})"
            print(
                f"{label:34s}| {tr['mean_2d_px']:13.2f} {tr['mean_3d_mm']:7.1f} {tr['mean_angle_rad']:10.3f}     "
                f"| {te['mean_2d_px']:13.2f} {te['mean_3d_mm']:7.1f} {te['mean_angle_rad']:10.3f}     | {min(fps):.0f}"
            )
            per_seq = " ".join(
                f"{r['path'].split('/')[-1].split('.')[0]} {r['mean_3d_mm']:.1f}"
                for g in ("training", "held_out")
                for r in entry[g]["sequences"]
            )
            print(f"{'':34s}  per sequence (mm): {per_seq}")
    if args.loso:
        # leave one walking subject out: a model from the other five subjects tracks its walk
        print("leave-one-subject-out (all joints, f=3):")
        subjects = sorted({t.subject for t in data.select("walk")})
        loso = {}
        for subject in subjects:
            fold, _ = learn([t.path for t in data.select("walk") if t.subject != subject], "walk", mirror=args.mirror)
            trial = data.select("walk", subjects={subject})[0]
            online, _ = evaluate_sequence(fold, trial.path, TrackerOptions(), every=args.every, refinement=None)
            res, _ = evaluate_sequence(fold, trial.path, TrackerOptions(), every=args.every)
            loso[trial.name] = {"online": online.summary(), "refined": res.summary()}
            print(
                f"  {trial.name}: online 3D {online.mean_3d_mm:.1f} mm; refined 2D {res.mean_2d_px:.2f} px, "
                f"3D {res.mean_3d_mm:.1f} mm, {res.mean_angle_rad:.3f} rad"
            )
        table["leave_one_subject_out"] = loso
        for mode in ("online", "refined"):
            mean = sum(r[mode]["mean_3d_mm"] for r in loso.values()) / len(loso)
            print(f"  mean 3D ({mode}) {mean:.1f} mm over {len(loso)} subjects")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(table, fh, indent=2)


if __name__ == "__main__":
    main()
