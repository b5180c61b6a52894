"""Foreground masks by background subtraction (the paper's "simple background subtraction").

Per pixel, the colour distance between a frame and the image of the empty background is
compared with the frame's own noise level (a robust spread of that distance over the image,
most of which is background), the mask is cleaned by a morphological opening and closing,
holes are filled, and only the components large enough to be a person are kept. Masks stay
noisy where the person's colours match the background's; the silhouette term expects that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage


@dataclass(frozen=True)
class MaskOptions:
    """Background subtraction.

    Attributes
    ----------
    threshold : a pixel is foreground when its colour distance exceeds this many noise levels
    min_distance : ... and at least this distance (grey levels, 0-255)
    open_px : radius of the opening that removes specks (px)
    close_px : radius of the closing that bridges thin gaps (px)
    min_area : components smaller than this fraction of the largest one are dropped
    """

    threshold: float = 4.0
    min_distance: float = 12.0
    open_px: int = 1
    close_px: int = 2
    min_area: float = 0.1


def _disk(radius: int) -> NDArray:
    r = np.arange(-radius, radius + 1)
    return (r[:, None] ** 2 + r[None, :] ** 2) <= radius**2


def masks_from_background(frames: NDArray, background: NDArray, options: MaskOptions = MaskOptions()) -> NDArray:
    """(T, H, W) bool foreground masks of ``frames`` (T, H, W, C) or (T, H, W) against the
    empty ``background`` (H, W, C) or (H, W), both 0-255."""
    f = np.asarray(frames)
    bg = np.asarray(background)
    if f.ndim not in (3, 4) or f.shape[1:] != bg.shape:
        raise ValueError(f"background {bg.shape} does not match the frames {f.shape[1:]} (H, W[, C])")
    out = np.zeros(f.shape[:3], bool)
    bgf = bg.astype(np.float32)
    for t in range(len(f)):
        diff = f[t].astype(np.float32) - bgf
        dist = np.sqrt((diff**2).sum(-1)) if diff.ndim == 3 else np.abs(diff)
        med = float(np.median(dist))
        spread = 1.4826 * float(np.median(np.abs(dist - med)))
        fg = dist > max(med + options.threshold * spread, options.min_distance)
        if options.open_px:
            fg = ndimage.binary_opening(fg, _disk(options.open_px))
        if options.close_px:
            fg = ndimage.binary_closing(fg, _disk(options.close_px))
        fg = ndimage.binary_fill_holes(fg)
        labels, n = ndimage.label(fg)
        if n > 1:
            sizes = ndimage.sum(fg, labels, np.arange(1, n + 1))
            keep = np.flatnonzero(sizes >= options.min_area * sizes.max()) + 1
            fg = np.isin(labels, keep)
        out[t] = fg
    return out
