"""Rays from a camera's pixels cast against the body's ellipsoids: depth, part and the hit in
the part's own frame, per pixel.

The compiled kernel (:func:`cast`) visits, for each ellipsoid, only the pixels that can see it:
the ellipsoid's silhouette is bounded in the undistorted image plane by its two pairs of
tangent planes through the camera centre (a closed form), and the image is cut into tiles of
``TILE`` x ``TILE`` pixels whose rays' ranges in that plane are known once per camera, so that
a lens's distortion (which bends the pixel grid in that plane) needs no special case. Its twin
:func:`cast_reference` casts every pixel's ray against every ellipsoid with
:meth:`eigenmotion.body.PlacedVolume.ray_hits` in plain numpy; tests hold them equal.

Pixel ``(row j, column i)`` is centred at image coordinates ``u = i, v = j`` (OpenCV's
convention, as :meth:`eigenmotion.cameras.Camera.project` uses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..body import PlacedVolume
from ..cameras import Camera

TILE = 8  # pixels per side of the tiles whose rays' ranges bound the pixels an ellipsoid is tested on
NEAR = 1e-6  # metres: an ellipsoid not entirely beyond this depth gets no bounding box (every tile is tested)
BOX_PAD = 1e-9  # normalised units added around a silhouette's box, against rounding at grazing rays


@dataclass(frozen=True, eq=False)
class CameraRays:
    """Every pixel's ray of one camera, in its frame, scaled to depth 1.

    Attributes
    ----------
    camera : the camera
    xy : (H, W, 2) undistorted normalised coordinates ``(x / z, y / z)`` of each pixel's
        centre; NaN where the distortion cannot be inverted (the pixel sees nothing)
    tile_lo, tile_hi : (H / TILE, W / TILE, 2) (rounded up) the smallest and largest ``xy`` of
        each tile's pixels (+inf / -inf for a tile without rays)
    """

    camera: Camera
    xy: NDArray
    tile_lo: NDArray
    tile_hi: NDArray

    @classmethod
    def of(cls, camera: Camera) -> CameraRays:
        h, w = camera.height, camera.width
        jj, ii = np.mgrid[0:h, 0:w]
        xy = np.ascontiguousarray(camera.undistort(np.stack([ii, jj], -1).astype(float)))
        ty, tx = -(-h // TILE), -(-w // TILE)
        padded = np.full((ty * TILE, tx * TILE, 2), np.nan)
        padded[:h, :w] = xy
        tiles = padded.reshape(ty, TILE, tx, TILE, 2).transpose(0, 2, 1, 3, 4).reshape(ty, tx, TILE * TILE, 2)
        lo = np.where(np.isnan(tiles), np.inf, tiles).min(axis=2)
        hi = np.where(np.isnan(tiles), -np.inf, tiles).max(axis=2)
        return cls(camera, xy, np.ascontiguousarray(lo), np.ascontiguousarray(hi))

    def world_directions(self, pixels: NDArray) -> NDArray:
        """Unit directions (n, 3) in the world of the rays through integer pixels (n, 2) ``(i, j)``."""
        xy = self.xy[pixels[:, 1], pixels[:, 0]]
        d = np.column_stack([xy, np.ones(len(xy))])
        return (d / np.linalg.norm(d, axis=1, keepdims=True)) @ self.camera.R_cam_world


@dataclass(frozen=True, eq=False)
class RayCast:
    """What the rays of F frames hit.

    Attributes
    ----------
    depth : (F, H, W) float32, metres along the camera's z axis; inf where the ray misses
    labels : (F, H, W) int16, the part hit (index into the volume's parts), -1 where none
    local : (F, H, W, 3) float32, the hit point in the part's own frame: metres along the
        ellipsoid's axes from its centre (0 where none)
    """

    depth: NDArray
    labels: NDArray
    local: NDArray

    @property
    def masks(self) -> NDArray:
        """(F, H, W) bool: the body's silhouette."""
        return self.labels >= 0


def in_camera(placed: PlacedVolume, camera: Camera) -> tuple[NDArray, NDArray]:
    """The placed ellipsoids' centres (F, K, 3) and axes (F, K, 3, 3) in the camera's frame."""
    r, t = camera.R_cam_world, camera.t_cam_world
    return placed.centres @ r.T + t, np.einsum("ab,fkbc->fkac", r, placed.axes)


def silhouette_boxes(centres: NDArray, axes: NDArray, radii: NDArray) -> NDArray:
    """Bounds ``(x_min, x_max, y_min, y_max)`` (F, K, 4) in the undistorted normalised image
    plane of each ellipsoid seen from the origin (camera frame): the tangent planes through
    the origin that contain the lines x/z = u are the roots of
    ``(c_x - u c_z)^2 = n^T S n`` with n = (1, 0, -u) and S = A diag(r^2) A^T (likewise for
    y/z). An ellipsoid reaching within ``NEAR`` of the camera's plane gets an unbounded box,
    one wholly behind it an empty one."""
    s = np.einsum("fkai,ki,fkbi->fkab", axes, radii**2, axes)
    cz = centres[..., 2]
    reach = np.sqrt(s[..., 2, 2])
    alpha = cz**2 - s[..., 2, 2]
    out = np.empty(centres.shape[:2] + (4,))
    for c in range(2):
        beta = centres[..., c] * cz - s[..., c, 2]
        gamma = centres[..., c] ** 2 - s[..., c, c]
        with np.errstate(invalid="ignore", divide="ignore"):
            root = np.sqrt(np.maximum(beta**2 - alpha * gamma, 0.0))
            out[..., 2 * c] = (beta - root) / alpha - BOX_PAD
            out[..., 2 * c + 1] = (beta + root) / alpha + BOX_PAD
    straddles = cz - reach <= NEAR
    out[straddles] = [-np.inf, np.inf, -np.inf, np.inf]
    out[cz + reach <= 0] = [np.inf, -np.inf, np.inf, -np.inf]
    return out


@njit(cache=True)
def _cast(xy, tile_lo, tile_hi, centres, axes, radii, boxes, depth, labels, local):  # pragma: no cover - compiled
    n_frames, n_parts = centres.shape[0], centres.shape[1]
    height, width = xy.shape[0], xy.shape[1]
    n_ty, n_tx = tile_lo.shape[0], tile_lo.shape[1]
    m = np.empty((3, 3))
    mc = np.empty(3)
    for f in range(n_frames):
        for k in range(n_parts):
            x0, x1, y0, y1 = boxes[f, k, 0], boxes[f, k, 1], boxes[f, k, 2], boxes[f, k, 3]
            if not (x0 <= x1 and y0 <= y1):
                continue
            # unit-sphere coordinates of a point p of the camera frame: y = M (p - c), M = D^-1 A^T
            for a in range(3):
                for b in range(3):
                    m[a, b] = axes[f, k, b, a] / radii[k, a]
            for a in range(3):
                mc[a] = m[a, 0] * centres[f, k, 0] + m[a, 1] * centres[f, k, 1] + m[a, 2] * centres[f, k, 2]
            cc = mc[0] * mc[0] + mc[1] * mc[1] + mc[2] * mc[2] - 1.0
            for ty in range(n_ty):
                for tx in range(n_tx):
                    if (
                        tile_hi[ty, tx, 0] < x0
                        or tile_lo[ty, tx, 0] > x1
                        or tile_hi[ty, tx, 1] < y0
                        or tile_lo[ty, tx, 1] > y1
                    ):
                        continue
                    for j in range(ty * TILE, min(height, ty * TILE + TILE)):
                        for i in range(tx * TILE, min(width, tx * TILE + TILE)):
                            u = xy[j, i, 0]
                            v = xy[j, i, 1]
                            if not (u >= x0 and u <= x1 and v >= y0 and v <= y1):  # NaN rays fail too
                                continue
                            # the ray s (u, v, 1): |s M d - M c|^2 = 1 -> a s^2 - 2 b s + cc = 0
                            d0 = m[0, 0] * u + m[0, 1] * v + m[0, 2]
                            d1 = m[1, 0] * u + m[1, 1] * v + m[1, 2]
                            d2 = m[2, 0] * u + m[2, 1] * v + m[2, 2]
                            qa = d0 * d0 + d1 * d1 + d2 * d2
                            qb = d0 * mc[0] + d1 * mc[1] + d2 * mc[2]
                            disc = qb * qb - qa * cc
                            if disc < 0.0:
                                continue
                            s = (qb - np.sqrt(disc)) / qa
                            if s <= 0.0 or s >= depth[f, j, i]:
                                continue
                            depth[f, j, i] = s
                            labels[f, j, i] = k
                            local[f, j, i, 0] = radii[k, 0] * (s * d0 - mc[0])
                            local[f, j, i, 1] = radii[k, 1] * (s * d1 - mc[1])
                            local[f, j, i, 2] = radii[k, 2] * (s * d2 - mc[2])


def cast(placed: PlacedVolume, rays: CameraRays) -> RayCast:
    """The first hit of every pixel's ray in each of the F frames of ``placed`` (compiled)."""
    centres, axes = in_camera(placed, rays.camera)
    radii = np.asarray(placed.volume.radii, float)
    boxes = silhouette_boxes(centres, axes, radii)
    n = len(centres)
    h, w = rays.xy.shape[:2]
    depth = np.full((n, h, w), np.inf)
    labels = np.full((n, h, w), -1, np.int16)
    local = np.zeros((n, h, w, 3), np.float32)
    _cast(rays.xy, rays.tile_lo, rays.tile_hi, centres, axes, radii, boxes, depth, labels, local)
    return RayCast(depth.astype(np.float32), labels, local)


def cast_pixels_reference(placed: PlacedVolume, rays: CameraRays, pixels: NDArray) -> RayCast:
    """:func:`cast`'s twin at integer pixels (n, 2) ``(i, j)``, in plain numpy: every ray
    against every ellipsoid (:meth:`~eigenmotion.body.PlacedVolume.ray_hits`). Fields are
    (F, n), (F, n) and (F, n, 3)."""
    pixels = np.asarray(pixels, np.int64)
    n_frames = len(placed.centres)
    ok = np.all(np.isfinite(rays.xy[pixels[:, 1], pixels[:, 0]]), axis=1)
    dirs = np.broadcast_to(rays.camera.R_cam_world[2], (len(pixels), 3)).copy()  # rays that see nothing: any
    dirs[ok] = rays.world_directions(pixels[ok])
    origins = np.broadcast_to(rays.camera.center_world, (n_frames, len(pixels), 3))
    along, part = placed.ray_hits(origins, np.broadcast_to(dirs, (n_frames, len(pixels), 3)))
    along[:, ~ok], part[:, ~ok] = np.inf, -1
    hit = part >= 0
    k = np.where(hit, part, 0)
    point = origins + np.where(hit, along, 0.0)[..., None] * dirs
    centre = np.take_along_axis(placed.centres, k[..., None], 1)
    axes = np.take_along_axis(placed.axes, k[..., None, None], 1)
    local = np.einsum("fnac,fna->fnc", axes, np.where(hit[..., None], point - centre, 0.0))
    # depth along the camera's z: the unit ray's z component is 1 / |(x/z, y/z, 1)|
    z_per_metre = (dirs @ rays.camera.R_cam_world.T)[:, 2]
    depth = np.where(hit, along * z_per_metre, np.inf)
    return RayCast(depth.astype(np.float32), part.astype(np.int16), local.astype(np.float32))


def cast_reference(placed: PlacedVolume, rays: CameraRays, rows: int = 40) -> RayCast:
    """:func:`cast`'s twin over the whole image, ``rows`` image rows at a time."""
    h, w = rays.xy.shape[:2]
    parts = []
    for j0 in range(0, h, rows):
        jj, ii = np.mgrid[j0 : min(h, j0 + rows), 0:w]
        parts.append(cast_pixels_reference(placed, rays, np.column_stack([ii.ravel(), jj.ravel()])))
    n = len(placed.centres)
    return RayCast(
        np.concatenate([p.depth for p in parts], 1).reshape(n, h, w),
        np.concatenate([p.labels for p in parts], 1).reshape(n, h, w),
        np.concatenate([p.local for p in parts], 1).reshape(n, h, w, 3),
    )
