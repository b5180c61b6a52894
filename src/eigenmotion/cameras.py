"""Pinhole cameras: intrinsics, extrinsics, projection and its Jacobian, JSON files.

``x_cam = R_cam_world @ x_world + t_cam_world``; pixel ``u = fx * x / z + cx``,
``v = fy * y / z + cy``. Image y grows downwards, so a Y-up world needs a camera whose y
axis points down (``look_at`` builds one).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import MotionFileError


@dataclass(frozen=True)
class Camera:
    """A pinhole camera (no distortion).

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    R_cam_world : ndarray, shape (3, 3)
    t_cam_world : ndarray, shape (3,)
        Metres.
    width, height : int
        Image size in pixels.
    """

    K: NDArray
    R_cam_world: NDArray
    t_cam_world: NDArray
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        k = np.asarray(self.K, float)
        r = np.asarray(self.R_cam_world, float)
        t = np.asarray(self.t_cam_world, float)
        if k.shape != (3, 3) or r.shape != (3, 3) or t.shape != (3,):
            raise ValueError("camera needs K (3, 3), R_cam_world (3, 3) and t_cam_world (3,)")
        if not (np.all(np.isfinite(k)) and np.all(np.isfinite(r)) and np.all(np.isfinite(t))):
            raise ValueError("camera parameters must be finite")
        if k[0, 0] <= 0 or k[1, 1] <= 0:
            raise ValueError(f"focal lengths must be positive, got fx={k[0, 0]}, fy={k[1, 1]}")
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise ValueError("R_cam_world must be a rotation matrix")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width} x {self.height}")
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "R_cam_world", r)
        object.__setattr__(self, "t_cam_world", t)

    @property
    def center_world(self) -> NDArray:
        return -self.R_cam_world.T @ self.t_cam_world

    def to_camera(self, points: NDArray) -> NDArray:
        return np.asarray(points, float) @ self.R_cam_world.T + self.t_cam_world

    def project(self, points: NDArray) -> NDArray:
        """Pixels (..., 2) of world points (..., 3)."""
        pc = self.to_camera(points)
        z = pc[..., 2:3]
        return np.concatenate(
            [self.K[0, 0] * pc[..., 0:1] / z + self.K[0, 2], self.K[1, 1] * pc[..., 1:2] / z + self.K[1, 2]], -1
        )

    def project_with_jacobian(self, points: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Pixels (..., 2), d pixel / d world point (..., 2, 3) and depth (...,)."""
        pc = self.to_camera(points)
        x, y, z = pc[..., 0], pc[..., 1], pc[..., 2]
        fx, fy = self.K[0, 0], self.K[1, 1]
        iz = 1.0 / z
        uv = np.stack([fx * x * iz + self.K[0, 2], fy * y * iz + self.K[1, 2]], -1)
        d_cam = np.zeros(pc.shape[:-1] + (2, 3))
        d_cam[..., 0, 0] = fx * iz
        d_cam[..., 0, 2] = -fx * x * iz * iz
        d_cam[..., 1, 1] = fy * iz
        d_cam[..., 1, 2] = -fy * y * iz * iz
        return uv, d_cam @ self.R_cam_world, z

    # --------------------------------------------------------------- building
    @classmethod
    def look_at(cls, eye, target, focal: float, width: int = 640, height: int = 480, up=(0.0, 1.0, 0.0)) -> Camera:
        """A camera at ``eye`` looking at ``target`` with world ``up`` pointing up in the image."""
        eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
        z = target - eye
        if np.linalg.norm(z) < 1e-9:
            raise ValueError("eye and target coincide")
        z /= np.linalg.norm(z)
        y = -(up - (up @ z) * z)  # image rows grow downwards
        if np.linalg.norm(y) < 1e-9:
            raise ValueError("viewing direction is parallel to up")
        y /= np.linalg.norm(y)
        x = np.cross(y, z)
        r = np.stack([x, y, z])
        k = np.array([[focal, 0, width / 2.0], [0, focal, height / 2.0], [0, 0, 1]])
        return cls(k, r, -r @ eye, width, height)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        return {"K": self.K.tolist(), "R": self.R_cam_world.tolist(), "t": self.t_cam_world.tolist(),
                "width": self.width, "height": self.height}  # fmt: skip

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2))

    @classmethod
    def load(cls, path: str | Path) -> Camera:
        """Read a camera JSON file: ``K``, ``R``, ``t`` (world to camera), ``width``, ``height``."""
        p = Path(path)
        if not p.is_file():
            raise MotionFileError("camera file not found", p)
        try:
            d = json.loads(p.read_text())
        except json.JSONDecodeError as exc:
            raise MotionFileError(f"not JSON: {exc.msg}", p, exc.lineno) from exc
        for key in ("K", "R", "t"):
            if key not in d:
                raise MotionFileError(f"camera file lacks field {key!r}", p)
        try:
            return cls(np.array(d["K"], float), np.array(d["R"], float), np.array(d["t"], float).reshape(3),
                       int(d.get("width", 640)), int(d.get("height", 480)))  # fmt: skip
        except (ValueError, TypeError) as exc:
            raise MotionFileError(f"bad camera field: {exc}", p) from exc
