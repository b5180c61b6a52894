"""Image files: 8-bit PNG written and read through Pillow (the optional ``viz`` extra, which
matplotlib needs anyway): RGB frames and grey masks, losslessly, so that what a test or a user
reads back is exactly what was rendered."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError

PNG_LEVEL = 1  # zlib effort: noisy frames barely compress further, and level 1 is several times faster


def _image() -> ModuleType:
    try:
        from PIL import Image
    except ImportError as exc:
        raise RuntimeError("writing PNG images needs Pillow: pip install 'eigenmotion[viz]'") from exc
    return Image


def write_png(path: str | Path, image: NDArray) -> Path:
    """Write ``image`` as an 8-bit PNG: (H, W, 3) uint8 RGB, (H, W) uint8 grey, or (H, W) bool
    (a mask: 0 and 255)."""
    a = np.asarray(image)
    if a.dtype == bool:
        a = a.astype(np.uint8) * np.uint8(255)
    if a.dtype != np.uint8 or not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] == 3)):
        raise ValueError(f"write_png takes (H, W, 3) or (H, W) uint8 (or a bool mask), got {a.dtype} {a.shape}")
    path = Path(path)
    _image().fromarray(np.ascontiguousarray(a)).save(path, format="PNG", compress_level=PNG_LEVEL)  # RGB or L
    return path


def read_png(path: str | Path) -> NDArray:
    """An image file's pixels as uint8: (H, W, 3) RGB, or (H, W) for a grey image."""
    image_module = _image()
    try:
        with image_module.open(path) as im:
            im.load()
            grey = im.mode in ("L", "1", "I;16", "I")
            return np.asarray(im.convert("L" if grey else "RGB"))
    except (OSError, SyntaxError) as exc:
        raise MotionFileError(f"not a readable image ({exc})", path) from exc
