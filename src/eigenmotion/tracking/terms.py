"""Observation terms of the tracking energy (eq. 8): composable objects returning (r, J).

A term sees, for the frames of a window, the model's joint positions (f, J, 3) and their
Jacobian with respect to each frame's pose parameters (f, J, 3, 6 + D), and returns its
residuals (f, n) with their Jacobian (f, n, 6 + D). The window turns those into derivatives
with respect to style, phase and global pose (eqs. 11-13). ``subset(frames)`` gives the term
restricted to some frames (tracking a fast camera at a lower rate).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..cameras import Camera


@dataclass
class JointProjectionTerm:
    """2D joint projections (section 5.1): residual = projected model joint - observed pixel.

    Parameters
    ----------
    camera : Camera
    keypoints : ndarray, shape (T, K, 2)
        Observed pixels; NaN marks a missing joint.
    joints : ndarray of int, shape (K,)
        Model joint index of each keypoint.
    confidence : ndarray, shape (T, K), optional
        Per-observation confidence in [0, 1] (weights the residual).
    weight : float
        w^joint of eq. 10 (inverse variance, 1 / px^2).
    huber_px : float, optional
        Huber threshold; residuals beyond it are down-weighted (robust loss).
    """

    camera: Camera
    keypoints: NDArray
    joints: NDArray
    confidence: NDArray | None = None
    weight: float = 1.0
    huber_px: float | None = None

    def __post_init__(self) -> None:
        kp = np.asarray(self.keypoints, float)
        if kp.ndim != 3 or kp.shape[2] != 2 or kp.shape[1] != len(self.joints):
            raise ValueError(f"keypoints must have shape (T, {len(self.joints)}, 2), got {kp.shape}")
        self.keypoints = kp
        self._valid = np.isfinite(kp).all(-1)
        conf = np.ones(kp.shape[:2]) if self.confidence is None else np.asarray(self.confidence, float)
        if conf.shape != kp.shape[:2]:
            raise ValueError(f"confidence must have shape {kp.shape[:2]}, got {conf.shape}")
        self._sqrt_w = np.sqrt(self.weight * np.clip(np.nan_to_num(conf), 0.0, None)) * self._valid
        self._target = np.where(np.isfinite(kp), kp, 0.0)

    @property
    def n_frames(self) -> int:
        return len(self.keypoints)

    def residuals(self, frames: NDArray, pos: NDArray, jac: NDArray | None):
        sel = pos[:, self.joints]
        if jac is None:
            uv = self.camera.project(sel)
            duv = None
        else:
            uv, duv, _ = self.camera.project_with_jacobian(sel)
        e = uv - self._target[frames]
        sw = self._sqrt_w[frames][..., None]
        if self.huber_px is not None:
            norm = np.linalg.norm(e, axis=-1, keepdims=True)
            sw = sw * np.sqrt(np.minimum(1.0, self.huber_px / np.maximum(norm, 1e-12)))
        r = (e * sw).reshape(len(frames), -1)
        if jac is None:
            return r, None
        assert duv is not None
        j = (duv @ jac[:, self.joints]) * sw[..., None]  # (f, K, 2, P)
        return r, j.reshape(len(frames), -1, jac.shape[-1])

    def subset(self, frames: NDArray) -> JointProjectionTerm:
        """The same term seeing only ``frames`` (renumbered 0..)."""
        conf = None if self.confidence is None else np.asarray(self.confidence, float)[frames]
        return replace(self, keypoints=self.keypoints[frames], confidence=conf)

    def observed(self, frames: NDArray) -> NDArray:
        """(f, n) mask of the residuals that carry an observation (not missing, weight > 0)."""
        return np.repeat(self._sqrt_w[frames] > 0, 2, axis=1)

    def depth_ok(self, frames: NDArray, pos: NDArray) -> bool:
        return bool(np.all(self.camera.to_camera(pos[:, self.joints])[..., 2] > 0.05))


@dataclass
class Joint3DTerm:
    """3D joint positions (e.g. from triangulation): residual = model joint - observed point, metres."""

    points: NDArray  # (T, K, 3), NaN = missing
    joints: NDArray
    weight: float = 1e4

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, float)
        self._valid = np.isfinite(self.points).all(-1)
        self._target = np.where(np.isfinite(self.points), self.points, 0.0)

    @property
    def n_frames(self) -> int:
        return len(self.points)

    def residuals(self, frames: NDArray, pos: NDArray, jac: NDArray | None):
        sw = np.sqrt(self.weight) * self._valid[frames][..., None]
        r = ((pos[:, self.joints] - self._target[frames]) * sw).reshape(len(frames), -1)
        if jac is None:
            return r, None
        j = jac[:, self.joints] * sw[..., None]
        return r, j.reshape(len(frames), -1, jac.shape[-1])

    def subset(self, frames: NDArray) -> Joint3DTerm:
        """The same term seeing only ``frames`` (renumbered 0..)."""
        return replace(self, points=self.points[frames])

    def observed(self, frames: NDArray) -> NDArray:
        return np.repeat(self._valid[frames], 3, axis=1)

    def depth_ok(self, frames: NDArray, pos: NDArray) -> bool:
        return True
