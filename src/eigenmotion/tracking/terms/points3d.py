"""3D joint positions (e.g. from triangulation): residual = model joint - observed point, metres."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ...kinematics import PosedBody
from ...skeleton import Skeleton


@dataclass(frozen=True, eq=False)
class Joint3DTerm:
    """3D joint positions.

    Attributes
    ----------
    points : (T, K, 3) observed world positions, metres; NaN marks a missing joint
    joints : (K,) int, the model joint each point column observes
    weight : inverse variance (1 / m^2)
    """

    points: NDArray
    joints: NDArray
    weight: float = 1e4
    _valid: NDArray = field(init=False, repr=False)  # (T, K) observed
    _target: NDArray = field(init=False, repr=False)  # (T, K, 3) points, 0 where missing

    def __post_init__(self) -> None:
        pts = np.array(self.points, float)
        joints = np.array(self.joints, dtype=np.int64)
        if pts.ndim != 3 or pts.shape[2] != 3 or pts.shape[1] != len(joints):
            raise ValueError(f"points must have shape (T, {len(joints)}, 3), got {pts.shape}")
        valid = np.isfinite(pts).all(-1)
        target = np.where(np.isfinite(pts), pts, 0.0)
        for name, value in (("points", pts), ("joints", joints), ("_valid", valid), ("_target", target)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def n_frames(self) -> int:
        return len(self.points)

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        sw = np.sqrt(self.weight) * self._valid[frames][..., None]
        r = ((body.positions[:, self.joints] - self._target[frames]) * sw).reshape(len(frames), -1)
        if body.jacobian is None:
            return r, None
        j = body.jacobian[:, self.joints] * sw[..., None]
        return r, j.reshape(len(frames), -1, body.jacobian.shape[-1])

    def observed(self, frames: NDArray) -> NDArray:
        return np.repeat(self._valid[frames], 3, axis=1)

    def subset(self, frames: NDArray) -> Joint3DTerm:
        return replace(self, points=self.points[frames])

    # ---------------------------------------------------------------- JointObservations
    def tracks(self) -> NDArray:
        return self.points

    def metres_per_unit(self, points: NDArray) -> NDArray:
        return np.ones(points.shape[:-1])

    def heights(self) -> NDArray:
        return self.points[..., 1]

    def locate(self, skeleton: Skeleton, frame: int) -> NDArray | None:
        p0 = self.points[frame][self._valid[frame]]
        return p0.mean(0) if len(p0) else None
