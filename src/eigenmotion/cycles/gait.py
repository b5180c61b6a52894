"""Gait cycles of walks and runs, from the fore-aft separation of the feet.

The key posture that starts a cycle is the *left foot furthest ahead* of the right one
(about left heel strike); the *right foot furthest ahead* is the mid-cycle key posture.
The separation is measured along the direction of travel, so floor height, heading and
skeleton family do not matter.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d
from scipy.signal import find_peaks

from ..motion import Motion
from ..retarget.families import landmark


@dataclass(frozen=True)
class Cycle:
    """Frames of one cycle's key postures and the phase of each.

    ``keys[0]`` starts the cycle and ``keys[-1]`` ends it. A gait cycle that starts with the
    right foot ahead has ``phases = (0.5, 1.0, 1.5)``: the same cycle, seen half a period later.
    """

    keys: tuple[int, ...]
    phases: tuple[float, ...] = ()

    @property
    def start(self) -> int:
        return self.keys[0]

    @property
    def end(self) -> int:
        return self.keys[-1]


class CycleDetectionError(ValueError):
    """A trial in which no usable cycle (or key-posture set) was found."""


def foot_separation(motion: Motion) -> NDArray:
    """(left - right) ankle offset along the smoothed horizontal direction of travel, metres.

    Works on the canonical skeleton and on every supported family (through its landmarks).
    """
    pos = motion.positions()
    sk = motion.skeleton
    li, ri, pi = (sk.index(landmark(sk, n)) for n in ("l_ankle", "r_ankle", "pelvis"))
    window = max(3, round(motion.fps * 0.5))
    vel = np.gradient(uniform_filter1d(pos[:, pi], window, axis=0, mode="nearest"), axis=0)
    vel[:, 1] = 0.0
    speed = np.linalg.norm(vel, axis=1, keepdims=True)
    if np.median(speed) * motion.fps < 0.2:
        raise CycleDetectionError("the subject hardly travels (< 0.2 m/s); not an overground walk or run")
    fwd = vel / np.maximum(speed, 1e-9)
    return ((pos[:, li] - pos[:, ri]) * fwd).sum(1)


def detect_cycles(motion: Motion, min_period_s: float = 0.45, max_period_s: float = 2.5) -> list[Cycle]:
    """Complete gait cycles (left-ahead to left-ahead with a right-ahead between).

    Raises
    ------
    CycleDetectionError
        When no complete cycle is found.
    """
    sep = uniform_filter1d(foot_separation(motion), max(1, int(motion.fps * 0.05)), mode="nearest")
    span = float(np.ptp(sep))
    if span < 0.1:
        raise CycleDetectionError(f"the feet hardly alternate (fore-aft range {span:.2f} m)")
    dist = max(1, int(min_period_s * motion.fps / 2))
    lefts, _ = find_peaks(sep, distance=dist, prominence=0.3 * span)
    rights, _ = find_peaks(-sep, distance=dist, prominence=0.3 * span)

    def complete(starts, middles, phases):
        out = []
        for a, b in itertools.pairwise(starts):
            mids = middles[(middles > a) & (middles < b)]
            if len(mids) == 1 and min_period_s <= (b - a) / motion.fps <= max_period_s:
                out.append(Cycle((int(a), int(mids[0]), int(b)), phases))
        return out

    cycles = complete(lefts, rights, (0.0, 0.5, 1.0))
    if not cycles:  # short trials (runs): a right-to-right cycle is the same cycle, shifted
        cycles = complete(rights, lefts, (0.5, 1.0, 1.5))
    if not cycles:
        raise CycleDetectionError(
            f"no complete gait cycle ({len(lefts)} left and {len(rights)} right foot-forward postures found)"
        )
    return cycles
