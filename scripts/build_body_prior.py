"""Rebuild the shipped body-proportion prior from the bundled motion capture.

    python scripts/build_body_prior.py     # writes src/eigenmotion/data/body_prior.npz

One exactly retargeted skeleton per bundled subject and file family
(:meth:`eigenmotion.shape.BodyPrior.from_motions`); held-out evaluations build their own
prior without the subject they evaluate.
"""

from __future__ import annotations

from eigenmotion import data
from eigenmotion.shape import BodyPrior
from eigenmotion.shape.prior import BUNDLED_FILE


def main() -> None:
    prior = BodyPrior.from_motions((t.subject, t.path) for t in data.trials())
    out = prior.save(data.root().parent / BUNDLED_FILE)
    print(
        f"wrote {out}: {len(prior.subjects)} skeletons of subjects {sorted(set(prior.subjects))}, "
        f"mean stature {prior.mean_stature:.3f} m"
    )


if __name__ == "__main__":
    main()
