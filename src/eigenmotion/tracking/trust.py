"""Outside the model: frame by frame, whether a tracked motion is one the motion model describes.

A tracker always returns an answer; this module says when the answer should not be trusted.
Five per-frame scores, each a number that grows as the motion leaves the model:

- ``style``: the fitted style's distance under the PPCA prior. The Mahalanobis distance
  d_t^2 = sum_i alpha_ti^2 / lambda_i is chi-square with m dofs under the prior; the score is
  its Wilson-Hilferty normal deviate, ((d_t^2 / m)^(1/3) - (1 - 2/(9m))) / sqrt(2/(9m)),
  about N(0, 1) for a style drawn from the prior, whatever m.
- ``phase`` (cyclic models): how far the phase rate, over ``seconds`` about the frame, is from
  the model's cadence times the legs' activity in the images (the rate the tracker's cadence
  prior expects), in units of the cadence: 1 for a phase that stalls while the legs move, or
  runs at twice the cadence.
- ``residual``: each frame's RMS observation residual against the term's noise level, the
  largest over the terms. The level is the refinement's estimate (the RMS of the whitened
  residuals, :func:`refine.noise_scales`, floored at ``noise_floor``) taken robustly, as the
  median over frames: it follows the data (noisy detections are not outside the model), and a
  stretch of frames that fits far worse than the rest of its sequence stands out.
- ``angles``: the RMS of the refinement's joint-angle residual delta_t = theta_t -
  psi(mu_t, alpha_t) in units of its prior sd (``RefineOptions.residual_sd``): how far the
  pose had to leave the model's subspace to fit the images (0 for a result on the model).
- ``restarts``: the window's restarts (:attr:`TrackResult.reinitialised`) per second, over
  ``seconds`` about the frame.

A frame is *evidence* when any score exceeds its threshold, and *outside the model* when most
frames over ``seconds`` (0.5 s, centred) are evidence: a single spike is not enough, half a
second of doubt is. The thresholds (:data:`CALIBRATION`) were set on the training walks only
(CMU subjects 02, 06, 07, 08, each tracked through a walk model learned from the other three),
by ``benchmarks/outside_model.py --calibrate``; nothing here changes the tracking result.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..kinematics import pose_body
from .options import RefineOptions
from .window import Tracker, TrackResult

SCORES = ("style", "phase", "residual", "angles", "restarts")


@dataclass(frozen=True)
class TrustThresholds:
    """Per-score thresholds (see the module notes for each score's unit) and the span
    ``seconds`` of the phase and restart scores and of the majority vote."""

    style: float
    phase: float
    residual: float
    angles: float
    restarts: float
    seconds: float = 0.5

    def of(self, name: str) -> float:
        return float(getattr(self, name))


# Printed by ``python benchmarks/outside_model.py --calibrate --every 4``: each training subject's
# bundled walks (02, 06, 07, 08) tracked at 30 fps through a walk model of the other three; per
# score, 1.25 x the 99th percentile over the frames of the walks tracked within 50 mm (24 of 26).
# Held-out subjects (35, 10) were not used. The scores are in each model's own units (prior
# sds, cadences, noise levels); other models use these thresholds too, uncalibrated for them.
CALIBRATION = TrustThresholds(style=3.18, phase=0.42, residual=2.31, angles=1.56, restarts=2.21)


@dataclass
class OutsideModel:
    """Per-frame scores, the frames where any exceeds its threshold (``evidence``), and the
    smoothed verdict ``outside_model`` (T,) booleans."""

    scores: dict[str, NDArray]
    evidence: NDArray
    outside_model: NDArray
    thresholds: TrustThresholds
    exceeded: dict[str, NDArray] = field(default_factory=dict)

    @property
    def outside_model_fraction(self) -> float:
        return float(np.mean(self.outside_model)) if len(self.outside_model) else 0.0

    def reasons(self) -> dict[str, float]:
        """Per score, the fraction of the flagged frames where it exceeds its threshold."""
        flagged = self.outside_model
        if not flagged.any():
            return {k: 0.0 for k in self.scores}
        return {k: float(np.mean(self.exceeded[k][flagged])) for k in self.scores}


def _span(fps: float, seconds: float) -> int:
    """Half-width (frames) of a centred window of about ``seconds``."""
    return max(1, round(seconds * fps / 2))


def centred_mean(x: NDArray, half: int) -> NDArray:
    """Mean of ``x`` over [t - half, t + half] (shorter at the ends), NaNs left out (NaN where all are)."""
    x = np.asarray(x, float)
    ok = np.isfinite(x)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
    k = np.concatenate([[0], np.cumsum(ok)])
    t = np.arange(len(x))
    lo, hi = np.maximum(t - half, 0), np.minimum(t + half + 1, len(x))
    n = k[hi] - k[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (c[hi] - c[lo]) / np.maximum(n, 1), np.nan)


def style_score(tracker: Tracker, alpha: NDArray) -> NDArray:
    """Wilson-Hilferty normal deviate of each frame's squared Mahalanobis distance under the
    PPCA prior (chi-square with m dofs): about N(0, 1) for styles drawn from the prior."""
    m = alpha.shape[1]
    d2 = np.sum((alpha / tracker.style_sd[:m]) ** 2, axis=1)
    v = 2.0 / (9.0 * m)
    return ((d2 / m) ** (1.0 / 3.0) - (1.0 - v)) / np.sqrt(v)


def phase_score(tracker: Tracker, mu: NDArray, activity: NDArray, fps: float, seconds: float) -> NDArray:
    """|phase rate - cadence x leg activity| / cadence over ``seconds`` about each frame (cyclic
    models; zeros otherwise)."""
    n = len(mu)
    if not tracker.model.cyclic or n < 2:
        return np.zeros(n)
    rate = tracker.cadence(fps)[0]
    h = _span(fps, seconds)
    t = np.arange(n)
    lo, hi = np.maximum(t - h, 0), np.minimum(t + h, n - 1)
    observed = (mu[hi] - mu[lo]) / np.maximum(hi - lo, 1)
    expected = rate * centred_mean(activity, h)
    return np.abs(observed - expected) / rate


def residual_score(terms: Sequence, result: TrackResult, floor: float) -> NDArray:
    """Per frame, the largest over the terms of its RMS observation residual in units of the
    term's noise level; NaN where no term observes the frame. The noise level is the
    refinement's maximum-likelihood one (the RMS of the whitened residuals), taken robustly:
    the median over frames of each frame's RMS, so that the frames being judged do not set
    their own yardstick; never below ``floor`` (``RefineOptions.noise_floor``)."""
    n = len(result.mu)
    frames = np.arange(n)
    out = np.full(n, np.nan)
    body = pose_body(result.skeleton, result.g[:, :3], result.g[:, 3:], result.angles)
    for term in terms:
        r, _ = term.residuals(frames, body)
        mask = term.observed(frames) & np.isfinite(r)
        count = mask.sum(axis=1)
        ss = (np.where(mask, r, 0.0) ** 2).sum(axis=1)
        rms = np.where(count > 0, np.sqrt(ss / np.maximum(count, 1)), np.nan)
        if not np.isfinite(rms).any():
            continue
        level = max(float(np.nanmedian(rms)), floor)
        out = np.fmax(out, rms / level)
    return out


def angle_score(tracker: Tracker, result: TrackResult, residual_sd: float) -> NDArray:
    """RMS of the joint-angle residual theta_t - psi(mu_t, alpha_t) in units of its prior sd."""
    delta = result.angles - tracker.model.pose(result.mu, result.alpha).pose
    return np.sqrt(np.mean(delta**2, axis=1)) / residual_sd


def restart_score(result: TrackResult, seconds: float) -> NDArray:
    """The window's restarts per second over ``seconds`` about each frame."""
    n = len(result.mu)
    hits = np.zeros(n)
    idx = np.asarray([i for i in result.reinitialised if 0 <= i < n], int)
    np.add.at(hits, idx, 1.0)
    h = _span(result.fps, seconds)
    return centred_mean(hits, h) * result.fps


def frame_scores(
    tracker: Tracker,
    terms: Sequence,
    result: TrackResult,
    seconds: float = 0.5,
    refinement: RefineOptions | None = None,
) -> dict[str, NDArray]:
    """The five per-frame scores of a tracked (and usually refined) sequence (module notes)."""
    o = refinement or RefineOptions()
    n = len(result.mu)
    if not tracker.model.cyclic:
        activity = np.ones(n)
    elif result.activity is not None and len(result.activity) == n:
        activity = result.activity
    else:
        activity = tracker.limb_activity(terms, n, result.fps)
    # a result on the model (no residual) scores 0 whatever the sd; the default's keeps the unit
    sd = o.residual_sd if o.residual_sd is not None else float(RefineOptions.residual_sd or 0.05)
    return {
        "style": style_score(tracker, result.alpha),
        "phase": phase_score(tracker, result.mu, activity, result.fps, seconds),
        "residual": residual_score(terms, result, o.noise_floor),
        "angles": angle_score(tracker, result, sd),
        "restarts": restart_score(result, seconds),
    }


def majority(evidence: NDArray, fps: float, seconds: float) -> NDArray:
    """True where more than half of the frames over ``seconds`` about each frame are evidence."""
    return centred_mean(np.asarray(evidence, float), _span(fps, seconds)) > 0.5


def outside_model(
    tracker: Tracker,
    terms: Sequence,
    result: TrackResult,
    thresholds: TrustThresholds = CALIBRATION,
    refinement: RefineOptions | None = None,
) -> OutsideModel:
    """Which frames of a tracked sequence the model does not describe (module notes).

    ``tracker`` and ``terms`` are the ones that produced ``result`` (a refined result or the
    sliding window's); ``refinement`` the options it was refined with (for the joint-angle
    residual's prior sd). Reads the result, never changes it.
    """
    scores = frame_scores(tracker, terms, result, thresholds.seconds, refinement)
    return classify(scores, result.fps, thresholds)


def classify(scores: dict[str, NDArray], fps: float, thresholds: TrustThresholds = CALIBRATION) -> OutsideModel:
    """Threshold per-frame scores, then the majority vote over ``thresholds.seconds``."""
    exceeded = {k: np.nan_to_num(v, nan=0.0) > thresholds.of(k) for k, v in scores.items()}
    evidence = np.any(np.stack(list(exceeded.values())), axis=0)
    return OutsideModel(scores, evidence, majority(evidence, fps, thresholds.seconds), thresholds, exceeded)
