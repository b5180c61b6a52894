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
    return Camera(camera.K, guess.R_cam_world, guess.t_cam_world, camera.width, camera.height, camera.dist, camera.name)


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


_J = {n: i for i, n in enumerate(CANONICAL_JOINTS)}


def _body_axes(joints: NDArray) -> NDArray:
    """(T, 3) unit vectors from the mid-ankles to the neck of canonical joints (T, 19, 3)."""
    axis = joints[:, _J["neck"]] - 0.5 * (joints[:, _J["l_ankle"]] + joints[:, _J["r_ankle"]])
    return axis / np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-9)


def ground_from_body(joints_cam: NDArray, clearance: float = TOE_CLEARANCE_M) -> tuple[NDArray, float]:
    """Up (unit, camera coordinates) and the camera's height above the floor from tracked
    canonical joints in camera coordinates (T, 19, 3); the lower toe of each frame stands
    on the floor."""
    up = _body_axes(joints_cam).mean(0)
    up /= np.linalg.norm(up)
    toes = joints_cam[:, [_J["l_toe"], _J["r_toe"]]]
    planted = toes[np.arange(len(toes)), np.argmin(toes @ up, axis=1)]
    if len(planted) >= 3:
        _, sv, vt = np.linalg.svd(planted - planted.mean(0), full_matrices=False)
        if sv[0] / np.sqrt(len(planted)) > 0.25:  # the planted feet advance along a (level) path
            path = vt[0]
            up = up - (up @ path) * path
            up /= np.linalg.norm(up)
    lowest = np.min(toes @ up, axis=1)
    floor = float(np.median(lowest)) - clearance  # u . x of the floor
    return up, -floor


def pose_problem(joints3d: NDArray, camera: Camera) -> str | None:
    """What is wrong with a camera pose under which the tracked person (canonical joints in
    the world, (T, 19, 3)) stands behind the camera or not upright in the tracker's world
    (y up, floor at y = 0); None when nothing is."""
    if np.median(camera.to_camera(joints3d[:, 0])[:, 2]) <= 0:
        return "the camera's pose puts the person behind the camera; check R and t (x_cam = R x_world + t)"
    up = float(np.median(_body_axes(joints3d)[:, 1]))
    if up < 0.5:
        tilt = np.degrees(np.arccos(np.clip(up, -1, 1)))
        return (
            f"with this camera pose the person is not upright (body axis {tilt:.0f} deg from the world's +y); "
            "the tracker's world is y up with the floor at y = 0: check R"
        )
    return None
