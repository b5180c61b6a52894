"""Tracking: observation terms, priors, the LM solver and the sliding-window tracker."""

from .lm import LMOptions, LMResult, levenberg_marquardt
from .terms import Joint3DTerm, JointProjectionTerm
from .window import Tracker, TrackerOptions, TrackResult

__all__ = [
    "Joint3DTerm",
    "JointProjectionTerm",
    "LMOptions",
    "LMResult",
    "TrackResult",
    "Tracker",
    "TrackerOptions",
    "levenberg_marquardt",
]
