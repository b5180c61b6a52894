"""Correspondences between consecutive frames by normalised cross-correlation (section 5.3).

For each sample pixel of frame t, the patch around it is compared with every patch of frame
t+1 within a search radius; the best normalised cross-correlation (NCC) wins and is refined
to sub-pixel by a parabola through its neighbours in each direction. A match is kept when its
NCC is high, the patch has texture (a flat patch matches anywhere), and the peak is distinct
(the second-best peak outside the winner's neighbourhood is lower by a margin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray


@dataclass(frozen=True)
class MatchOptions:
    """Patch matching.

    Attributes
    ----------
    half : patch half-size (px): patches are (2 half + 1)^2
    search : search radius (px) about the pixel's own position
    min_ncc : lowest normalised cross-correlation of a kept match
    min_std : lowest grey-level standard deviation of a patch worth matching (0-255)
    margin : the winner's NCC must beat the best peak away from it by this much
    """

    half: int = 5
    search: int = 12
    min_ncc: float = 0.8
    min_std: float = 4.0
    margin: float = 0.02


def grey(image: NDArray) -> NDArray:
    """float32 grey levels (H, W) of an RGB (H, W, 3) or grey (H, W) image."""
    a = np.asarray(image, np.float32)
    return a @ np.array([0.299, 0.587, 0.114], np.float32) if a.ndim == 3 else a


@njit(cache=True)
def _match(a, b, pts, half, search, min_std, out, score, second):  # pragma: no cover - compiled
    h, w = a.shape
    n = pts.shape[0]
    side = 2 * half + 1
    area = side * side
    grid = 2 * search + 1
    ncc = np.empty((grid, grid))
    for i in range(n):
        x0 = int(pts[i, 0])
        y0 = int(pts[i, 1])
        out[i, 0] = np.nan
        out[i, 1] = np.nan
        score[i] = -1.0
        second[i] = -1.0
        if x0 - half < 0 or y0 - half < 0 or x0 + half >= w or y0 + half >= h:
            continue
        mean_a = 0.0
        for dy in range(-half, half + 1):
            for dx in range(-half, half + 1):
                mean_a += a[y0 + dy, x0 + dx]
        mean_a /= area
        var_a = 0.0
        for dy in range(-half, half + 1):
            for dx in range(-half, half + 1):
                d = a[y0 + dy, x0 + dx] - mean_a
                var_a += d * d
        if np.sqrt(var_a / area) < min_std:
            continue
        best = -2.0
        bi = -1
        bj = -1
        for sj in range(grid):
            for si in range(grid):
                ncc[sj, si] = -2.0
                xc = x0 + si - search
                yc = y0 + sj - search
                if xc - half < 0 or yc - half < 0 or xc + half >= w or yc + half >= h:
                    continue
                mean_b = 0.0
                for dy in range(-half, half + 1):
                    for dx in range(-half, half + 1):
                        mean_b += b[yc + dy, xc + dx]
                mean_b /= area
                cov = 0.0
                var_b = 0.0
                for dy in range(-half, half + 1):
                    for dx in range(-half, half + 1):
                        da = a[y0 + dy, x0 + dx] - mean_a
                        db = b[yc + dy, xc + dx] - mean_b
                        cov += da * db
                        var_b += db * db
                if var_b <= 0.0:
                    continue
                v = cov / np.sqrt(var_a * var_b)
                ncc[sj, si] = v
                if v > best:
                    best = v
                    bi = si
                    bj = sj
        if bi < 0:
            continue
        # the best peak away from the winner (outside its 5x5 neighbourhood)
        other = -2.0
        for sj in range(grid):
            for si in range(grid):
                if abs(si - bi) <= 2 and abs(sj - bj) <= 2:
                    continue
                if ncc[sj, si] > other:
                    other = ncc[sj, si]
        # sub-pixel: a parabola through the peak and its neighbours, per direction
        fx = 0.0
        fy = 0.0
        if 0 < bi < grid - 1 and ncc[bj, bi - 1] > -2.0 and ncc[bj, bi + 1] > -2.0:
            den = ncc[bj, bi - 1] - 2.0 * best + ncc[bj, bi + 1]
            if den < 0.0:
                fx = 0.5 * (ncc[bj, bi - 1] - ncc[bj, bi + 1]) / den
        if 0 < bj < grid - 1 and ncc[bj - 1, bi] > -2.0 and ncc[bj + 1, bi] > -2.0:
            den = ncc[bj - 1, bi] - 2.0 * best + ncc[bj + 1, bi]
            if den < 0.0:
                fy = 0.5 * (ncc[bj - 1, bi] - ncc[bj + 1, bi]) / den
        out[i, 0] = pts[i, 0] + (bi - search) + fx
        out[i, 1] = pts[i, 1] + (bj - search) + fy
        score[i] = best
        second[i] = other


def match_patches(
    frame_a: NDArray, frame_b: NDArray, pixels: NDArray, options: MatchOptions = MatchOptions()
) -> tuple[NDArray, NDArray]:
    """Where the patches about ``pixels`` (n, 2) (x, y; patch centres at integer pixels) of
    ``frame_a`` are in ``frame_b``: positions (n, 2) (NaN where no match is kept) and their NCC
    (n,)."""
    a, b = grey(frame_a), grey(frame_b)
    if a.shape != b.shape:
        raise ValueError(f"frames of different sizes: {a.shape} and {b.shape}")
    pts = np.ascontiguousarray(np.floor(np.asarray(pixels, float).reshape(-1, 2)))
    out = np.empty((len(pts), 2))
    score = np.empty(len(pts))
    second = np.empty(len(pts))
    _match(
        np.ascontiguousarray(a, np.float64),
        np.ascontiguousarray(b, np.float64),
        pts,
        options.half,
        options.search,
        float(options.min_std),
        out,
        score,
        second,
    )
    keep = (score >= options.min_ncc) & (score - second >= options.margin)
    out[~keep] = np.nan
    return out, np.where(keep, score, np.nan)
