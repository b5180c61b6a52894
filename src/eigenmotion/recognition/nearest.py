"""Nearest-neighbour recognition in style space.

Distances are Mahalanobis under the model's prior (each alpha_i divided by sqrt(lambda_i)),
so that every eigen-motion counts in units of its own spread. As the paper notes, motion
(not pose) subspaces separate subjects and activities well enough for a closest-neighbour rule.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..models import MotionModel, PCAMotionModel
from ..models.learn import LearnReport


@dataclass(frozen=True)
class Prediction:
    label: str
    distance: float
    ranking: list[tuple[str, float]]


class StyleClassifier:
    """1-nearest-neighbour over the training motions' style coefficients.

    Parameters
    ----------
    alpha : (M, m) training coefficients; labels : M labels; scale : (m,) per-dimension sd.
    """

    def __init__(self, alpha: NDArray, labels: list[str], scale: NDArray):
        self.alpha = np.asarray(alpha, float)
        self.labels = list(labels)
        self.scale = np.asarray(scale, float)

    @classmethod
    def from_model(cls, model: MotionModel, by: str = "subject") -> StyleClassifier:
        labels = [str(t.get(by, "?")) for t in model.training]
        m = model.n_components
        return cls(model.pca.training_alpha_, labels, np.sqrt(model.pca.eigenvalues_[:m]))

    def predict(self, alpha: NDArray) -> Prediction:
        """Nearest training label; a longer alpha (a tracker using more eigen-motions than the
        model's m) is cut to the classifier's dimensions, the eigen-motions being nested."""
        a = np.asarray(alpha, float)[: self.alpha.shape[1]]
        d = np.linalg.norm((self.alpha - a) / self.scale, axis=1)
        best: dict[str, float] = {}
        for lab, dist in zip(self.labels, d, strict=True):
            best[lab] = min(best.get(lab, np.inf), float(dist))
        ranking = sorted(best.items(), key=lambda kv: kv[1])
        return Prediction(ranking[0][0], ranking[0][1], ranking)


def leave_one_trial_out(report: LearnReport, n_components: int, by: str = "subject", cyclic: bool = True) -> dict:
    """Identity (or activity) accuracy: each trial's motions classified by a model (and
    neighbours) learned without that trial. Trials whose label has no other trial are skipped."""
    segs = report.segments
    labels = [seg.subject if by == "subject" else seg.label for seg in segs]
    trials = sorted({seg.trial for seg in segs})
    correct = total = 0
    confusion: Counter = Counter()
    for trial in trials:
        test = [i for i, s in enumerate(segs) if s.trial == trial]
        train = [i for i, s in enumerate(segs) if s.trial != trial]
        if labels[test[0]] not in {labels[i] for i in train}:
            continue
        x = np.stack([segs[i].angles for i in train])
        pca = PCAMotionModel(n_components=min(n_components, len(train) - 1), cyclic=cyclic).fit(x)
        clf = StyleClassifier(pca.training_alpha_, [labels[i] for i in train],
                              np.sqrt(pca.eigenvalues_[: pca.n_components_]))  # fmt: skip
        for i in test:
            pred = clf.predict(pca.project(segs[i].angles))
            correct += pred.label == labels[i]
            total += 1
            confusion[(labels[i], pred.label)] += 1
    return {"accuracy": correct / total if total else float("nan"), "motions": total, "trials": len(trials),
            "confusion": {f"{a}->{b}": n for (a, b), n in sorted(confusion.items())}}  # fmt: skip
