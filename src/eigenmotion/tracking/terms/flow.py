"""Optical-flow correspondences (section 5.3): points of the body at frame t - 1, matched into
frame t, must project where they were matched.

For frame t, the body as estimated at t - 1 is cast into the camera: pixels on a grid over its
projection whose lines of sight meet it give surface points (their unit-sphere coordinates on
the ellipsoid hit, which stay with the body as it moves); each pixel's patch is matched into
frame t by normalised cross-correlation (:func:`eigenmotion.images.flow.match_patches`). The
residual is the projection at frame t of that surface point minus the matched pixel, in
pixels, under a Huber loss: patches that straddle the silhouette (part background) or land on
the other leg give outliers, which the loss and the match checks keep small.

The data of frame t depend on the estimate at t - 1, which is why the term offers
:class:`~eigenmotion.tracking.protocol.UsesEstimate`: the window and the refinement call
:meth:`FlowTerm.at_estimate` with the estimate they hold, and use the per-frame term it returns
(:class:`FlowCorrespondences`). Frame 0 has nothing before it (unobserved).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ...body import BodyVolume
from ...cameras import Camera
from ...images.flow import MatchOptions, grey, match_patches
from ...kinematics import PosedBody


@dataclass(frozen=True, eq=False)
class FlowCorrespondences:
    """Surface points matched into frames (the term :meth:`FlowTerm.at_estimate` returns).

    Attributes
    ----------
    camera, volume : as the flow term's
    frames : (F,) the frames it holds, in the sequence's numbering
    parts : (F, S) int, the ellipsoid of each point
    sphere : (F, S, 3) its unit-sphere coordinates on that ellipsoid
    target : (F, S, 2) where it was matched in the frame, px (0 where none)
    valid : (F, S) bool, a match was kept
    weight : inverse variance of a residual, 1 / px^2
    huber_px : Huber threshold, px
    """

    camera: Camera
    volume: BodyVolume
    frames: NDArray
    parts: NDArray
    sphere: NDArray
    target: NDArray
    valid: NDArray
    weight: float
    huber_px: float | None

    @property
    def n_frames(self) -> int:
        return int(self.frames.max()) + 1 if len(self.frames) else 0

    def _rows(self, frames: NDArray) -> NDArray:
        pos = np.searchsorted(self.frames, frames)
        if np.any(pos >= len(self.frames)) or np.any(self.frames[np.minimum(pos, len(self.frames) - 1)] != frames):
            raise ValueError("flow correspondences asked about frames they were not made for")
        return pos

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        rows = self._rows(np.asarray(frames))
        placed = self.volume.place(body)
        want = body.jacobian is not None
        x, jx = placed.points_at(self.parts[rows], self.sphere[rows])
        uv, duv, _ = self.camera.project_with_jacobian(x, jacobian=want)
        e = np.where(self.valid[rows][..., None], uv - self.target[rows], 0.0)
        sw = np.sqrt(self.weight) * self.valid[rows][..., None]
        if self.huber_px is not None:
            norm = np.linalg.norm(e, axis=-1, keepdims=True)
            sw = sw * np.sqrt(np.minimum(1.0, self.huber_px / np.maximum(norm, 1e-12)))
        r = (e * sw).reshape(len(rows), -1)
        if not want:
            return r, None
        assert jx is not None
        j = np.einsum("fnca,fnap->fncp", duv, jx) * sw[..., None]
        return r, j.reshape(len(rows), r.shape[1], -1)

    def observed(self, frames: NDArray) -> NDArray:
        return np.repeat(self.valid[self._rows(np.asarray(frames))], 2, axis=1)

    def subset(self, frames: NDArray) -> FlowCorrespondences:
        rows = self._rows(np.asarray(frames))
        return replace(
            self,
            frames=np.arange(len(rows)),
            parts=self.parts[rows],
            sphere=self.sphere[rows],
            target=self.target[rows],
            valid=self.valid[rows],
        )

    @property
    def cameras(self) -> tuple[Camera, ...]:
        return (self.camera,)


@dataclass(frozen=True, eq=False)
class FlowTerm:
    """Optical flow seen by one camera: the frames themselves.

    Attributes
    ----------
    camera : Camera (its image size must be the frames')
    images : (T, H, W, 3) or (T, H, W) frames, 0-255
    volume : the body's ellipsoids
    samples : surface points matched per frame
    weight : inverse variance of a matched point's residual (1 / px^2); low, because a hundred
        correspondences a frame, made from an estimate, must not outweigh the direct cues
    huber_px : Huber threshold of a residual (px; None: plain least squares)
    match : the patch matcher's settings
    """

    camera: Camera
    images: NDArray
    volume: BodyVolume
    samples: int = 100
    weight: float = 0.05
    huber_px: float | None = 2.0
    match: MatchOptions = field(default_factory=MatchOptions)
    _grey: NDArray = field(init=False, repr=False)  # (T, H, W) uint8

    def __post_init__(self) -> None:
        img = np.asarray(self.images)
        cam = self.camera
        if img.ndim not in (3, 4) or img.shape[1:3] != (cam.height, cam.width):
            raise ValueError(
                f"frames must be (T, {cam.height}, {cam.width}[, 3]) for the camera's {cam.width} x {cam.height} "
                f"image, got {img.shape}"
            )
        g = np.stack([np.clip(grey(f), 0, 255).astype(np.uint8) for f in img]) if len(img) else np.zeros(img.shape[:3])
        g.flags.writeable = False
        object.__setattr__(self, "_grey", g)

    @property
    def n_frames(self) -> int:
        return len(self._grey)

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        """Without an estimate there are no correspondences: zeros, unobserved (the window and
        the refinement ask :meth:`at_estimate` instead)."""
        r = np.zeros((len(frames), 2 * self.samples))
        return r, (np.zeros(r.shape + (body.n_parameters,)) if body.jacobian is not None else None)

    def observed(self, frames: NDArray) -> NDArray:
        return np.zeros((len(frames), 2 * self.samples), bool)

    def subset(self, frames: NDArray) -> FlowTerm:
        return replace(self, images=self._grey[frames])

    @property
    def cameras(self) -> tuple[Camera, ...]:
        return (self.camera,)

    def at_estimate(self, frames: NDArray, previous: PosedBody) -> FlowCorrespondences:
        frames = np.asarray(frames)
        s = self.samples
        parts = np.zeros((len(frames), s), np.int64)
        sphere = np.zeros((len(frames), s, 3))
        target = np.zeros((len(frames), s, 2))
        valid = np.zeros((len(frames), s), bool)
        placed = self.volume.place(previous)
        cam = self.camera
        for i, t in enumerate(frames):
            if t <= 0 or t >= self.n_frames:
                continue
            pix = self._candidates(placed.centres[i], placed.volume.radii.max(1))
            if not len(pix):
                continue
            rays = cam.world_rays(pix + 0.5)
            one = type(placed)(placed.volume, placed.centres[i : i + 1], placed.axes[i : i + 1])
            depth, part = one.ray_hits(cam.center_world[None, None], rays[None])
            hit = np.flatnonzero(np.isfinite(depth[0]))
            if not len(hit):
                continue
            hit = hit[np.linspace(0, len(hit) - 1, min(s, len(hit))).astype(int)]
            found, _ = match_patches(self._grey[t - 1], self._grey[t], pix[hit], self.match)
            ok = np.isfinite(found[:, 0])
            n = len(hit)
            points = cam.center_world + depth[0, hit, None] * rays[hit]
            parts[i, :n] = part[0, hit]
            sphere[i, :n] = one.sphere_coordinates(points[None], part[0, hit][None])[0]
            target[i, :n] = np.where(ok[:, None], found + 0.5, 0.0)  # patch centres at pixel centres
            valid[i, :n] = ok
        return FlowCorrespondences(cam, self.volume, frames, parts, sphere, target, valid, self.weight, self.huber_px)

    def _candidates(self, centres: NDArray, reach: NDArray) -> NDArray:
        """Integer pixels (n, 2) on a grid over the projected body's box, about 6 samples' worth."""
        cam = self.camera
        uv = cam.project(centres)
        depth = cam.to_camera(centres)[:, 2]
        ok = depth > 0.05
        if not ok.any():
            return np.zeros((0, 2))
        r_px = reach[ok] * cam.K[0, 0] / depth[ok]
        lo = np.maximum(np.floor((uv[ok] - r_px[:, None]).min(0)), 0)
        hi = np.minimum(np.ceil((uv[ok] + r_px[:, None]).max(0)), [cam.width - 1, cam.height - 1])
        if np.any(hi <= lo):
            return np.zeros((0, 2))
        step = max(1.0, float(np.sqrt((hi - lo).prod() / (6.0 * self.samples))))
        xs, ys = np.arange(lo[0], hi[0] + 1, step), np.arange(lo[1], hi[1] + 1, step)
        return np.stack(np.meshgrid(np.floor(xs), np.floor(ys)), -1).reshape(-1, 2)
