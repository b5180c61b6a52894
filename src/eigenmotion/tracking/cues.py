"""Cues read off the observations before and during tracking: where the subject is, how much
the legs move, how fast each foot moves, and where a golf swing's key postures are.

They read the terms that observe joints directly (the
:class:`~eigenmotion.tracking.protocol.JointObservations` capability: 2D keypoints, 3D points)
and ignore the others."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from ..cycles import CONTACT_POINTS, CycleDetectionError, swing_key_frames
from ..skeleton import Skeleton
from .protocol import JointObservations, Locates

ACTIVITY_BASELINE_S = 0.25  # seconds over which the legs' image displacement is measured


def limb_activity(skel: Skeleton, terms: Sequence, n_frames: int, fps: float) -> NDArray:
    """Per frame, how much the legs move in the images, 0 (standing) to 1 (walking or running).

    The speed of the ankles relative to the hips, in body heights per second (from their
    displacement over a quarter second, which keeps keypoint noise small), smoothed over
    half a second and divided by half its 80th percentile over the sequence, clipped to
    [0, 1]. The cadence prior expects the phase to advance at ``activity`` times the
    training rate, so that a subject standing still holds the phase instead of being
    forced through steps. Ones when no term shows both ankles and hips.
    """
    names = skel.names
    for term in terms:
        if not isinstance(term, JointObservations):
            continue
        cols = {names[j]: k for k, j in enumerate(term.joints)}
        if not all(n in cols for n in ("l_ankle", "r_ankle", "l_hip", "r_hip")):
            continue
        kp = term.tracks()
        hips = 0.5 * (kp[:, cols["l_hip"]] + kp[:, cols["r_hip"]])
        rel = np.stack([kp[:, cols["l_ankle"]] - hips, kp[:, cols["r_ankle"]] - hips], axis=1)
        leg = np.linalg.norm(kp[:, cols["l_ankle"]] - hips, axis=-1)
        leg = leg[np.isfinite(leg)]
        if len(leg) == 0:  # no frame shows the left leg: no activity to measure
            break
        height = float(np.median(leg)) * 2.0
        # displacement over a quarter second: keypoint noise adds the same error to any
        # difference, so a longer baseline keeps it small against the limbs' real motion
        speed = _displacement_rate(rel, fps).mean(-1) / max(height, 1.0)
        ok = np.isfinite(speed)
        if ok.sum() < 3:
            break
        speed = np.interp(np.arange(n_frames), np.flatnonzero(ok), speed[ok])
        smooth = uniform_filter1d(speed, max(1, int(0.5 * fps)), mode="nearest")
        ref = 0.5 * np.percentile(smooth, 80)
        return np.clip(smooth / ref, 0.0, 1.0) if ref > 0 else np.ones(n_frames)
    return np.ones(n_frames)


def _displacement_rate(x: NDArray, fps: float) -> NDArray:
    """|x(t + k) - x(t - k)| / (2k / fps) for tracks (T, ..., c), k frames = half the activity
    baseline; ends padded with the first / last value; NaN where either end is missing."""
    k = max(1, round(ACTIVITY_BASELINE_S * fps / 2))
    padded = np.concatenate([np.repeat(x[:1], k, axis=0), x, np.repeat(x[-1:], k, axis=0)])
    return np.linalg.norm(padded[2 * k :] - padded[: -2 * k], axis=-1) * fps / (2 * k)


def foot_speed(skel: Skeleton, terms: Sequence, joints3d: NDArray, fps: float) -> NDArray:
    """(T, 4) speed (m/s) of each of :data:`CONTACT_POINTS` as the observations show it: the
    point's displacement over the activity baseline (a quarter second), in metres at the
    positions of ``joints3d`` (a tracked estimate; e.g. pixels at that depth). Several terms:
    the fastest (a foot moving along one camera's line of sight looks still in that camera
    only). NaN where no term observes the point.
    """
    n = len(joints3d)
    out = np.full((n, len(CONTACT_POINTS)), np.nan)
    for term in terms:
        if not isinstance(term, JointObservations):
            continue
        obs = term.tracks()
        if len(obs) != n:
            continue
        for c, name in enumerate(CONTACT_POINTS):
            cols = np.flatnonzero(np.asarray(term.joints) == skel.index(name))
            if not len(cols):
                continue
            v = _displacement_rate(obs[:, cols[0]], fps)
            v = v * term.metres_per_unit(joints3d[:, None, skel.index(name)])[:, 0]
            out[:, c] = np.fmax(out[:, c], v)
    return out


def phase_from_hands(
    skel: Skeleton, key_phases: Sequence[float], terms: Sequence, n_frames: int, fps: float
) -> NDArray | None:
    """Acyclic models (golf): phase through the key postures found in the hand tracks.

    The hands' height relative to the hips (or to the other joints) gives the top of
    the backswing, the hit and the finish as for motion capture; the phase is piecewise
    linear through the model's key phases and clamped outside the swing (section 5.4.1).
    Returns None when no swing is found in the observations.
    """
    names = skel.names
    for term in terms:
        if not isinstance(term, JointObservations) or len(key_phases) < 2:
            continue
        cols = {names[j]: k for k, j in enumerate(term.joints)}
        hands = [cols[n] for n in ("l_wrist", "r_wrist") if n in cols]
        if not hands:
            continue
        ref = [cols[n] for n in ("l_hip", "r_hip", "pelvis") if n in cols] or list(range(len(term.joints)))
        up = term.heights()
        h = np.nanmean(up[:, hands], axis=1) - np.nanmean(up[:, ref], axis=1)
        ok = np.isfinite(h)
        if ok.sum() < 10:
            continue
        h = np.interp(np.arange(n_frames), np.flatnonzero(ok), h[ok])
        try:
            keys = swing_key_frames(h, fps)
        except CycleDetectionError:
            continue
        return np.interp(np.arange(n_frames), keys, key_phases)
    return None


def root_guess(skel: Skeleton, terms: Sequence, frame: int = 0) -> NDArray:
    """Root position at ``frame`` from the first term that can say (see
    :meth:`~eigenmotion.tracking.protocol.Locates.locate`); the origin otherwise."""
    for term in terms:
        if isinstance(term, Locates):
            guess = term.locate(skel, frame)
            if guess is not None:
                return guess
    return np.zeros(3)
