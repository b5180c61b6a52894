"""Tracking: observation terms, priors, the LM solver, the sliding-window tracker and the
whole-sequence refinement."""

from .lm import LMOptions, LMResult, levenberg_marquardt
from .refine import BodyFit, RefineOptions, fit_global, refine
from .terms import Joint3DTerm, JointProjectionTerm
from .window import Tracker, TrackerOptions, TrackResult

__all__ = [
    "BodyFit",
    "Joint3DTerm",
    "JointProjectionTerm",
    "LMOptions",
    "LMResult",
    "RefineOptions",
    "TrackResult",
    "Tracker",
    "TrackerOptions",
    "fit_global",
    "levenberg_marquardt",
    "refine",
]
