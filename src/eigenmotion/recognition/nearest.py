"""Nearest-neighbour recognition in style space, with a reject option.

Distances are Mahalanobis under the model's prior (each alpha_i divided by sqrt(lambda_i)),
so that every eigen-motion counts in units of its own spread. As the paper notes, motion
(not pose) subspaces separate subjects and activities well enough for a closest-neighbour rule.

A nearest neighbour always names someone; a person the model never saw is named too. The
reject option answers ``"unknown"`` when the nearest training motion is farther than a
threshold calibrated on the training data itself (:func:`calibrate_reject`): leaving out one
label (subject) at a time shows how far a stranger's motions lie from the nearest motion of
the others, leaving out one trial at a time how far a known label's new trial lies from its
nearest neighbour; the threshold separates the two.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..models import LearnReport, MotionModel, PCAMotionModel

UNKNOWN = "unknown"


@dataclass(frozen=True)
class Prediction:
    """``label`` is the nearest training label, or :data:`UNKNOWN` when ``distance`` (to the
    nearest training motion) is beyond the classifier's reject distance; ``ranking`` lists
    every training label by distance either way."""

    label: str
    distance: float
    ranking: list[tuple[str, float]]

    @property
    def nearest(self) -> str:
        return self.ranking[0][0]


class StyleClassifier:
    """1-nearest-neighbour over the training motions' style coefficients.

    Parameters
    ----------
    alpha : (M, m) training coefficients; labels : M labels; scale : (m,) per-dimension sd;
    reject : distance beyond which a style is :data:`UNKNOWN` (None: never).
    """

    def __init__(self, alpha: NDArray, labels: list[str], scale: NDArray, reject: float | None = None):
        self.alpha = np.asarray(alpha, float)
        self.labels = list(labels)
        self.scale = np.asarray(scale, float)
        self.reject = reject

    @classmethod
    def from_model(cls, model: MotionModel, by: str = "subject", reject: bool = False) -> StyleClassifier:
        """The classifier of a model's training motions; with ``reject``, its reject distance
        calibrated on them (:func:`calibrate_reject`; None when there are too few labels)."""
        labels = [str(t.get(by, "?")) for t in model.training]
        m = model.n_components
        threshold = calibrate_reject(model, by).threshold if reject else None
        return cls(model.pca.training_alpha_, labels, np.sqrt(model.pca.eigenvalues_[:m]), threshold)

    def predict(self, alpha: NDArray) -> Prediction:
        """Nearest training label; a longer alpha (a tracker using more eigen-motions than the
        model's m) is cut to the classifier's dimensions, the eigen-motions being nested."""
        a = np.asarray(alpha, float)[: self.alpha.shape[1]]
        d = np.linalg.norm((self.alpha - a) / self.scale, axis=1)
        best: dict[str, float] = {}
        for lab, dist in zip(self.labels, d, strict=True):
            best[lab] = min(best.get(lab, np.inf), float(dist))
        ranking = sorted(best.items(), key=lambda kv: kv[1])
        label, distance = ranking[0]
        if self.reject is not None and distance > self.reject:
            label = UNKNOWN
        return Prediction(label, distance, ranking)


@dataclass(frozen=True)
class RejectCalibration:
    """The reject distance and the distances it was chosen from: ``unknown`` (each motion of a
    left-out label to the nearest motion of the other labels) and ``known`` (each motion of a
    left-out trial to the nearest remaining motion, for labels with more than one trial)."""

    threshold: float | None
    unknown: NDArray
    known: NDArray


def _nearest_distances(alpha: NDArray, scale: NDArray, train: list[int], test: list[int]) -> NDArray:
    """Distance (prior units) of each style ``test`` to its nearest among ``train``."""
    d = np.linalg.norm((alpha[test][:, None, :] - alpha[train][None]) / scale, axis=-1)
    return d.min(axis=1)


def calibrate_reject(model: MotionModel, by: str = "subject", unknown_quantile: float = 0.1) -> RejectCalibration:
    """The reject distance of a model's nearest-style classifier, from its own training motions.

    In the classifier's own space (the model's style coefficients of its training motions, in
    prior units), each label (subject, or activity) is left out in turn: the distances of its
    motions to the nearest motion of the other labels are what a stranger scores. Each trial of
    a label with several trials is left out in turn the same way: what a known label's new trial
    scores. The threshold minimises the sum of the two error rates (a known motion rejected, a
    stranger accepted), halfway between neighbouring distances. When no label has two trials
    there are no known distances, and the threshold is the ``unknown_quantile`` of the stranger
    distances. ``threshold`` is None when the model has fewer than two labels.

    The eigen-motions themselves are the model's, learned with every subject: a left-out
    subject's style is measured in a space that saw it (a stranger's projection also loses
    what the eigen-motions do not span), so the distances are those the classifier itself
    will compute.
    """
    labels = [str(t.get(by, "?")) for t in model.training]
    trials = [str(t.get("trial", i)) for i, t in enumerate(model.training)]
    scale = np.sqrt(model.pca.eigenvalues_[: model.n_components])
    return calibrate_styles(model.pca.training_alpha_, scale, labels, trials, unknown_quantile)


def calibrate_styles(
    alpha: NDArray, scale: NDArray, labels: list[str], trials: list[str], unknown_quantile: float = 0.1
) -> RejectCalibration:
    """:func:`calibrate_reject` on styles (M, m) in a space of per-dimension sd ``scale``,
    each with its label and trial."""
    alpha = np.asarray(alpha, float)
    scale = np.asarray(scale, float)
    empty = np.zeros(0)
    if len(set(labels)) < 2 or len(alpha) != len(labels):
        return RejectCalibration(None, empty, empty)
    idx = list(range(len(labels)))
    unknown = [
        _nearest_distances(alpha, scale, [i for i in idx if labels[i] != lab], [i for i in idx if labels[i] == lab])
        for lab in sorted(set(labels))
    ]
    known = []
    for trial in sorted(set(trials)):
        test = [i for i in idx if trials[i] == trial]
        train = [i for i in idx if trials[i] != trial and labels[i] == labels[test[0]]]
        if train:  # the nearest remaining motion of any label, as the classifier would see it
            known.append(_nearest_distances(alpha, scale, [i for i in idx if trials[i] != trial], test))
    d_unknown = np.concatenate(unknown)
    d_known = np.concatenate(known) if known else empty
    if len(d_known) == 0:
        return RejectCalibration(float(np.quantile(d_unknown, unknown_quantile)), d_unknown, d_known)
    values = np.unique(np.concatenate([d_known, d_unknown]))
    candidates = np.concatenate([[values[0] / 2], (values[1:] + values[:-1]) / 2, [values[-1] * 1.01]])
    errors = [np.mean(d_known > c) + np.mean(d_unknown <= c) for c in candidates]
    best = np.flatnonzero(np.isclose(errors, np.min(errors)))
    # among equally good thresholds, the middle one of the (contiguous) best run
    return RejectCalibration(float(candidates[best[len(best) // 2]]), d_unknown, d_known)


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
        clf = StyleClassifier(
            pca.training_alpha_, [labels[i] for i in train], np.sqrt(pca.eigenvalues_[: pca.n_components_])
        )
        for i in test:
            pred = clf.predict(pca.project(segs[i].angles))
            correct += pred.label == labels[i]
            total += 1
            confusion[(labels[i], pred.label)] += 1
    return {
        "accuracy": correct / total if total else float("nan"),
        "motions": total,
        "trials": len(trials),
        "confusion": {f"{a}->{b}": n for (a, b), n in sorted(confusion.items())},
    }
