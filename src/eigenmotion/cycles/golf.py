"""Key postures of a golf swing from the hand trajectory.

Beginning of upswing, end of upswing (top of the backswing: hands highest before impact),
ball hit (hands lowest between the top and the finish) and end of downswing (the finish:
hands highest after impact). The swing starts where the hands, going back from the top,
first come within 5 % of their address height.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d
from scipy.signal import find_peaks

from ..motion import Motion
from ..retarget.families import landmark
from .gait import Cycle, CycleDetectionError


def hand_height(motion: Motion) -> NDArray:
    """Mean wrist height above the pelvis, smoothed (any supported skeleton family)."""
    pos = motion.positions()
    sk = motion.skeleton
    idx = [sk.index(landmark(sk, h)) for h in ("l_wrist", "r_wrist")]
    up = pos[:, idx, 1].mean(1) - pos[:, sk.index(landmark(sk, "pelvis")), 1]
    return uniform_filter1d(up, max(1, int(motion.fps * 0.03)), mode="nearest")


def swing_key_frames(h: NDArray, fps: float) -> tuple[int, int, int, int]:
    """The four key postures from a hand-height signal (any unit, up positive).

    Raises
    ------
    CycleDetectionError
        When the hands do not rise, fall and rise again as in a full swing.
    """
    h = np.asarray(h, float)
    span = float(np.ptp(h))
    if span <= 0:
        raise CycleDetectionError("the hands do not move")
    # a finish held until the end of the file is still a peak: close the signal with a low value
    padded = np.append(h, h.min())
    peaks, props = find_peaks(padded, prominence=0.25 * span, distance=max(1, int(0.3 * fps)))
    peaks = np.minimum(peaks, len(h) - 1)
    if len(peaks) < 2:
        raise CycleDetectionError("fewer than two hand-height peaks (top of backswing, finish)")
    # top and finish: the two most prominent peaks, in time order
    best = np.sort(peaks[np.argsort(props["prominences"])[-2:]])
    top, finish = int(best[0]), int(best[1])
    # the finish is where the hands first get within 2 % of their final height
    after = h[top:]
    hit_rel = int(np.argmin(after[: finish - top + 1]))
    reach = np.flatnonzero(after[hit_rel:] >= h[finish] - 0.02 * span)
    finish = top + hit_rel + int(reach[0]) if len(reach) else finish
    hit = top + int(np.argmin(h[top : finish + 1]))
    address = float(h[: top + 1].min())
    threshold = address + 0.05 * (h[top] - address)
    begin = top
    while begin > 0 and h[begin] > threshold:
        begin -= 1
    if not (begin < top < hit < finish):
        raise CycleDetectionError(f"key postures out of order: {begin}, {top}, {hit}, {finish}")
    return begin, top, hit, finish


def detect_swing(motion: Motion) -> Cycle:
    """The four key postures of the (first) full swing in ``motion``.

    Raises
    ------
    CycleDetectionError
        When the hands do not rise, fall and rise again as in a full swing.
    """
    h = hand_height(motion)
    span = float(np.ptp(h))
    if span < 0.3:
        raise CycleDetectionError(f"the hands move only {span:.2f} m up and down; not a full swing")
    return Cycle(swing_key_frames(h, motion.fps))
