"""Tracking: observation terms, priors, the LM solver, the sliding-window tracker and the
whole-sequence refinement."""

from .lm import LMOptions, LMResult, levenberg_marquardt
from .refine import BodyFit, RefineOptions, fit_global, refine
from .terms import Joint3DTerm, JointProjectionTerm
from .trust import CALIBRATION, OutsideModel, TrustThresholds, outside_model
from .window import Tracker, TrackerOptions, TrackResult

__all__ = [
    "CALIBRATION",
    "BodyFit",
    "Joint3DTerm",
    "JointProjectionTerm",
    "LMOptions",
    "LMResult",
    "OutsideModel",
    "RefineOptions",
    "TrackResult",
    "Tracker",
    "TrackerOptions",
    "TrustThresholds",
    "fit_global",
    "levenberg_marquardt",
    "outside_model",
    "refine",
]
