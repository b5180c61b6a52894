"""Pinhole cameras: intrinsics, extrinsics, distortion, projection and its Jacobian.

Camera files are read and written by :mod:`eigenmotion.io.camera_files`
(``read_camera`` / ``write_camera``).

``x_cam = R_cam_world @ x_world + t_cam_world``; pixel ``u = fx * x / z + cx``,
``v = fy * y / z + cy``. Image y grows downwards, so a Y-up world needs a camera whose y
axis points down (``look_at`` builds one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with optional radial-tangential (OpenCV) distortion.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    R_cam_world : ndarray, shape (3, 3)
    t_cam_world : ndarray, shape (3,)
        Metres.
    width, height : int
        Image size in pixels.
    dist : ndarray, shape (5,), optional
        OpenCV distortion ``k1, k2, p1, p2, k3`` (shorter vectors are zero-padded).
    name : str
    posed : bool
        False for a camera known by its intrinsics only (a file without R and t): its pose is
        a placeholder, to be estimated (:mod:`eigenmotion.shape.ground`).
    """

    K: NDArray
    R_cam_world: NDArray
    t_cam_world: NDArray
    width: int = 640
    height: int = 480
    dist: NDArray | None = None
    name: str = "cam"
    posed: bool = True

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
        if self.dist is not None:
            d = np.zeros(5)
            given = np.asarray(self.dist, float).reshape(-1)[:5]
            if not np.all(np.isfinite(given)):
                raise ValueError("distortion coefficients must be finite")
            d[: len(given)] = given
            object.__setattr__(self, "dist", d if np.any(d) else None)
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "R_cam_world", r)
        object.__setattr__(self, "t_cam_world", t)

    @property
    def center_world(self) -> NDArray:
        return -self.R_cam_world.T @ self.t_cam_world

    def to_camera(self, points: NDArray) -> NDArray:
        return np.asarray(points, float) @ self.R_cam_world.T + self.t_cam_world

    @property
    def distorted(self) -> bool:
        return self.dist is not None

    def project(self, points: NDArray) -> NDArray:
        """Pixels (..., 2) of world points (..., 3)."""
        return self.project_with_jacobian(points, jacobian=False)[0]

    def project_with_jacobian(self, points: NDArray, jacobian: bool = True) -> tuple[NDArray, NDArray, NDArray]:
        """Pixels (..., 2), d pixel / d world point (..., 2, 3) and depth (...,)."""
        pc = self.to_camera(points)
        x, y, z = pc[..., 0], pc[..., 1], pc[..., 2]
        iz = 1.0 / z
        xn, yn = x * iz, y * iz
        fx, fy = self.K[0, 0], self.K[1, 1]
        # d(normalised) / d(camera point)
        dn = np.zeros(pc.shape[:-1] + (2, 3))
        dn[..., 0, 0] = iz
        dn[..., 0, 2] = -xn * iz
        dn[..., 1, 1] = iz
        dn[..., 1, 2] = -yn * iz
        if self.dist is not None:
            xd, yd, dd = distort_normalised(self.dist, xn, yn)
            dn = dd @ dn
        else:
            xd, yd = xn, yn
        uv = np.stack([fx * xd + self.K[0, 2], fy * yd + self.K[1, 2]], -1)
        if not jacobian:
            return uv, dn[..., :0, :], z
        d_cam = dn * np.array([fx, fy])[:, None]
        return uv, d_cam @ self.R_cam_world, z

    def undistort(self, pixels: NDArray, iterations: int = 20, tol: float = 1e-12) -> NDArray:
        """Normalised image coordinates ``(x / z, y / z)`` (..., 2) of pixels (..., 2): the
        inverse of :meth:`project` up to depth.

        The distortion is inverted by Newton's method started at the distorted coordinates.
        Pixels where it does not converge, or converges beyond the fold of the distortion model
        (where the map stops being one-to-one: its Jacobian's eigenvalues not both with a
        positive real part), are NaN.
        """
        uv = np.asarray(pixels, float)
        xd = (uv[..., 0] - self.K[0, 2]) / self.K[0, 0]
        yd = (uv[..., 1] - self.K[1, 2]) / self.K[1, 1]
        if self.dist is None:
            return np.stack([xd, yd], -1)
        x, y = xd.copy(), yd.copy()
        with np.errstate(all="ignore"):
            for _ in range(iterations):
                fx, fy, j = distort_normalised(self.dist, x, y)
                ex, ey = fx - xd, fy - yd
                det = j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]
                x = x - (j[..., 1, 1] * ex - j[..., 0, 1] * ey) / det
                y = y - (j[..., 0, 0] * ey - j[..., 1, 0] * ex) / det
            fx, fy, j = distort_normalised(self.dist, x, y)
            det = j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]
            trace = j[..., 0, 0] + j[..., 1, 1]
            bad = ~((np.hypot(fx - xd, fy - yd) <= tol * (1.0 + np.hypot(xd, yd))) & (det > 0) & (trace > 0))
        out = np.stack([x, y], -1)
        out[bad] = np.nan
        return out

    def pixel_rays(self, pixels: NDArray) -> NDArray:
        """Directions (..., 3) in the camera's frame of the rays through pixels (..., 2),
        scaled to z = 1 (so a distance along the ray is a depth); NaN where :meth:`undistort` is."""
        xy = self.undistort(pixels)
        return np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], -1)

    def world_rays(self, pixels: NDArray) -> NDArray:
        """Unit world directions (..., 3) of the lines of sight through pixels (..., 2), from the
        camera's centre; NaN where :meth:`undistort` is."""
        d = self.pixel_rays(pixels) @ self.R_cam_world
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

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
        d = {
            "name": self.name,
            "K": self.K.tolist(),
            "R": self.R_cam_world.tolist(),
            "t": self.t_cam_world.tolist(),
            "width": self.width,
            "height": self.height,
        }
        if self.dist is not None:
            d["dist"] = self.dist.tolist()
        if not self.posed:
            d["posed"] = False
        return d


def distort_normalised(dist: NDArray, xn: NDArray, yn: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """OpenCV's radial-tangential distortion of normalised coordinates: ``xd``, ``yd`` and
    d (xd, yd) / d (xn, yn) (..., 2, 2), for ``dist = k1, k2, p1, p2, k3``."""
    k1, k2, p1, p2, k3 = dist
    r2 = xn * xn + yn * yn
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = xn * radial + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn * xn)
    yd = yn * radial + p1 * (r2 + 2 * yn * yn) + 2 * p2 * xn * yn
    drad = k1 + 2 * k2 * r2 + 3 * k3 * r2**2  # d radial / d r2
    dd = np.empty(np.shape(r2) + (2, 2))
    dd[..., 0, 0] = radial + xn * drad * 2 * xn + 2 * p1 * yn + p2 * 6 * xn
    dd[..., 0, 1] = xn * drad * 2 * yn + 2 * p1 * xn + p2 * 2 * yn
    dd[..., 1, 0] = yn * drad * 2 * xn + p1 * 2 * xn + 2 * p2 * yn
    dd[..., 1, 1] = radial + yn * drad * 2 * yn + p1 * 6 * yn + 2 * p2 * xn
    return xd, yd, dd
