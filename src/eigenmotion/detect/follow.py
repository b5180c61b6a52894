"""Following one person: reject a detection that jumps implausibly far from the last accepted one.

A single-person detector returns whoever it finds; when the person is lost for a frame it may
lock onto someone else (or onto a poster, a reflection). A detection is accepted when its
landmarks stay close to those of the last accepted detection: the median landmark displacement
must be below ``max_jump`` body sizes plus ``max_speed`` body sizes per elapsed second, and the
body's size must not change by more than a factor ``max_scale``. The body size is the larger
side of the landmarks' bounding box. After ``reacquire_after`` seconds without an accepted
detection, the next detection is accepted afresh (the person may really be somewhere else).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class FollowOptions:
    max_jump: float = 0.2  # body sizes, between consecutive accepted frames
    max_speed: float = 3.0  # body sizes per second, added for the time since the last accepted frame
    max_scale: float = 1.5  # factor by which the body's size may change
    reacquire_after: float = 1.0  # seconds without an accepted detection after which anyone is taken

    def __post_init__(self) -> None:
        if self.max_jump < 0 or self.max_speed < 0 or self.max_scale < 1 or self.reacquire_after < 0:
            raise ValueError("follow options: max_jump, max_speed and reacquire_after must be >= 0, max_scale >= 1")


def body_size(points: NDArray, used: NDArray) -> float:
    """Larger side of the bounding box of the used points (pixels)."""
    p = points[used]
    if len(p) < 2:
        return 0.0
    return float(np.max(np.ptp(p, axis=0)))


class PersonFollower:
    """Decides, frame by frame, whether a detection is the person followed so far.

    ``offer(t, points, confidence)`` with pixel points (N, 2) and confidences (N,) (a landmark
    with confidence 0 is not used) returns True when the detection is accepted.
    """

    def __init__(self, fps: float, options: FollowOptions | None = None):
        if not fps > 0:
            raise ValueError(f"frame rate must be positive, got {fps}")
        self.fps = float(fps)
        self.options = options or FollowOptions()
        self._last: tuple[int, NDArray, NDArray, float] | None = None  # frame, points, used, size

    def reset(self) -> None:
        self._last = None

    def offer(self, t: int, points: NDArray, confidence: NDArray) -> bool:
        points = np.asarray(points, dtype=float)
        used = (np.asarray(confidence, dtype=float) > 0) & np.isfinite(points).all(axis=1)
        size = body_size(points, used)
        if size <= 0:
            return False
        o = self.options
        if self._last is not None:
            t0, p0, used0, size0 = self._last
            elapsed = (t - t0) / self.fps
            if elapsed <= o.reacquire_after:
                both = used & used0
                if both.sum() >= 2:
                    shift = float(np.median(np.linalg.norm(points[both] - p0[both], axis=1)))
                else:  # no landmarks in common: compare the bodies' centres
                    shift = float(np.linalg.norm(points[used].mean(0) - p0[used0].mean(0)))
                allowed = size0 * (o.max_jump + o.max_speed * elapsed)
                if shift > allowed or not (1 / o.max_scale <= size / size0 <= o.max_scale):
                    return False
        self._last = (t, points, used, size)
        return True
