"""Retargeting error of every bundled trial onto the canonical body model, per skeleton family.

    python benchmarks/retarget_errors.py [--json OUT]

For each trial: the mean distance (mm) between the canonical joints and the file's own
points they map to, after fitting the subject's offsets and every frame's pose, with the
offsets kept near the template (what learning uses) and fitted to the data (``exact``, the
subject's own body that the synthetic protocol tracks with). This error counts in every
tracking figure (which compares against the file's points).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from collections import defaultdict

import numpy as np

from eigenmotion import data
from eigenmotion.io import load_motion
from eigenmotion.retarget import CANONICAL_JOINTS, retarget


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rows = []
    started = time.perf_counter()
    for exact in (False, True):
        per_family: dict[str, list[float]] = defaultdict(list)
        per_joint: dict[str, list[np.ndarray]] = defaultdict(list)
        for trial in data.trials():
            res = retarget(load_motion(trial.path).without_leading_rest_frame(), exact=exact)
            per_family[res.family].append(res.mean_error_mm)
            per_joint[res.family].append(res.error_mm.mean(0))
            rows.append({"trial": trial.name, "family": res.family, "exact": exact, "mean_mm": res.mean_error_mm})
        print("offsets fitted to the data (exact):" if exact else "offsets near the template (learning):")
        for fam, errs in per_family.items():
            joints = np.mean(per_joint[fam], axis=0)
            worst = ", ".join(f"{CANONICAL_JOINTS[j]} {joints[j]:.1f}" for j in np.argsort(joints)[::-1][:3])
            print(
                f"  {fam:12s} {len(errs):3d} trials: mean {np.mean(errs):.2f} mm, worst trial {max(errs):.2f} mm; "
                f"worst joints: {worst}"
            )
    print(f"{len(rows)} fits in {time.perf_counter() - started:.1f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
