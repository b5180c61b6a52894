"""eigenmotion: temporal motion models for monocular and multiview 3D human body tracking.

Motion capture in (:func:`load_motion`), low-dimensional motion models learned from it,
and trackers that fit them to images by deterministic optimisation.
"""

from __future__ import annotations

from .errors import MotionFileError
from .io import load_motion, write_bvh
from .motion import Motion
from .skeleton import Skeleton

__version__ = "0.1.0"
__all__ = ["Motion", "MotionFileError", "Skeleton", "__version__", "load_motion", "write_bvh"]
