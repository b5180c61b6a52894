"""Motion-model figures: Q(m), held-out reconstruction error against m, learning time.

    python benchmarks/measure_models.py [--json OUT]

Walk: trained on subjects 02, 06, 07, 08; held out 10 and 35. Run: trained on 09 and the
jogs of 35 (``cmu35WalkJog.mat``); held out 02. Walk+run: all walks and runs of the training subjects. Reconstruction error of a
held-out cycle: project onto the first m eigen-motions and back; joint-angle error is the mean
absolute difference of the D angles (degrees), position error the mean joint distance (mm)
after forward kinematics on the subject's own skeleton with the true root.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

from eigenmotion import data, load_motion
from eigenmotion.cycles import detect_cycles
from eigenmotion.kinematics import forward
from eigenmotion.models import PCAMotionModel, normalise, prepare_trial
from eigenmotion.pipelines import learn


def held_out_cycles(trials, n_samples):
    out = []
    for t in trials:
        canon = prepare_trial(load_motion(t.path)).motion
        for c in detect_cycles(canon):
            ang = normalise(canon, c, [0.0, 0.5, 1.0], n_samples, True)[0]
            out.append((canon.skeleton, ang))
    return out


def recon_errors(model, cycles, m_values):
    rows = []
    for m in m_values:
        deg, mm = [], []
        for skel, ang in cycles:
            rec = model.reconstruct(ang[None], m=m)[0]
            deg.append(np.rad2deg(np.abs(rec - ang)).mean())
            z = np.zeros((len(ang), 3))
            z[:, 1] = 1.0
            p0 = forward(skel, z, np.zeros_like(z), ang)
            p1 = forward(skel, z, np.zeros_like(z), rec)
            mm.append(np.linalg.norm(p0 - p1, axis=-1).mean() * 1000)
        rows.append({"m": m, "deg": float(np.mean(deg)), "mm": float(np.mean(mm))})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    walk_test = {"10", "35"}
    jogs35 = [("run", m) for a, m in data.subject35_walks_and_jogs() if a == "run"]
    run_test = {"02"}
    setups = {
        "walk": (
            [t.path for t in data.select("walk") if t.subject not in walk_test],
            "walk",
            [t for t in data.select("walk") if t.subject in walk_test],
        ),
        "run": (
            [t.path for t in data.select("run") if t.subject not in run_test | {"35"}] + jogs35,
            "run",
            [t for t in data.select("run") if t.subject in run_test],
        ),
        "walk+run": (
            [("walk", t.path) for t in data.select("walk") if t.subject not in walk_test]
            + [("run", t.path) for t in data.select("run") if t.subject not in run_test | {"35"}]
            + jogs35,
            "walk+run",
            [],
        ),
    }
    report = {}
    for name, (sources, activity, test) in setups.items():
        start = time.perf_counter()
        model, rep = learn(sources, activity)
        seconds = time.perf_counter() - start
        q = model.pca.q()[:10]
        entry = {
            "motions": len(rep.segments),
            "subjects": sorted({g.subject for g in rep.segments}),
            "m_default": model.n_components,
            "Q": [float(v) for v in q],
            "learn_seconds": seconds,
            "skipped": len(rep.skipped),
        }
        if test:
            cycles = held_out_cycles(test, model.n_samples)
            # every eigen-motion of the same training data, to sweep m past the default
            full = PCAMotionModel(n_components=len(model.pca.eigenvalues_)).fit(model.training_motions)
            entry["held_out_cycles"] = len(cycles)
            entry["reconstruction"] = recon_errors(full, cycles, range(0, min(11, len(full.eigenvalues_) + 1)))
        report[name] = entry
        print(
            f"{name}: {entry['motions']} motions of subjects {entry['subjects']} ({entry['skipped']} trials skipped), "
            f"default m={entry['m_default']}, learned in {seconds:.1f} s"
        )
        print("  Q(m) m=1..10: " + " ".join(f"{v:.3f}" for v in q))
        for row in entry.get("reconstruction", []):
            print(
                f"  held-out ({entry['held_out_cycles']} cycles) m={row['m']:2d}: {row['deg']:.2f} deg, {row['mm']:.1f} mm"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=2)


if __name__ == "__main__":
    main()
