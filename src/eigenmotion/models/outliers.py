"""Bad training motions, found before PCA: joint-angle spikes and reconstruction outliers.

One bad cycle can own an eigen-motion: PCA spends a direction of style on whatever makes a
motion unlike all the others, and a capture glitch is more unlike the others than any person
is. Two tests find such motions before the model is fitted:

- **spikes**: a joint angle that goes out and comes back within one frame by more than a
  joint can turn (:func:`find_spike`), the trace of a capture or fitting glitch;
- **reconstruction outliers**: a motion that the eigen-motions of all the *other* trials
  reconstruct much worse than they reconstruct each other (:func:`reconstruction_outliers`):
  a trial left out in turn, its motions projected onto the PCA of the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

SPIKE_DEG = 30.0  # out and back within one frame, at 30 fps or more
SPIKE_REFERENCE_FPS = 30.0  # below this rate the allowance grows as 1 / fps^2 (smooth motion's own)
RESIDUAL_FACTOR = 4.0  # times the median leave-one-trial-out residual of the other motions
MIN_MOTIONS = 6  # fewer motions say too little about what is typical
MAX_REJECTED_FRACTION = 0.2


@dataclass(frozen=True)
class Rejection:
    """A training motion found bad: its trial, key frames (file frame numbers), why, and whether
    it was kept anyway (``keep_outliers``)."""

    trial: str
    keys: tuple[int, ...]
    reason: str
    mirrored: bool = False
    kept: bool = False

    def describe(self) -> str:
        where = f"{self.trial}{' (mirrored)' if self.mirrored else ''} frames {self.keys[0]}-{self.keys[-1]}"
        return f"{'kept' if self.kept else 'rejected'} the cycle of {where}: {self.reason}"


def find_spike(angles: NDArray, fps: float, names: list[str]) -> str | None:
    """Why a motion's joint angles (T, D) have a spike, or None.

    A spike is a frame whose angle differs from the mean of its two neighbours by more than
    :data:`SPIKE_DEG` (smooth motion at 30 fps stays below 17 degrees; at 120 fps below 6
    in walks and 24 in golf swings), the allowance growing as 1 / fps^2 below 30 fps.
    """
    a = np.asarray(angles, float)
    if len(a) < 3:
        return None
    excursion = np.abs(a[1:-1] - 0.5 * (a[:-2] + a[2:]))
    limit = np.radians(SPIKE_DEG) * max(1.0, (SPIKE_REFERENCE_FPS / fps) ** 2)
    t, d = np.unravel_index(int(np.argmax(excursion)), excursion.shape)
    if excursion[t, d] <= limit:
        return None
    return (
        f"joint-angle spike: {names[d]} goes {np.degrees(excursion[t, d]):.0f} degrees out and back at "
        f"frame {t + 1} of the cycle (more than {np.degrees(limit):.0f} in one frame)"
    )


def _loo_residuals(flat: NDArray, groups: NDArray, variance: float, n_components: int | None) -> NDArray:
    """Per motion, the rms residual of its reconstruction by the PCA of the motions of the other
    groups (the model's variance rule or ``n_components``), from one Gram matrix."""
    gram = flat @ flat.T
    out = np.zeros(len(flat))
    for g in np.unique(groups):
        test = np.flatnonzero(groups == g)
        train = np.flatnonzero(groups != g)
        if len(train) < 2:
            out[test] = np.nan
            continue
        k = gram[np.ix_(train, train)]
        row_mean = k.mean(axis=1)
        total_mean = float(row_mean.mean())
        centred = k - row_mean[:, None] - row_mean[None, :] + total_mean  # Gram of the centred training motions
        lam, vec = np.linalg.eigh(centred)
        lam, vec = lam[::-1], vec[:, ::-1]
        keep = lam > max(lam[0], 0.0) * 1e-12
        lam, vec = lam[keep], vec[:, keep]
        if len(lam) == 0:
            out[test] = np.nan
            continue
        if n_components is not None:
            m = min(int(n_components), len(lam))
        else:
            q = np.cumsum(lam) / lam.sum()
            m = int(np.searchsorted(q, variance - 1e-12) + 1)
        cross = gram[np.ix_(train, test)]  # training motion . test motion
        # the test motions minus the training mean, against the centred training motions
        inner = cross - row_mean[:, None] - cross.mean(axis=0)[None, :] + total_mean
        coef = (vec[:, :m].T @ inner) / np.sqrt(lam[:m])[:, None]  # (m, n_test)
        norm2 = gram[test, test] - 2.0 * cross.mean(axis=0) + total_mean
        out[test] = np.sqrt(np.maximum(norm2 - (coef**2).sum(axis=0), 0.0) / flat.shape[1])
    return out


def reconstruction_outliers(
    motions: NDArray,
    trials: list[str],
    variance: float = 0.9,
    n_components: int | None = None,
    factor: float = RESIDUAL_FACTOR,
) -> list[tuple[int, float, float]]:
    """Motions (M, S, D) that the other trials' eigen-motions cannot reconstruct.

    Each trial is left out in turn and its motions are projected onto the PCA (same rule for
    m) of the motions of the other trials; a motion is an outlier when its rms residual
    exceeds ``factor`` times the median residual of all of them (in the bundled data an unusual
    style, CMU 08_07's exaggerated stride, scores up to 3; the glitched 07_12 and 09_10 score 5
    to 8, whichever other trials they are learned with). Outliers are removed
    and the test repeated on the rest until none is found, at most
    :data:`MAX_REJECTED_FRACTION` of the motions, worst first; no test with fewer than
    :data:`MIN_MOTIONS` motions or two trials.

    Returns
    -------
    list of (index, residual, median residual of the others), radians, in the order found.
    """
    x = np.asarray(motions, float)
    flat = x.reshape(len(x), -1)
    groups = np.unique(np.asarray(trials), return_inverse=True)[1]
    alive = np.arange(len(x))
    found: list[tuple[int, float, float]] = []
    budget = int(MAX_REJECTED_FRACTION * len(x))
    while len(found) < budget and len(alive) >= MIN_MOTIONS and len(np.unique(groups[alive])) >= 2:
        res = _loo_residuals(flat[alive], groups[alive], variance, n_components)
        if not np.any(np.isfinite(res)):
            break
        median = float(np.nanmedian(res))
        order = [int(i) for i in np.argsort(-np.nan_to_num(res, nan=-1.0)) if res[i] > factor * median]
        if not order:
            break
        order = order[: budget - len(found)]
        found += [(int(alive[i]), float(res[i]), median) for i in order]
        alive = np.delete(alive, order)
    return found
