"""What is read off images before tracking: foreground masks (background subtraction)."""

from .masks import MaskOptions, masks_from_background

__all__ = ["MaskOptions", "masks_from_background"]
