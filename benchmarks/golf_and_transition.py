"""Acyclic and multi-activity tracking: held-out golf swings, and the walk-to-run transition.

    python benchmarks/golf_and_transition.py [--json OUT]

Golf: CMU subject 64 is the only golfer, so swings are held out one at a time (a model from
the other five swings tracks the sixth). Walk-to-run: a walk+run model (walks of subjects 02,
06, 07, 08, runs of 09) tracks CMU 127_04, a subject in no training set, through the
transition; style is free per window. Same synthetic protocol as ``eigenmotion evaluate``.
"""

from __future__ import annotations

import argparse
import json
import warnings

import numpy as np

from eigenmotion import data
from eigenmotion.evaluation import evaluate_sequence
from eigenmotion.pipelines import learn
from eigenmotion.recognition import StyleClassifier, segment_labels


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json")
    ap.add_argument("--every", type=int, default=2)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    out: dict = {"golf": [], "transition": {}}
    swings = data.select("golf")
    for held in swings:
        model, rep = learn([t.path for t in swings if t.name != held.name], "golf")
        seq, _ = evaluate_sequence(model, held.path, every=args.every)
        out["golf"].append({"trial": held.name, "m": model.n_components, **seq.summary()})
        print(
            f"golf {held.name} (model of {len(rep.segments)} swings, m={model.n_components}): "
            f"2D {seq.mean_2d_px:.2f} px, 3D {seq.mean_3d_mm:.1f} mm, angle {seq.mean_angle_rad:.3f} rad"
        )
    g = out["golf"]
    print(f"golf mean: 3D {np.mean([r['mean_3d_mm'] for r in g]):.1f} mm over {len(g)} held-out swings")
    sources = [("walk", t.path) for t in data.select("walk") if t.subject in {"02", "06", "07", "08"}]
    sources += [("run", t.path) for t in data.select("run") if t.subject == "09"]
    model, rep = learn(sources, "walk+run")
    seq, res = evaluate_sequence(model, data.trial("127_04").path, every=args.every)
    clf = StyleClassifier.from_model(model, by="activity")
    per_frame = [clf.predict(a).label for a in res.alpha]
    segments = segment_labels(clf, res.alpha, res.fps)
    out["transition"] = {
        "m": model.n_components,
        **seq.summary(),
        "activity_per_frame": per_frame,
        "segments": [[s.label, s.start, s.end] for s in segments],
    }
    changes = [i for i in range(1, len(per_frame)) if per_frame[i] != per_frame[i - 1]]
    print(
        f"walk-to-run 127_04 with the walk+run model (m={model.n_components}): 2D {seq.mean_2d_px:.2f} px, "
        f"3D {seq.mean_3d_mm:.1f} mm; nearest activity per frame starts '{per_frame[0]}', ends '{per_frame[-1]}', "
        f"changes at frames {changes[:10]}; segmented: "
        + ", ".join(f"{s.label} {s.start}-{s.end - 1}" for s in segments)
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
