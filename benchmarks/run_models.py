"""Run models: Q(m), and tracking of runners the model has never seen (leave one subject out).

    python benchmarks/run_models.py [--every 4] [--extra DIR] [--mirror] [--protocols lab,user]
                                    [--subjects 02,09,...] [--json OUT]

Training runners: the bundled runs of CMU subjects 02 (02_03), 09 (09_*), 16 (16_35, 16_36),
35 (the jog 35_17 and the jogs 35_19..35_26 of ``cmu35WalkJog.mat``; the file's 35_17 is the
same capture as the bundled BVH and is left out so that it is not learned twice), 102 (102_05)
and 127 (127_08); ``--extra DIR`` adds those runs from DIR that are not bundled (``16_35``,
``16_36``, ``127_08``, ``102_05``, e.g. ``../shared/mocap/cmu/bvh_max`` of a checkout without them).
A subject none of whose trials yields a gait cycle (102_05 is shorter than one stride) is not
learned from and is tracked as a held-out runner by every model.

Printed: the run model of all training runners (its cycles, rejections, Q(m) for m = 1..8);
then per protocol (lab: own skeleton, full camera; user: skeleton estimated from the 2D joints
given the height, camera pose estimated from the intrinsics) a table of one tracked trial per
subject at 30 fps (``--every 4``): absolute 3D error, MPJPE, PA-MPJPE (mm), the sliding window's
restarts and the fraction of frames judged outside the model: ``floor`` (the model of all
runners on its own training trials), ``loso`` (each subject tracked through the model learned
without it) and ``held-out`` (runners no model learned from). Means are over trials, then per
subject and over subjects.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

from eigenmotion import data
from eigenmotion.evaluation import evaluate_sequence
from eigenmotion.models.training import subject_of, trial_name
from eigenmotion.pipelines import learn
from eigenmotion.tracking import TrackerOptions

PROTOCOLS = {
    "lab": dict(skeleton="own", camera="full"),
    "user": dict(skeleton="estimated", camera="intrinsics"),
}
# one tracked trial per subject (the first of each subject's runs unless named here)
TRACKED = {"09": ["09_01"], "16": ["16_35"], "35": ["35_17"]}
METRICS = ("mean_3d_mm", "mpjpe_mm", "pa_mpjpe_mm", "restarts", "outside")


def training_sources(extra: Path | None) -> dict[str, list]:
    """Subject -> its run trials (paths, or Motions of the 30 fps jog file)."""
    by_subject: dict[str, list] = {}
    for t in data.select("run"):
        by_subject.setdefault(t.subject, []).append(t.path)
    bundled = {t.name for t in data.select("run")}
    for activity, motion in data.subject35_walks_and_jogs():
        if activity == "run" and trial_name(motion) not in bundled:
            by_subject.setdefault("35", []).append(motion)
    if extra is not None:
        for p in sorted(extra.glob("*/*.bvh")):
            if p.stem in RUNS_EXTRA and p.stem not in bundled:
                by_subject.setdefault(subject_of(p), []).append(p)
    return by_subject


RUNS_EXTRA = ("16_35", "16_36", "102_05", "127_08")


def tracked_trials(sources: dict[str, list]) -> dict[str, list[Path]]:
    out = {}
    for subject, items in sources.items():
        files = [p for p in items if isinstance(p, Path)]
        names = TRACKED.get(subject)
        chosen = [p for p in files if trial_name(p) in names] if names else files[:1]
        out[subject] = chosen or files[:1]
    return out


def learn_runs(sources: dict[str, list], exclude: str | None, mirror: bool):
    items = [i for s, lst in sources.items() if s != exclude for i in lst]
    return learn(items, "run", mirror=mirror)


def track(model, path: Path, every: int, protocol: str, options: TrackerOptions | None = None) -> dict:
    res, tracked = evaluate_sequence(model, path, options, every=every, **PROTOCOLS[protocol])
    return {
        "trial": trial_name(path),
        "frames": res.frames,
        "mean_3d_mm": res.mean_3d_mm,
        "mpjpe_mm": res.mpjpe_mm,
        "pa_mpjpe_mm": res.pa_mpjpe_mm,
        "restarts": len(tracked.reinitialised),
        "outside": res.outside_model_fraction if res.outside_model_fraction is not None else float("nan"),
    }


def row(label: str, vals: dict) -> str:
    return (
        f"  {label:16s} {vals['mean_3d_mm']:7.1f} {vals['mpjpe_mm']:7.1f} {vals['pa_mpjpe_mm']:7.1f} "
        f"{vals['restarts']:8.1f} {vals['outside']:8.2f}"
    )


def mean_of(rows: list[dict]) -> dict:
    return {k: float(np.mean([r[k] for r in rows])) for k in METRICS}


def print_table(title: str, per_subject: dict[str, list[dict]]) -> dict:
    print(f"{title}\n  {'trial':16s} {'3D mm':>7s} {'MPJPE':>7s} {'PA':>7s} {'restarts':>8s} {'outside':>8s}")
    means = {}
    for subject, rows in per_subject.items():
        for r in rows:
            print(row(f"{r['trial']} ({r['frames']} fr)", r))
        if len(rows) > 1:
            print(row(f"subject {subject}", mean_of(rows)))
        means[subject] = mean_of(rows)
    if means:
        print(row("mean of subjects", mean_of(list(means.values()))), flush=True)
    return means


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--every", type=int, default=4, help="every k-th mocap frame (4: 30 fps)")
    ap.add_argument("--extra", type=Path, help="folder of more runs (subject folders of BVH files)")
    ap.add_argument("--mirror", action="store_true", help="learn mirrored cycles too")
    ap.add_argument("--protocols", default="lab,user")
    ap.add_argument("--subjects", help="comma-separated subjects to leave out (default: every training runner)")
    ap.add_argument("--no-floor", action="store_true", help="skip the training-trial floor")
    ap.add_argument("--components", type=int, help="TrackerOptions.components (default: the library's)")
    ap.add_argument("--max-style-sd", type=float, help="TrackerOptions.max_style_sd (default: the library's)")
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    changed = {k: v for k, v in (("components", args.components), ("max_style_sd", args.max_style_sd)) if v}
    opts = TrackerOptions(**changed) if changed else None
    sources = training_sources(args.extra)
    t0 = time.perf_counter()
    model, rep = learn_runs(sources, None, args.mirror)
    learned = {s.subject for s in rep.segments}
    print(
        f"run model of all runners: {len(rep.segments)} cycles of subjects {', '.join(sorted(learned))} "
        f"(mirror={args.mirror}), m={model.n_components}, learned in {time.perf_counter() - t0:.1f} s"
    )
    for path, why in rep.skipped:
        print(f"  skipped {Path(str(path)).name}: {why}")
    for r in rep.rejected:
        print(f"  rejected {r.trial} {r.keys}{' (mirrored)' if r.mirrored else ''}: {r.reason}")
    q = model.pca.q()
    print("  Q(m), m=1..8: " + " ".join(f"{v:.3f}" for v in q[:8]))
    tracked = tracked_trials(sources)
    held_out = {s: p for s, p in tracked.items() if s not in learned}
    subjects = [s for s in tracked if s in learned]
    if args.subjects:
        subjects = [s for s in subjects if s in args.subjects.split(",")]
    out: dict = {"q": q[:8].tolist(), "cycles": len(rep.segments), "m": model.n_components, "protocols": {}}
    loso_models = {}
    for s in subjects:
        loso_models[s] = learn_runs(sources, s, args.mirror)[0]
    for protocol in args.protocols.split(","):
        kw = PROTOCOLS[protocol]
        print(f"\n== protocol {protocol}: skeleton {kw['skeleton']}, camera {kw['camera']}, every {args.every}")
        res: dict = {}
        if not args.no_floor:
            floor = {s: [track(model, p, args.every, protocol, opts) for p in tracked[s]] for s in subjects}
            res["floor"] = {"trials": floor, "subjects": print_table("floor (training trials, model of all)", floor)}
        loso = {s: [track(loso_models[s], p, args.every, protocol, opts) for p in tracked[s]] for s in subjects}
        res["loso"] = {"trials": loso, "subjects": print_table("leave one subject out", loso)}
        if held_out:
            ho = {s: [track(model, p, args.every, protocol, opts) for p in ps] for s, ps in held_out.items()}
            res["held_out"] = {"trials": ho, "subjects": print_table("held out (no model learned from them)", ho)}
        out["protocols"][protocol] = res
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
