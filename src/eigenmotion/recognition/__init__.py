"""Recognition of identity and activity from style coefficients (section 6.3)."""

from .nearest import StyleClassifier, leave_one_trial_out

__all__ = ["StyleClassifier", "leave_one_trial_out"]
