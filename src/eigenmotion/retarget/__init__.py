"""The canonical body model and retargeting of any supported skeleton family onto it."""

from .canonical import CANONICAL_JOINTS, canonical_skeleton, mirror_motion
from .families import FAMILY_MAPS, detect_family
from .fit import RetargetResult, fit_pose_batch, retarget, source_points

__all__ = [
    "CANONICAL_JOINTS",
    "FAMILY_MAPS",
    "RetargetResult",
    "canonical_skeleton",
    "detect_family",
    "fit_pose_batch",
    "mirror_motion",
    "retarget",
    "source_points",
]
