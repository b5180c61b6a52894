"""The camera's pose from the person it sees, when only its intrinsics are known.

A camera file with only ``K`` (or no file at all) says nothing about where the floor is. The
tracker needs a world whose y axis points up with the floor at y = 0: the motion model's
people stand upright on a floor, and the start search tries headings about the vertical.
Starting from a level camera, the sequence is tracked once; the tracked body then says where
up is and where the floor is, in the camera's own coordinates:

- up: the mean direction from the mid-ankles to the neck over the sequence (a walker leans a
  little forward, a runner more), made perpendicular to the line along which the planted
  feet advance (a floor is flat along the path; the forward lean is taken out that way) when
  the person travels;
- floor: below the lower toe point of each frame by the toe's clearance (median over frames);
- heading: free, chosen so that the camera looks along the world's +z.

The pose (pitch, roll and height) so found replaces the guess and the sequence is tracked
again. Without a known height (of the person or of the camera) the whole scene is known up to
scale only. A camera with no file at all gets intrinsics from the image size
(:func:`guess_intrinsics`): a typical field of view, to be said clearly to the user.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..cameras import Camera
from ..retarget.canonical import CANONICAL_JOINTS

GUESS_FOV_DEG = 60.0  # field of view across the image's longer side of a typical camera
TOE_CLEARANCE_M = 0.03  # height of the canonical toe point (ball of the foot) on the floor
GUESS_CAMERA_HEIGHT_M = 1.5  # of the level camera a sequence is first tracked with


def guess_intrinsics(width: int, height: int, fov_deg: float = GUESS_FOV_DEG) -> NDArray:
    """K of a pinhole camera with ``fov_deg`` across the longer image side, centred."""
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width} x {height}")
    f = 0.5 * max(width, height) / np.tan(np.deg2rad(fov_deg) / 2)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def level_camera(camera: Camera, height_m: float = GUESS_CAMERA_HEIGHT_M) -> Camera:
    """The camera's intrinsics at ``height_m`` above the floor, level, looking along +z."""
    eye = np.array([0.0, height_m, 0.0])
    guess = Camera.look_at(eye, eye + [0.0, 0.0, 1.0], 1.0, camera.width, camera.height)
    return Camera(camera.K, guess.R_cam_world, guess.t_cam_world, camera.width, camera.height, camera.dist,
                  camera.name)  # fmt: skip


def camera_from_ground(camera: Camera, up_cam: NDArray, camera_height: float) -> Camera:
    """The camera posed so that ``up_cam`` (the world's up, in camera coordinates) is +y,
    ``camera_height`` above the floor y = 0, looking along +z (its heading)."""
    u = np.asarray(up_cam, float)
    u = u / np.linalg.norm(u)
    forward = np.array([0.0, 0.0, 1.0]) - u[2] * u  # the optical axis on the floor
    if np.linalg.norm(forward) < 1e-6:
        raise ValueError("the camera looks straight up or down: its heading is undefined")
    ez = forward / np.linalg.norm(forward)
    ex = np.cross(u, ez)
    r = np.stack([ex, u, ez], axis=1)  # columns: world axes in camera coordinates
    t = -camera_height * u
    return Camera(camera.K, r, t, camera.width, camera.height, camera.dist, camera.name)


def ground_from_body(
    joints_cam: NDArray, contact: NDArray | None = None, clearance: float = TOE_CLEARANCE_M
) -> tuple[NDArray, float]:
    """Up (unit, camera coordinates) and the camera's height above the floor from tracked
    canonical joints in camera coordinates (T, 19, 3); ``contact`` (T, 2) weights of the
    toes being planted (default: the lower toe of each frame)."""
    j = {n: i for i, n in enumerate(CANONICAL_JOINTS)}
    ankles = 0.5 * (joints_cam[:, j["l_ankle"]] + joints_cam[:, j["r_ankle"]])
    axis = joints_cam[:, j["neck"]] - ankles
    up = (axis / np.linalg.norm(axis, axis=1, keepdims=True)).mean(0)
    up /= np.linalg.norm(up)
    toes = joints_cam[:, [j["l_toe"], j["r_toe"]]]
    if contact is None:
        planted = toes[np.arange(len(toes)), np.argmin(toes @ up, axis=1)]
        weights = np.ones(len(planted))
    else:
        planted = toes.reshape(-1, 3)
        weights = np.asarray(contact, float).reshape(-1)
    keep = weights > 0.5
    if keep.sum() >= 3:
        pts = planted[keep]
        _, sv, vt = np.linalg.svd(pts - pts.mean(0), full_matrices=False)
        if sv[0] / np.sqrt(len(pts)) > 0.25:  # the planted feet advance along a (level) path
            path = vt[0]
            up = up - (up @ path) * path
            up /= np.linalg.norm(up)
    lowest = np.min(toes @ up, axis=1)
    floor = float(np.median(lowest)) - clearance  # u . x of the floor
    return up, -floor
