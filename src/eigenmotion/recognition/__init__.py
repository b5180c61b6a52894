"""Recognition of identity and activity from style coefficients (section 6.3), per sequence
or frame by frame through transitions."""

from .nearest import (
    UNKNOWN,
    Prediction,
    RejectCalibration,
    StyleClassifier,
    calibrate_reject,
    calibrate_styles,
    leave_one_trial_out,
)
from .segments import Segment, frame_labels, label_distances, segment_labels

__all__ = [
    "UNKNOWN",
    "Prediction",
    "RejectCalibration",
    "Segment",
    "StyleClassifier",
    "calibrate_reject",
    "calibrate_styles",
    "frame_labels",
    "label_distances",
    "leave_one_trial_out",
    "segment_labels",
]
