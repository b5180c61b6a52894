"""Points seen by several calibrated cameras: undistorted rays, linear triangulation, reprojection.

Triangulation is the linear (DLT) solution in each camera's undistorted normalised image
coordinates, each view's two rows weighted by its weight (a detector's confidence): the
homogeneous least-squares point of ``w (x P3 - P1) X = 0``, ``w (y P3 - P2) X = 0`` over the
views, P = [R | t]. It is what the multi-view term reads the person's 3D joints with before
tracking (the cues and the start search); the tracker itself fits the pixels.

Examples
--------
>>> import numpy as np
>>> from eigenmotion.cameras import Camera
>>> cams = [Camera.look_at([4, 1, 0], [0, 1, 0], 800), Camera.look_at([0, 1, 4], [0, 1, 0], 800)]
>>> x = np.array([[0.1, 1.2, -0.3]])
>>> uv = np.stack([c.project(x) for c in cams])        # (C, N, 2)
>>> bool(np.allclose(triangulate(cams, uv), x))
True
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .cameras import Camera


def triangulate(
    cameras: Sequence[Camera], points: NDArray, weights: NDArray | None = None, min_views: int = 2
) -> NDArray:
    """World points (..., 3) seen at pixels ``points`` (C, ..., 2) by the C ``cameras``.

    ``weights`` (C, ...) weight each view (0 or NaN pixels: not seen); a point seen by fewer than
    ``min_views`` cameras, or whose solution lies at infinity, is NaN.
    """
    pts = np.asarray(points, float)
    if pts.ndim < 2 or pts.shape[0] != len(cameras) or pts.shape[-1] != 2:
        raise ValueError(f"points must have shape ({len(cameras)}, ..., 2), got {pts.shape}")
    batch = pts.shape[1:-1]
    flat = pts.reshape(len(cameras), -1, 2)
    w = np.ones(flat.shape[:2]) if weights is None else np.asarray(weights, float).reshape(len(cameras), -1)
    seen = np.isfinite(flat).all(-1) & np.isfinite(w) & (w > 0)
    rows = np.zeros((flat.shape[1], 2 * len(cameras), 4))
    xys = []
    for c, cam in enumerate(cameras):  # pixels beyond the lens model's fold have no ray: not seen
        xys.append(cam.undistort(np.where(seen[c][:, None], flat[c], 0.0)))
        seen[c] &= np.isfinite(xys[-1]).all(-1)
    w = np.where(seen, w, 0.0)
    for c, cam in enumerate(cameras):
        xy = np.where(seen[c][:, None], xys[c], 0.0)
        p = np.concatenate([cam.R_cam_world, cam.t_cam_world[:, None]], axis=1)  # (3, 4)
        rows[:, 2 * c] = w[c][:, None] * (xy[:, :1] * p[2] - p[0])
        rows[:, 2 * c + 1] = w[c][:, None] * (xy[:, 1:] * p[2] - p[1])
    # the rows' scale differs between points (weights); normalise it away for the SVD
    scale = np.linalg.norm(rows, axis=(1, 2), keepdims=True)
    _, _, vt = np.linalg.svd(rows / np.maximum(scale, 1e-300))
    h = vt[:, -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        out = h[:, :3] / h[:, 3:]
    bad = (seen.sum(0) < min_views) | (np.abs(h[:, 3]) < 1e-12) | ~np.isfinite(out).all(-1)
    out[bad] = np.nan
    return out.reshape(*batch, 3)


def reprojection_errors(cameras: Sequence[Camera], world: NDArray, points: NDArray) -> NDArray:
    """Pixel distances (C, ...) between the projections of ``world`` (..., 3) and the observed
    ``points`` (C, ..., 2); NaN where either is missing."""
    return np.stack(
        [np.linalg.norm(c.project(world) - p, axis=-1) for c, p in zip(cameras, np.asarray(points), strict=True)]
    )
