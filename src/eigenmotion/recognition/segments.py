"""Activity (or identity) frame by frame, through transitions: a switching-cost segmentation.

A tracker with a style per window (free to drift, as through a walk-to-run transition) gives a
style alpha_t at every frame. Classifying each frame alone flickers where two labels are about
equally near; instead, a label sequence is chosen that minimises the sum over frames of
0.5 * d_t(label)^2 (d: the Mahalanobis distance of alpha_t to the nearest training motion of
that label, see :class:`StyleClassifier`) plus a cost per change of label. The cost is stated
in seconds (``switch_s``): a change must be supported by about that long of better fit (at unit
cost per frame), so the result does not depend on the frame rate. Solved exactly by dynamic
programming (Viterbi) over the labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from .nearest import StyleClassifier


@dataclass(frozen=True)
class Segment:
    """Frames ``start`` to ``end`` (exclusive) carry ``label``."""

    label: str
    start: int
    end: int


def label_distances(classifier: StyleClassifier, alpha: NDArray) -> tuple[list[str], NDArray]:
    """The labels and, per frame, the distance of alpha_t to each label's nearest training style, (T, L)."""
    a = np.atleast_2d(np.asarray(alpha, float))
    labels = sorted(set(classifier.labels))
    rows = [classifier.predict(at).ranking for at in a]
    return labels, np.array([[dict(r)[lab] for lab in labels] for r in rows])


def segment_labels(classifier: StyleClassifier, alpha: NDArray, fps: float, switch_s: float = 0.5) -> list[Segment]:
    """The label segments of a sequence of styles (T, m) (see the module notes)."""
    a = np.atleast_2d(np.asarray(alpha, float))
    if len(a) == 0:
        return []
    if not np.all(np.isfinite(a)):
        raise ValueError("alpha holds NaN or infinite values")
    if a.shape[1] < classifier.alpha.shape[1]:
        raise ValueError(
            f"alpha has {a.shape[1]} coefficients per frame; the classifier needs {classifier.alpha.shape[1]}"
        )
    labels, dist = label_distances(classifier, a)
    cost = 0.5 * dist**2
    penalty = switch_s * fps
    n, k = cost.shape
    total = cost[0].copy()
    back = np.zeros((n, k), int)
    for t in range(1, n):
        stay = total
        best_prev = int(np.argmin(total))
        switch = total[best_prev] + penalty
        back[t] = np.where(stay <= switch, np.arange(k), best_prev)
        total = np.minimum(stay, switch) + cost[t]
    path = np.empty(n, int)
    path[-1] = int(np.argmin(total))
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    cuts = [0, *(np.flatnonzero(np.diff(path)) + 1).tolist(), n]
    return [Segment(labels[path[s]], s, e) for s, e in pairwise(cuts)]


def frame_labels(segments: list[Segment]) -> list[str]:
    """One label per frame from segments."""
    return [seg.label for seg in segments for _ in range(seg.end - seg.start)]
