"""Recognition of identity and activity from style coefficients (section 6.3), per sequence
or frame by frame through transitions."""

from .nearest import StyleClassifier, leave_one_trial_out
from .segments import Segment, frame_labels, label_distances, segment_labels

__all__ = ["Segment", "StyleClassifier", "frame_labels", "label_distances", "leave_one_trial_out", "segment_labels"]
