"""Key postures, cycles and time normalisation of raw motions."""

from .contact import CONTACT_POINTS, foot_contact
from .gait import Cycle, CycleDetectionError, detect_cycles, foot_separation
from .golf import detect_swing, hand_height, swing_key_frames
from .warp import continuous_rotvecs, resample_angles, warp_times

__all__ = [
    "CONTACT_POINTS",
    "Cycle",
    "CycleDetectionError",
    "continuous_rotvecs",
    "detect_cycles",
    "detect_swing",
    "foot_contact",
    "foot_separation",
    "hand_height",
    "resample_angles",
    "swing_key_frames",
    "warp_times",
]
