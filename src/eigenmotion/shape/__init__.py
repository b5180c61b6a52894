"""Body proportions: a prior learned from real people, and per-sequence estimation against it
(see :class:`eigenmotion.tracking.refine.BodyFit`); the camera's pose from the person it sees
when only its intrinsics are known."""

from .prior import (
    MAX_STATURE_M,
    MIN_STATURE_M,
    STATURE_ALLOWANCE_M,
    BodyPrior,
    at_stature,
    check_height,
    stature,
    stature_gradient,
    with_offsets,
)

__all__ = [
    "MAX_STATURE_M",
    "MIN_STATURE_M",
    "STATURE_ALLOWANCE_M",
    "BodyPrior",
    "at_stature",
    "check_height",
    "stature",
    "stature_gradient",
    "with_offsets",
]
