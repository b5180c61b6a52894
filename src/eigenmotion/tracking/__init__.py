"""Tracking: the observation-term protocol and its terms, the priors, the LM solver, the
sliding-window tracker and the whole-sequence refinement."""

from .energy import WindowEnergy
from .layout import WindowLayout, frame_state_jacobian
from .lm import LMOptions, LMResult, levenberg_marquardt
from .options import RefineOptions, TrackerOptions
from .priors import LinearPrior, PriorWeights, WindowPrior, cadence, window_prior
from .protocol import (
    CompiledWindow,
    JointObservations,
    KnownNoise,
    Locates,
    ObservationTerm,
    ProjectionArrays,
    SeenByCameras,
    UsesEstimate,
)
from .refine import BodyFit, fit_global, refine
from .terms import Joint3DTerm, JointProjectionTerm, MultiViewJointTerm
from .trust import CALIBRATION, OutsideModel, TrustThresholds, outside_model
from .window import Tracker, TrackResult

__all__ = [
    "CALIBRATION",
    "BodyFit",
    "CompiledWindow",
    "Joint3DTerm",
    "JointObservations",
    "JointProjectionTerm",
    "KnownNoise",
    "LMOptions",
    "LMResult",
    "LinearPrior",
    "Locates",
    "MultiViewJointTerm",
    "ObservationTerm",
    "OutsideModel",
    "PriorWeights",
    "ProjectionArrays",
    "RefineOptions",
    "SeenByCameras",
    "TrackResult",
    "Tracker",
    "TrackerOptions",
    "TrustThresholds",
    "UsesEstimate",
    "WindowEnergy",
    "WindowLayout",
    "WindowPrior",
    "cadence",
    "fit_global",
    "frame_state_jacobian",
    "levenberg_marquardt",
    "outside_model",
    "refine",
    "window_prior",
]
