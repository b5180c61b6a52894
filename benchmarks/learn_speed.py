"""How long learning the walk model from the bundled trials takes, next to reading its files.

    python benchmarks/learn_speed.py [--repeat 3] [--cache DIR]

The trials are those of ``eigenmotion learn --activity walk`` without paths: the bundled walk
files and subject 35's walks of ``cmu35WalkJog.mat``. In one run: the time to just read them
(every file parsed into a Motion, the ``.mat`` read once), then learning with an empty
cache of retargeted trials (cold: every trial read, retargeted and stored), then learning
again from the same cache (warm), ``--repeat`` times. The warm model is checked against the
cold one. ``--cache DIR`` uses (and keeps) that cache folder instead of a fresh temporary one.
On a checkout without :mod:`eigenmotion.cache`, every run learns from scratch.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import warnings

import numpy as np

from eigenmotion import data, load_motion
from eigenmotion.pipelines import learn


def sources() -> list:
    return [t.path for t in data.select("walk")] + [
        m for label, m in data.subject35_walks_and_jogs() if label == "walk"
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cache", help="cache folder to use and keep (default: a fresh temporary one)")
    ap.add_argument("--workers", type=int, default=0, help="also learn cold on this many worker processes")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    try:
        from eigenmotion.cache import CACHE_ENV
    except ImportError:  # code from before the cache: learning always starts from scratch
        CACHE_ENV = None
    folder = args.cache or tempfile.mkdtemp(prefix="eigenmotion-cache-")
    if CACHE_ENV:
        os.environ[CACHE_ENV] = folder

    t0 = time.perf_counter()
    files = [load_motion(t.path) for t in data.select("walk")]
    t1 = time.perf_counter()
    mat = [m for label, m in data.subject35_walks_and_jogs() if label == "walk"]
    t2 = time.perf_counter()
    print(
        f"read: {len(files)} bundled walk files in {t1 - t0:.2f} s, {len(mat)} walks of the .mat in {t2 - t1:.2f} s; "
        f"together {t2 - t0:.2f} s"
    )
    trials = sources()
    start = time.perf_counter()
    first, rep = learn(trials, "walk")
    cold = time.perf_counter() - start
    where = f"cache {folder}" if CACHE_ENV else "no cache in this code"
    print(f"learn, cold ({where}): {cold:.2f} s, {len(rep.segments)} cycles, m={first.n_components}")
    warm = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        model, rep = learn(trials, "walk")
        warm.append(time.perf_counter() - start)
    diff = max(
        float(np.abs(model.pca.mean_ - first.pca.mean_).max()),
        float(np.abs(model.pca.eigen_motions_ - first.pca.eigen_motions_).max()),
        float(np.abs(model.skeleton.offsets - first.skeleton.offsets).max()),
    )
    print(
        f"learn, warm: {' '.join(f'{w:.2f}' for w in warm)} s (best {min(warm):.2f} s, median {np.median(warm):.2f} s); "
        f"read alone: {t2 - t0:.2f} s; largest difference from the cold model {diff:.1e}"
    )
    if args.workers > 1 and CACHE_ENV:
        os.environ[CACHE_ENV] = tempfile.mkdtemp(prefix="eigenmotion-cache-")  # cold again
        start = time.perf_counter()
        pooled, _ = learn(trials, "walk", workers=args.workers)
        t_pool = time.perf_counter() - start
        same = np.array_equal(pooled.pca.eigen_motions_, first.pca.eigen_motions_)
        print(
            f"learn, cold on {args.workers} worker processes: {t_pool:.2f} s ({cold / t_pool:.2f}x the cold serial run); "
            f"the same model: {same}"
        )


if __name__ == "__main__":
    main()
