"""Rendering a motion through a camera: frames, silhouettes, depth, part labels and the true
joints, chunk by chunk.

A long sequence is rendered a few frames at a time (:meth:`Renderer.frames` yields
:class:`RenderedFrames` chunks; a 640x480 frame with its truth is about 2 MB), so it never has
to fit in memory; :func:`render_sequence` joins the chunks for a short one. The sensor noise
of frame t is drawn from its own stream of the seed, so a frame is the same whatever the
chunk size.

To render what the synthetic protocol's tracker sees of a mocap file::

    from eigenmotion.evaluation.protocol import synthetic_sequence
    seq = synthetic_sequence("07_01.amc", every=4)
    out = render_sequence(seq.truth_canonical, seq.camera)
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from ..body import BodyVolume
from ..cameras import Camera
from ..kinematics import PosedBody, pose_body
from ..motion import Motion
from ..retarget import CANONICAL_JOINTS
from .appearance import background, body_albedo, lambert
from .raycast import CameraRays, cast, in_camera


@dataclass(frozen=True)
class RenderOptions:
    """How the frames look.

    Parameters
    ----------
    noise : float
        Standard deviation of the Gaussian sensor noise, in grey levels of 0-255 (>= 0).
    blur : float
        Standard deviation of a Gaussian blur of the image, in pixels (>= 0; 0: sharp).
    seed : int
        Chooses the background, the body's colours and textures, and the noise.
    ambient : float
        The shading's floor in [0, 1]: the brightness of a surface facing away from the light.
    shapes : int
        Shapes in the background's clutter.
    """

    noise: float = 2.0
    blur: float = 0.0
    seed: int = 0
    ambient: float = 0.35
    shapes: int = 40

    def __post_init__(self) -> None:
        if not (np.isfinite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise must be >= 0, got {self.noise}")
        if not (np.isfinite(self.blur) and self.blur >= 0):
            raise ValueError(f"blur must be >= 0, got {self.blur}")
        if not 0 <= self.ambient <= 1:
            raise ValueError(f"ambient must be in [0, 1], got {self.ambient}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if self.shapes < 0:
            raise ValueError(f"shapes must be >= 0, got {self.shapes}")


@dataclass(frozen=True, eq=False)
class RenderedFrames:
    """T rendered frames, from frame ``first`` of the sequence on.

    Attributes
    ----------
    first : index of the first frame in the sequence
    images : (T, H, W, 3) uint8 RGB
    masks : (T, H, W) bool, the body's silhouette
    depth : (T, H, W) float32, metres along the camera's z axis, inf off the body
    labels : (T, H, W) int16, the part seen (index into the volume's parts), -1 off the body
    joints3d : (T, J, 3) world joint positions of the rendered body, metres
    joints2d : (T, J, 2) their pixels (with the camera's distortion)
    """

    first: int
    images: NDArray
    masks: NDArray
    depth: NDArray
    labels: NDArray
    joints3d: NDArray
    joints2d: NDArray

    def __len__(self) -> int:
        return len(self.images)

    @classmethod
    def join(cls, chunks: list[RenderedFrames]) -> RenderedFrames:
        """Consecutive chunks as one."""
        if not chunks:
            raise ValueError("no frames to join")
        fields = ("images", "masks", "depth", "labels", "joints3d", "joints2d")
        return cls(chunks[0].first, *(np.concatenate([getattr(c, f) for c in chunks]) for f in fields))


class Renderer:
    """One camera, one body volume, one look: the pixels' rays and the background are built
    once, then frames are rendered from posed bodies.

    Parameters
    ----------
    camera : Camera
    volume : BodyVolume
        The body's ellipsoids (:meth:`eigenmotion.body.BodyVolume.from_skeleton`).
    options : RenderOptions
    """

    def __init__(self, camera: Camera, volume: BodyVolume, options: RenderOptions | None = None) -> None:
        self.camera = camera
        self.volume = volume
        self.options = options or RenderOptions()
        self.rays = CameraRays.of(camera)
        up = camera.R_cam_world @ np.array([0.0, 1.0, 0.0])
        towards = up + np.array([0.0, 0.0, -1.0])  # from above the camera, 45 degrees up
        self.light = towards / np.linalg.norm(towards)

    @cached_property
    def _sharp_plate(self) -> NDArray:
        """(H, W, 3) float32 in [0, 1]: the empty scene before the blur."""
        opts = self.options
        return background(self.camera.width, self.camera.height, opts.seed, opts.shapes).astype(np.float32)

    @property
    def background_image(self) -> NDArray:
        """(H, W, 3) uint8: the empty scene as the camera sees it, blurred as the frames are,
        without sensor noise (a clean plate for background subtraction)."""
        return _quantised(_blurred(self._sharp_plate, self.options.blur))

    def render(self, body: PosedBody, first: int = 0) -> RenderedFrames:
        """The frames of ``body`` (F posed frames), numbered from ``first`` in the sequence."""
        placed = self.volume.place(body)
        hits = cast(placed, self.rays)
        n, h, w = hits.labels.shape
        flat = np.flatnonzero(hits.labels.ravel() >= 0)
        parts = hits.labels.ravel()[flat].astype(np.int64)
        local = hits.local.reshape(-1, 3)[flat].astype(np.float64)
        frame = flat // (h * w)
        _, axes = in_camera(placed, self.camera)
        # the ellipsoid's outward normal: grad |D^-1 A^T (x - c)|^2 ~ A D^-2 (local)
        normals = np.einsum("nab,nb->na", axes[frame, parts], local / self.volume.radii[parts] ** 2)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        colour = body_albedo(parts, local, self.options.seed, self.volume.n_parts)
        colour *= lambert(normals, self.light, self.options.ambient)[:, None]
        bounds = np.searchsorted(frame, np.arange(n + 1))  # each frame's run of body pixels
        images = np.empty((n, h, w, 3), np.uint8)
        sd = np.float32(self.options.noise / 255.0)
        for f in range(n):
            image = self._sharp_plate.copy()
            run = slice(bounds[f], bounds[f + 1])
            image.reshape(-1, 3)[flat[run] - f * h * w] = colour[run]
            image = _blurred(image, self.options.blur)
            if sd > 0:
                noise = np.random.default_rng([self.options.seed, 1, first + f]).standard_normal(
                    image.shape, np.float32
                )
                image += noise * sd
            images[f] = _quantised(image)
        return RenderedFrames(
            first, images, hits.masks, hits.depth, hits.labels, body.positions, self.camera.project(body.positions)
        )

    def frames(self, motion: Motion, chunk: int = 16) -> Iterator[RenderedFrames]:
        """The frames of ``motion`` (on the skeleton the volume was built for), ``chunk`` at a time."""
        if chunk < 1:
            raise ValueError(f"chunk must be >= 1, got {chunk}")
        for start in range(0, len(motion), chunk):
            part = slice(start, start + chunk)
            body = pose_body(
                motion.skeleton, motion.root_position[part], motion.root_rotation[part], motion.angles[part]
            )
            yield self.render(body, start)


def _blurred(image: NDArray, sigma: float) -> NDArray:
    return gaussian_filter(image, sigma=(sigma, sigma, 0.0)) if sigma > 0 else image


def _quantised(image: NDArray) -> NDArray:
    scaled = image * np.float32(255.0)
    scaled += np.float32(0.5)
    return np.clip(scaled, 0.0, 255.0, out=scaled).astype(np.uint8)


def body_volume_for(motion: Motion, girth: float = 1.0) -> BodyVolume:
    """The body volume of ``motion``'s skeleton (the canonical body's), or a clear error for
    another skeleton."""
    if tuple(motion.skeleton.names) != tuple(CANONICAL_JOINTS):
        raise ValueError(
            "the motion is not on the canonical body: retarget it first "
            "(eigenmotion.retarget.retarget(motion, exact=True).motion)"
        )
    return BodyVolume.from_skeleton(motion.skeleton, girth=girth)


def render_sequence(
    motion: Motion, camera: Camera, volume: BodyVolume | None = None, options: RenderOptions | None = None
) -> RenderedFrames:
    """Every frame of ``motion`` (on the canonical body) through ``camera``, in memory at once
    (about 2 MB a 640x480 frame: for a long sequence iterate :meth:`Renderer.frames`).
    ``volume`` defaults to the skeleton's ellipsoids at girth 1."""
    renderer = Renderer(camera, volume or body_volume_for(motion), options)
    return RenderedFrames.join(list(renderer.frames(motion)))
