"""Following one person: reject a detection that jumps implausibly far from the last accepted one.

A single-person detector returns whoever it finds; when the person is lost for a frame it may
lock onto someone else (or onto a poster, a reflection). A detection is accepted when its
landmarks stay close to those of the last accepted detection: the median landmark displacement
must be below ``max_jump`` body sizes plus ``max_speed`` body sizes per elapsed second, and the
body's size must not change by more than a factor ``max_scale``. The body size is the larger
side of the landmarks' bounding box. After ``reacquire_after`` seconds without an accepted
detection, the next detection is accepted afresh (the person may really be somewhere else).
A detection whose left and right labels are flipped (the person's back taken for the front)
is recognised by its mirrored labels fitting the last detection far better, and swapped back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class FollowOptions:
    """When a detection is taken for the person followed (see the module notes)."""

    max_jump: float = 0.2  # body sizes, between consecutive accepted frames
    max_speed: float = 3.0  # body sizes per second, added for the time since the last accepted frame
    max_scale: float = 1.5  # factor by which the body's size may change
    reacquire_after: float = 1.0  # seconds without an accepted detection after which anyone is taken
    unswap: bool = True  # exchange left and right back when a detection's sides flip

    def __post_init__(self) -> None:
        if self.max_jump < 0 or self.max_speed < 0 or self.max_scale < 1 or self.reacquire_after < 0:
            raise ValueError("follow options: max_jump, max_speed and reacquire_after must be >= 0, max_scale >= 1")


def body_size(points: NDArray, used: NDArray) -> float:
    """Larger side of the bounding box of the used points (pixels)."""
    p = points[used]
    if len(p) < 2:
        return 0.0
    return float(np.max(np.ptp(p, axis=0)))


# MediaPipe Pose's landmarks with left and right exchanged (nose 0 stays; eyes, ears, mouth, limbs, feet swap)
MEDIAPIPE_MIRROR: tuple[int, ...] = (
    0,
    4,
    5,
    6,
    1,
    2,
    3,
    8,
    7,
    10,
    9,
    12,
    11,
    14,
    13,
    16,
    15,
    18,
    17,
    20,
    19,
    22,
    21,
    24,
    23,
    26,
    25,
    28,
    27,
    30,
    29,
    32,
    31,
)


@dataclass(frozen=True)
class Decision:
    """What the follower made of a detection: accepted or not, and whether its left and right
    labels were exchanged back (a detector that flips a person's sides for a frame or two)."""

    accepted: bool
    swapped: bool = False

    def __bool__(self) -> bool:
        return self.accepted


class PersonFollower:
    """Decides, frame by frame, whether a detection is the person followed so far.

    ``offer(t, points, confidence)`` with pixel points (N, 2) and confidences (N,) (a landmark
    with confidence 0 is not used) returns a :class:`Decision`. With ``mirror`` (the
    permutation that exchanges left and right landmarks), a detection whose mirrored labels
    lie much closer to the last accepted detection than its own (less than half the
    displacement) is taken as a left/right flip and accepted mirrored when ``unswap`` is set:
    a person does not turn round between two frames, a single-image detector often mistakes
    their back for their front.
    """

    def __init__(self, fps: float, options: FollowOptions | None = None, mirror: tuple[int, ...] | None = None):
        if not fps > 0:
            raise ValueError(f"frame rate must be positive, got {fps}")
        self.fps = float(fps)
        self.options = options or FollowOptions()
        self.mirror = None if mirror is None else np.asarray(mirror, dtype=int)
        self._last: tuple[int, NDArray, NDArray, float] | None = None  # frame, points, used, size

    def reset(self) -> None:
        self._last = None

    def _shift(self, points: NDArray, used: NDArray) -> float:
        assert self._last is not None
        _, p0, used0, _ = self._last
        both = used & used0
        if both.sum() >= 2:
            return float(np.median(np.linalg.norm(points[both] - p0[both], axis=1)))
        return float(np.linalg.norm(points[used].mean(0) - p0[used0].mean(0)))  # nothing in common: the centres

    def offer(self, t: int, points: NDArray, confidence: NDArray) -> Decision:
        points = np.asarray(points, dtype=float)
        used = (np.asarray(confidence, dtype=float) > 0) & np.isfinite(points).all(axis=1)
        size = body_size(points, used)
        if size <= 0:
            return Decision(False)
        o = self.options
        swapped = False
        if self._last is not None and (t - self._last[0]) / self.fps <= o.reacquire_after:
            t0, _, _, size0 = self._last
            elapsed = (t - t0) / self.fps
            shift = self._shift(points, used)
            if o.unswap and self.mirror is not None and len(self.mirror) == len(points):
                shift_m = self._shift(points[self.mirror], used[self.mirror])
                if shift_m < 0.5 * shift:
                    points, used, shift, swapped = points[self.mirror], used[self.mirror], shift_m, True
            allowed = size0 * (o.max_jump + o.max_speed * elapsed)
            if shift > allowed or not (1 / o.max_scale <= size / size0 <= o.max_scale):
                return Decision(False)
        self._last = (t, points, used, size)
        return Decision(True, swapped)
