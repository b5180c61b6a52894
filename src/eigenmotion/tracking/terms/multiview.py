"""2D joint projections through several synchronised cameras: one term for the whole rig.

Per frame the residuals of every camera are stacked, camera by camera (C cameras x K joints x
2 pixels): residual = projected model joint - observed pixel, weighted by the square root of
each observation's confidence (and optionally by a Huber loss, as
:class:`~eigenmotion.tracking.terms.JointProjectionTerm` does for one camera). A camera that
misses the person in a frame (NaN) simply adds nothing to it.

What the cues read off the observations (:class:`~eigenmotion.tracking.protocol.JointObservations`)
comes from the joints triangulated across the cameras (:func:`eigenmotion.triangulation.triangulate`,
confidence-weighted, where at least two cameras see a joint): the tracks are 3D points in
metres, so that the legs' activity, the feet's speed and the hands' height are measured in the
world rather than in one camera's image (a foot moving along one camera's line of sight looks
still in that camera only), and the root's starting guess is the triangulated hips' midpoint
(or the centroid of the triangulated joints). Where fewer than two cameras see the person, the
guess falls back to the camera that sees the most joints, as one camera would place it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ...cameras import Camera
from ...kinematics import PosedBody
from ...skeleton import Skeleton
from ...triangulation import triangulate
from .joints2d import JointProjectionTerm


@dataclass(frozen=True, eq=False)
class MultiViewJointTerm:
    """2D joint projections through C cameras.

    Attributes
    ----------
    cameras : tuple of C cameras, in the tracker's world
    keypoints : (C, T, K, 2) observed pixels; NaN marks a joint (or a frame) a camera misses
    joints : (K,) int, the model joint each keypoint column observes
    confidence : (C, T, K) per-observation confidence in [0, 1] (weights the residual), optional
    weight : inverse variance (1 / px^2) of each observation, as w^joint of eq. 10; by default
        (None) 1 / C, so that the C cameras together weigh as much as one camera against the
        window's priors (see below)
    huber_px : Huber threshold (px); residuals beyond it are down-weighted (robust loss), optional

    The window's priors were set against one camera's residuals. What the window mostly fits
    is not noise but the motion model's misfit of the person's poses, and that misfit shows in
    every camera alike: it is not C times the evidence. With weight 1 the style left the
    prior (beyond 6 sd) and the window restarted at 9-14 of 90 frames of a held-out walk seen by
    4 cameras; at 1 / C it did not, and the refined result was as good or better (4 cameras,
    2 px noise: 7.9 against 9.2 mm). The whole-sequence refinement sets the term's weight from
    its residuals' noise level anyway.
    """

    cameras: tuple[Camera, ...]
    keypoints: NDArray
    joints: NDArray
    confidence: NDArray | None = None
    weight: float | None = None
    huber_px: float | None = None
    _sqrt_w: NDArray = field(init=False, repr=False)  # (T, C, K) square-root weights, 0 where missing
    _target: NDArray = field(init=False, repr=False)  # (T, C, K, 2) pixels, 0 where missing
    _points3d: NDArray = field(init=False, repr=False)  # (T, K, 3) triangulated joints, NaN where unseen

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        kp = np.array(self.keypoints, float)
        joints = np.array(self.joints, dtype=np.int64)
        if not cams:
            raise ValueError("a multi-view term needs at least one camera")
        if kp.ndim != 4 or kp.shape[0] != len(cams) or kp.shape[2] != len(joints) or kp.shape[3] != 2:
            raise ValueError(f"keypoints must have shape ({len(cams)}, T, {len(joints)}, 2), got {kp.shape}")
        conf = np.ones(kp.shape[:3]) if self.confidence is None else np.array(self.confidence, float)
        if conf.shape != kp.shape[:3]:
            raise ValueError(f"confidence must have shape {kp.shape[:3]}, got {conf.shape}")
        if self.huber_px is not None and not self.huber_px > 0:
            raise ValueError(f"huber_px must be positive, got {self.huber_px}")
        valid = np.isfinite(kp).all(-1)
        w = np.clip(np.nan_to_num(conf), 0.0, None) * valid
        weight = 1.0 / len(cams) if self.weight is None else float(self.weight)
        if not weight > 0:
            raise ValueError(f"weight must be positive, got {self.weight}")
        sqrt_w = np.sqrt(weight * w)
        target = np.where(np.isfinite(kp), kp, 0.0)
        points3d = triangulate(cams, np.where(valid[..., None], kp, np.nan), w)
        for name, value in (
            ("cameras", cams),
            ("keypoints", kp),
            ("joints", joints),
            ("confidence", None if self.confidence is None else conf),
            ("_sqrt_w", np.ascontiguousarray(sqrt_w.transpose(1, 0, 2))),
            ("_target", np.ascontiguousarray(target.transpose(1, 0, 2, 3))),
            ("_points3d", points3d),
        ):
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    # ---------------------------------------------------------------- ObservationTerm
    @property
    def n_frames(self) -> int:
        return self.keypoints.shape[1]

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        sel = body.positions[:, self.joints]  # (F, K, 3)
        f = len(frames)
        uv = np.empty((f, len(self.cameras), len(self.joints), 2))
        duv = None if body.jacobian is None else np.empty(uv.shape + (3,))
        for c, cam in enumerate(self.cameras):
            if duv is None:
                uv[:, c] = cam.project(sel)
            else:
                uv[:, c], duv[:, c], _ = cam.project_with_jacobian(sel)
        e = uv - self._target[frames]
        sw = self._sqrt_w[frames][..., None]  # (F, C, K, 1)
        if self.huber_px is not None:
            norm = np.linalg.norm(e, axis=-1, keepdims=True)
            sw = sw * np.sqrt(np.minimum(1.0, self.huber_px / np.maximum(norm, 1e-12)))
        r = (e * sw).reshape(f, -1)
        if duv is None or body.jacobian is None:
            return r, None
        # (F, C, K, 2, 3) @ (F, 1, K, 3, P): every camera sees the same posed joints
        j = (duv @ body.jacobian[:, None, self.joints]) * sw[..., None]
        return r, j.reshape(f, -1, body.jacobian.shape[-1])

    def observed(self, frames: NDArray) -> NDArray:
        return np.repeat(self._sqrt_w[frames].reshape(len(frames), -1) > 0, 2, axis=1)

    def subset(self, frames: NDArray) -> MultiViewJointTerm:
        conf = None if self.confidence is None else self.confidence[:, frames]
        return replace(self, keypoints=self.keypoints[:, frames], confidence=conf)

    # ---------------------------------------------------------------- views
    def view(self, c: int) -> JointProjectionTerm:
        """Camera ``c``'s observations as a one-camera term (same weights and loss)."""
        conf = None if self.confidence is None else self.confidence[c]
        weight = 1.0 if self.weight is None else self.weight
        return JointProjectionTerm(self.cameras[c], self.keypoints[c], self.joints, conf, weight, self.huber_px)

    def without(self, c: int) -> MultiViewJointTerm:
        """The term without camera ``c`` (leave-one-camera-out)."""
        keep = [i for i in range(len(self.cameras)) if i != c]
        conf = None if self.confidence is None else self.confidence[keep]
        return replace(
            self, cameras=tuple(self.cameras[i] for i in keep), keypoints=self.keypoints[keep], confidence=conf
        )

    def views_seen(self) -> NDArray:
        """(T, K) how many cameras observe each joint in each frame."""
        return (self._sqrt_w > 0).sum(1)

    # ---------------------------------------------------------------- capabilities
    def tracks(self) -> NDArray:
        """(T, K, 3) the joints triangulated across the cameras, metres; NaN where fewer than
        two cameras see a joint."""
        return self._points3d

    def metres_per_unit(self, points: NDArray) -> NDArray:
        return np.ones(np.shape(points)[:-1])

    def heights(self) -> NDArray:
        return self._points3d[..., 1]

    def locate(self, skeleton: Skeleton, frame: int) -> NDArray | None:
        """The triangulated hips' midpoint (or the centroid of the triangulated joints) at
        ``frame``; with fewer than two cameras seeing the person, the one-camera guess of the
        camera that sees the most joints."""
        pts = self._points3d[frame]
        ok = np.isfinite(pts).all(-1)
        names = skeleton.names
        hips = [k for k, j in enumerate(self.joints) if names[j] in ("l_hip", "r_hip") and ok[k]]
        if len(hips) == 2:
            return pts[hips].mean(0)
        if ok.sum() >= 2:
            return pts[ok].mean(0)
        seen = np.isfinite(self.keypoints[:, frame]).all(-1).sum(-1)
        best = int(np.argmax(seen))
        if seen[best] < 2:
            return None
        return self.view(best).locate(skeleton, frame)
