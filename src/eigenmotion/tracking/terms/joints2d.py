"""2D joint projections (section 5.1): residual = projected model joint - observed pixel."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ...cameras import Camera
from ...kinematics import PosedBody
from ...skeleton import Skeleton
from ..protocol import ProjectionArrays


@dataclass(frozen=True, eq=False)
class JointProjectionTerm:
    """2D joint projections through one camera.

    Attributes
    ----------
    camera : Camera
    keypoints : (T, K, 2) observed pixels; NaN marks a missing joint
    joints : (K,) int, the model joint each keypoint column observes
    confidence : (T, K) per-observation confidence in [0, 1] (weights the residual), optional
    weight : w^joint of eq. 10, an inverse variance (1 / px^2)
    huber_px : Huber threshold (px); residuals beyond it are down-weighted (robust loss), optional
    """

    camera: Camera
    keypoints: NDArray
    joints: NDArray
    confidence: NDArray | None = None
    weight: float = 1.0
    huber_px: float | None = None
    _sqrt_w: NDArray = field(init=False, repr=False)  # (T, K) square-root weights, 0 where missing
    _target: NDArray = field(init=False, repr=False)  # (T, K, 2) pixels, 0 where missing

    def __post_init__(self) -> None:
        kp = np.array(self.keypoints, float)
        joints = np.array(self.joints, dtype=np.int64)
        if kp.ndim != 3 or kp.shape[2] != 2 or kp.shape[1] != len(joints):
            raise ValueError(f"keypoints must have shape (T, {len(joints)}, 2), got {kp.shape}")
        conf = np.ones(kp.shape[:2]) if self.confidence is None else np.array(self.confidence, float)
        if conf.shape != kp.shape[:2]:
            raise ValueError(f"confidence must have shape {kp.shape[:2]}, got {conf.shape}")
        valid = np.isfinite(kp).all(-1)
        sqrt_w = np.sqrt(self.weight * np.clip(np.nan_to_num(conf), 0.0, None)) * valid
        target = np.where(np.isfinite(kp), kp, 0.0)
        for name, value in (
            ("keypoints", kp),
            ("joints", joints),
            ("confidence", None if self.confidence is None else conf),
            ("_sqrt_w", sqrt_w),
            ("_target", target),
        ):
            if value is not None:
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    # ---------------------------------------------------------------- ObservationTerm
    @property
    def n_frames(self) -> int:
        return len(self.keypoints)

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        sel = body.positions[:, self.joints]
        if body.jacobian is None:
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
        if body.jacobian is None or duv is None:
            return r, None
        j = (duv @ body.jacobian[:, self.joints]) * sw[..., None]  # (f, K, 2, P)
        return r, j.reshape(len(frames), -1, body.jacobian.shape[-1])

    def observed(self, frames: NDArray) -> NDArray:
        return np.repeat(self._sqrt_w[frames] > 0, 2, axis=1)

    def subset(self, frames: NDArray) -> JointProjectionTerm:
        conf = None if self.confidence is None else self.confidence[frames]
        return replace(self, keypoints=self.keypoints[frames], confidence=conf)

    # ---------------------------------------------------------------- capabilities
    @property
    def cameras(self) -> tuple[Camera, ...]:
        return (self.camera,)

    def tracks(self) -> NDArray:
        return self.keypoints

    def metres_per_unit(self, points: NDArray) -> NDArray:
        depth = self.camera.to_camera(points)[..., 2]
        return np.maximum(depth, 0.05) / self.camera.K[0, 0]

    def heights(self) -> NDArray:
        return -self.keypoints[..., 1]

    def locate(self, skeleton: Skeleton, frame: int) -> NDArray | None:
        """The root where the keypoints' centre lies, at the depth where the skeleton's
        height spans the keypoints' vertical extent."""
        kp = self.keypoints[frame]
        ok = np.isfinite(kp).all(-1)
        if ok.sum() < 2:
            return None
        cam = self.camera
        height = float(np.ptp(skeleton.rest_positions()[:, 1]))
        depth = cam.K[1, 1] * height / max(float(np.ptp(kp[ok, 1])), 1.0)
        centre = kp[ok].mean(0)
        ray = np.linalg.solve(cam.K, np.array([centre[0], centre[1], 1.0]))
        return cam.R_cam_world.T @ (ray * depth - cam.t_cam_world)

    def projection_arrays(self, frames: NDArray) -> ProjectionArrays | None:
        if self.huber_px is not None or self.camera.distorted:
            return None
        return ProjectionArrays(self.camera, self._target[frames], self._sqrt_w[frames], self.joints)
