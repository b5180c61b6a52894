"""Foot contact: when a foot point rests on the floor.

A point (ankle or toe) is in contact while it is both slow and low: its speed (positions
smoothed over 50 ms) is under ``max_speed`` and its height is within ``max_height`` of its
own low level in the trial (the 5th percentile of its heights, so that the floor's level in
the capture and the point's height above the sole do not matter). The motion model keeps, per
phase, the fraction of training motions in contact; tracking uses it as a prior that a planted
foot does not slide.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from ..motion import Motion
from ..retarget.families import landmark

CONTACT_POINTS = ("l_ankle", "l_toe", "r_ankle", "r_toe")


def foot_contact(motion: Motion, max_speed: float = 0.35, max_height: float = 0.05, smooth_s: float = 0.05) -> NDArray:
    """(T, 4) booleans: each of :data:`CONTACT_POINTS` on the floor, frame by frame."""
    sk = motion.skeleton
    idx = [sk.index(landmark(sk, name)) for name in CONTACT_POINTS]
    pos = motion.positions()[:, idx]
    pos = uniform_filter1d(pos, max(1, round(motion.fps * smooth_s)), axis=0, mode="nearest")
    if len(pos) < 2:
        return np.zeros((len(pos), len(idx)), bool)
    speed = np.linalg.norm(np.gradient(pos, axis=0), axis=-1) * motion.fps
    height = pos[..., 1]
    low = np.percentile(height, 5, axis=0)
    return (speed < max_speed) & (height - low < max_height)
