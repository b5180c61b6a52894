"""Foreground silhouettes (section 5.2): lines of sight through the mask must meet the body, and
the body must project inside the mask.

Two residuals per frame, both over the body's ellipsoids (:class:`~eigenmotion.body.BodyVolume`):

- ``O^fg`` (the paper's): for foreground pixels sampled from the mask, 0 when the pixel's line
  of sight meets the body, otherwise its distance (metres) from the nearest ellipsoid
  (:mod:`eigenmotion.body.sight`), capped at ``max_distance`` so that a blob of mask that is
  not the person pulls no harder than that;
- ``O^bg`` (not in the paper; what users of silhouette fitting expect): points fixed on every
  ellipsoid's surface project into the image; one falling on background costs its distance
  (pixels) to the nearest foreground pixel (a distance transform of the mask, bilinearly
  interpolated). Every point of the body projects inside a silhouette of the whole body, so
  the far side's points belong there as much as the near side's.

A frame whose mask is empty or covers the whole image carries no silhouette (unobserved).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt

from ...body import BodyVolume
from ...body.sight import line_distance_jacobian, line_distances
from ...cameras import Camera
from ...kinematics import PosedBody
from ...shape import stature
from ...skeleton import Skeleton
from .silhouette_kernel import silhouette_kernel

RIM_POINTS = 8  # surface points around each ellipsoid's long axis (at mid-length), plus its two ends


def _rim(volume: BodyVolume) -> NDArray:
    """(K, RIM_POINTS + 2, 3) unit-sphere points of every ellipsoid: a ring about its long
    (first) axis and the axis's two ends."""
    a = 2 * np.pi * np.arange(RIM_POINTS) / RIM_POINTS
    ring = np.column_stack([np.zeros(RIM_POINTS), np.cos(a), np.sin(a)])
    ends = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    return np.broadcast_to(np.concatenate([ring, ends]), (volume.n_parts, RIM_POINTS + 2, 3))


OUTSIDE_MARGIN_PX = 96  # the distance outside the mask is computed this far around its box


@dataclass(frozen=True, eq=False)
class MaskData:
    """Foreground masks prepared once for any camera: sampled foreground pixels and the
    distance (px) outside each mask, computed within ``OUTSIDE_MARGIN_PX`` of the mask's box
    (beyond it, the distance at the box's edge: a body that far off is pulled back by the lines
    of sight).

    Attributes
    ----------
    masks : (T, H, W) bool, True on the person
    samples : foreground pixels sampled per frame
    seed : the samples' seed
    """

    masks: NDArray
    samples: int = 120
    seed: int = 0
    _pixels: NDArray = field(init=False, repr=False)  # (T, S, 2) the sampled pixels' centres
    _pixel_ok: NDArray = field(init=False, repr=False)  # (T, S)
    _outside: NDArray = field(init=False, repr=False)  # (T, H, W) float32
    _frame_ok: NDArray = field(init=False, repr=False)  # (T,) the mask is neither empty nor full

    def __post_init__(self) -> None:
        masks = np.asarray(self.masks)
        if masks.ndim != 3:
            raise ValueError(f"masks must have shape (T, H, W), got {masks.shape}")
        if masks.dtype != bool:
            if not np.issubdtype(masks.dtype, np.number) or not np.all(np.isin(masks, (0, 1))):
                raise ValueError("masks must be boolean (or 0 / 1)")
            masks = masks.astype(bool)
        n, h, w = masks.shape
        rng = np.random.default_rng(self.seed)
        pixels = np.zeros((n, self.samples, 2))
        pixel_ok = np.zeros((n, self.samples), bool)
        outside = np.zeros((n, h, w), np.float32)
        area = masks.reshape(n, -1).sum(1)
        frame_ok = (area > 0) & (area < h * w)
        for t in np.flatnonzero(frame_ok):
            vs, us = np.nonzero(masks[t])
            pick = rng.choice(len(us), size=min(self.samples, len(us)), replace=False)
            pixels[t, : len(pick)] = np.column_stack([us[pick] + 0.5, vs[pick] + 0.5])
            pixel_ok[t, : len(pick)] = True
            y0, y1 = max(vs.min() - OUTSIDE_MARGIN_PX, 0), min(vs.max() + OUTSIDE_MARGIN_PX + 1, h)
            x0, x1 = max(us.min() - OUTSIDE_MARGIN_PX, 0), min(us.max() + OUTSIDE_MARGIN_PX + 1, w)
            box = distance_transform_edt(~masks[t, y0:y1, x0:x1])
            outside[t] = box.max()
            outside[t, y0:y1, x0:x1] = box
        for name, value in (
            ("masks", masks),
            ("_pixels", pixels),
            ("_pixel_ok", pixel_ok),
            ("_outside", outside),
            ("_frame_ok", frame_ok),
        ):
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def n_frames(self) -> int:
        return len(self.masks)

    def subset(self, frames: NDArray) -> MaskData:
        """The same data for some frames (no recomputation)."""
        out = object.__new__(MaskData)
        for name in ("samples", "seed"):
            object.__setattr__(out, name, getattr(self, name))
        for name in ("masks", "_pixels", "_pixel_ok", "_outside", "_frame_ok"):
            object.__setattr__(out, name, getattr(self, name)[frames])
        return out


@dataclass(frozen=True, eq=False)
class SilhouetteTerm:
    """Foreground masks seen by one camera.

    Attributes
    ----------
    camera : Camera (its image size must be the masks')
    masks : (T, H, W) bool, True on the person — or their :class:`MaskData`, prepared once for
        several cameras or terms
    volume : the body's ellipsoids
    samples : foreground pixels sampled per frame for the lines of sight (when ``masks`` are
        not prepared yet)
    weight : inverse variance of a line of sight's distance (1 / m^2)
    weight_outside : inverse variance of a body point's distance outside the mask (1 / px^2;
        0: the paper's one-directional term)
    max_distance : cap of a line of sight's distance (m)
    seed : the pixel samples' seed (when ``masks`` are not prepared yet)
    """

    camera: Camera
    masks: NDArray | MaskData
    volume: BodyVolume
    samples: int = 120
    weight: float = 2.5e3
    weight_outside: float = 0.05
    max_distance: float = 0.3
    seed: int = 0
    data: MaskData = field(init=False, repr=False)
    _rays: NDArray = field(init=False, repr=False)  # (T, S, 3) unit directions of the samples
    _ray_ok: NDArray = field(init=False, repr=False)  # (T, S)
    _rim_points: NDArray = field(init=False, repr=False)  # (K, R, 3) surface points in each ellipsoid's axes

    def __post_init__(self) -> None:
        data = self.masks if isinstance(self.masks, MaskData) else MaskData(self.masks, self.samples, self.seed)
        cam = self.camera
        h, w = data.masks.shape[1:]
        if (h, w) != (cam.height, cam.width):
            raise ValueError(f"masks are {w} x {h} px but the camera's image is {cam.width} x {cam.height}")
        s = data._pixels.shape[1]
        r = cam.world_rays(data._pixels)
        fine = np.isfinite(r).all(-1)  # pixels beyond the lens model's fold have no line of sight
        rays = np.where(fine[..., None], r, 0.0)
        ray_ok = data._pixel_ok & fine
        rim = np.ascontiguousarray(_rim(self.volume) * self.volume.radii[:, None, :])
        for name, value in (("_rays", rays), ("_ray_ok", ray_ok), ("_rim_points", rim)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "samples", s)

    @property
    def _outside(self) -> NDArray:
        return self.data._outside

    @property
    def _frame_ok(self) -> NDArray:
        return self.data._frame_ok

    # ---------------------------------------------------------------- ObservationTerm
    @property
    def n_frames(self) -> int:
        return self.data.n_frames

    @property
    def n_rim(self) -> int:
        return self.volume.n_parts * (RIM_POINTS + 2)

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        if self.camera.distorted:
            return self.residuals_reference(frames, body)
        placed = self.volume.place(body)
        f = len(frames)
        want = body.jacobian is not None
        r = np.empty((f, self.samples + self.n_rim))
        jac = np.empty((f, r.shape[1], body.n_parameters)) if want else np.empty((1, 1, 1))
        zeros5, zeros4 = np.zeros((1, 1, 1, 1, 1)), np.zeros((1, 1, 1, 1))
        cam = self.camera
        silhouette_kernel(
            placed.centres,
            placed.axes,
            self.volume.radii,
            placed.d_centres if want else zeros4,
            placed.d_axes if want else zeros5,
            cam.center_world,
            np.ascontiguousarray(self._rays[frames]),
            np.ascontiguousarray(self._ray_ok[frames]),
            self._rim_points,
            cam.K,
            cam.R_cam_world,
            cam.t_cam_world,
            self._outside,  # every frame's (no copy), indexed in the kernel
            np.ascontiguousarray(frames, dtype=np.int64),
            np.ascontiguousarray(self._frame_ok[frames]),
            float(np.sqrt(self.weight)),
            float(np.sqrt(self.weight_outside)),
            float(self.max_distance),
            want,
            r,
            jac,
        )
        return r, (jac if want else None)

    def residuals_reference(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        """The residuals by array operations (any camera; the compiled path's reference)."""
        placed = self.volume.place(body)
        f = len(frames)
        origins = np.broadcast_to(self.camera.center_world, (f, self.samples, 3))
        rays = self._rays[frames]
        dist = line_distances(placed, origins, rays)  # (f, S, K)
        part = np.argmin(dist, axis=-1)
        ok = self._ray_ok[frames]
        sw = np.sqrt(self.weight)
        want = body.jacobian is not None
        if want:
            d, jd = line_distance_jacobian(placed, origins, rays, part)
        else:
            d, jd = np.take_along_axis(dist, part[..., None], -1)[..., 0], None
        capped = d > self.max_distance
        r_los = np.where(ok, np.minimum(d, self.max_distance), 0.0) * sw
        # body points outside the mask
        unit = self._rim_points  # (K, R, 3) in each ellipsoid's axes
        pts = placed.centres[:, :, None] + np.einsum("fkac,krc->fkra", placed.axes, unit)
        uv, duv, _ = self.camera.project_with_jacobian(pts.reshape(f, -1, 3), jacobian=want)
        val, grad = _bilinear(self._outside, np.asarray(frames), uv)
        so = np.sqrt(self.weight_outside) * self._frame_ok[frames][:, None]
        r_out = val * so
        r = np.concatenate([r_los, r_out], axis=1)
        if not want:
            return r, None
        assert jd is not None and placed.d_centres is not None and placed.d_axes is not None
        j_los = np.where((ok & ~capped)[..., None], jd, 0.0) * sw
        dx = placed.d_centres[:, :, None] + np.einsum("fkacp,krc->fkrap", placed.d_axes, unit)
        dx = dx.reshape(f, -1, 3, dx.shape[-1])
        j_out = np.einsum("fnc,fnca,fnap->fnp", grad, duv, dx) * so[..., None]
        return r, np.concatenate([j_los, j_out], axis=1)

    def observed(self, frames: NDArray) -> NDArray:
        rim = np.repeat(self._frame_ok[frames][:, None], self.n_rim, axis=1)
        return np.concatenate([self._ray_ok[frames], rim & (self.weight_outside > 0)], axis=1)

    def subset(self, frames: NDArray) -> SilhouetteTerm:
        return replace(self, masks=self.data.subset(frames))

    # ---------------------------------------------------------------- capabilities
    @property
    def cameras(self) -> tuple[Camera, ...]:
        return (self.camera,)

    @property
    def known_noise(self) -> bool:
        """The residuals are 0 wherever the body explains the mask: their RMS is no noise level."""
        return True

    def locate(self, skeleton: Skeleton, frame: int) -> NDArray | None:
        """The root at the middle of the mask's vertical extent (a standing person's pelvis is
        near half its height), at the depth where the body's stature spans that extent."""
        if not self._frame_ok[frame]:
            return None
        vs, us = np.nonzero(self.data.masks[frame])
        extent = float(vs.max() - vs.min() + 1)
        cam = self.camera
        depth = cam.K[1, 1] * stature(skeleton) / extent
        centre = np.array([np.median(us) + 0.5, 0.5 * (vs.min() + vs.max() + 1)])
        ray = cam.world_rays(centre)
        along = depth / float(ray @ cam.R_cam_world[2])  # the ray's length to that depth
        return cam.center_world + along * ray


def _bilinear(images: NDArray, frames: NDArray, uv: NDArray) -> tuple[NDArray, NDArray]:
    """Values (F, n) and gradients (F, n, 2) (d / d u, d / d v) of ``images[frames]`` ((T, H, W),
    read in place) at pixel positions uv (F, n, 2) (pixel centres at integer + 0.5), clamped."""
    _, h, w = images.shape
    x = np.clip(uv[..., 0] - 0.5, 0.0, w - 1.000001)
    y = np.clip(uv[..., 1] - 0.5, 0.0, h - 1.000001)
    inside_u = (uv[..., 0] - 0.5 > 0) & (uv[..., 0] - 0.5 < w - 1)
    inside_v = (uv[..., 1] - 0.5 > 0) & (uv[..., 1] - 0.5 < h - 1)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    ax, ay = x - x0, y - y0
    t = frames[:, None]
    i00, i01 = images[t, y0, x0], images[t, y0, x0 + 1]
    i10, i11 = images[t, y0 + 1, x0], images[t, y0 + 1, x0 + 1]
    top = i00 + ax * (i01 - i00)
    bottom = i10 + ax * (i11 - i10)
    val = top + ay * (bottom - top)
    du = ((1 - ay) * (i01 - i00) + ay * (i11 - i10)) * inside_u
    dv = (bottom - top) * inside_v
    return val, np.stack([du, dv], axis=-1)
