"""Does a walk model's style space encode the person or the file family?

    python benchmarks/file_families.py [MODEL.npz] [--components K]

Without a model, the walk model of ``eigenmotion learn --activity walk`` (the bundled walks and
subject 35's walks of the ``.mat``) is learned first. Printed: every training trial's first
three style coefficients (alpha_1..3, min..max over its cycles), with its family; then, for
each subject with walks in two families (CMU 02 and 07: ASF/AMC and cgspeed Daz BVH), in the
prior's units (alpha_i / sqrt(lambda_i), the model's m components or ``--components``): each
cycle's distance to the nearest cycle of the same subject in the other family against its
distance to the nearest cycle of any other subject, and identity recognition across families
(nearest-neighbour classifier of :mod:`eigenmotion.recognition` holding every training
cycle but the subject's cycles of this family, which it then names).
"""

from __future__ import annotations

import argparse
import warnings
from collections import defaultdict

import numpy as np

from eigenmotion import data
from eigenmotion.models import MotionModel
from eigenmotion.pipelines import learn
from eigenmotion.recognition import StyleClassifier


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("model", nargs="?")
    ap.add_argument("--components", type=int)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    if args.model:
        model = MotionModel.load(args.model)
    else:
        trials = [t.path for t in data.select("walk")]
        trials += [m for label, m in data.subject35_walks_and_jogs() if label == "walk"]
        model, _ = learn(trials, "walk")
    alpha = model.pca._all_training_alpha
    rows: dict[tuple[str, str], list] = defaultdict(list)
    for t, a in zip(model.training, alpha, strict=True):
        rows[(t["trial"], t["family"])].append(a[:3])
    print(f"{'trial':7s} {'family':12s} n  {'alpha_1':>14s} {'alpha_2':>14s} {'alpha_3':>14s}")
    for (trial, family), values in sorted(rows.items(), key=lambda kv: (kv[0][0].split("_")[0], kv[0][1], kv[0][0])):
        v = np.array(values)
        cells = " ".join(f"{v[:, k].min():+6.1f}..{v[:, k].max():+6.1f}" for k in range(3))
        print(f"{trial:7s} {family:12s} {len(v)}  {cells}")
    q = model.pca.q()
    m = args.components or model.n_components
    print(f"Q(m), m=1..10: {' '.join(f'{x:.3f}' for x in q[:10])}; the model's m = {model.n_components}")
    scale = np.sqrt(model.pca.eigenvalues_[:m])
    z = alpha[:, :m] / scale
    subject = np.array([t["subject"] for t in model.training])
    family = np.array([t["family"] for t in model.training])
    print(f"across families, in prior units over {m} components:")
    for s in sorted(set(subject)):
        fams = sorted(set(family[subject == s]))
        if len(fams) < 2:
            continue
        for fa in fams:
            probe = (subject == s) & (family == fa)
            same = (subject == s) & (family != fa)
            other = subject != s
            d_same = np.linalg.norm(z[probe][:, None] - z[same][None], axis=-1).min(1)
            d_other = np.linalg.norm(z[probe][:, None] - z[other][None], axis=-1).min(1)
            gallery = ~probe
            clf = StyleClassifier(alpha[gallery, :m], list(subject[gallery]), scale)
            named = [clf.predict(a).label for a in alpha[probe, :m]]
            print(
                f"  {s} {fa:12s} cycles ({probe.sum()}): nearest same-subject cycle of the other family "
                f"{np.median(d_same):.2f}, nearest other subject's {np.median(d_other):.2f} (medians); "
                f"nearer in {int((d_same < d_other).sum())}/{probe.sum()}; recognised as {s} in "
                f"{named.count(s)}/{len(named)} ({' '.join(named)})"
            )


if __name__ == "__main__":
    main()
