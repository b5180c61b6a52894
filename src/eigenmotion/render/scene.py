"""What to render of a mocap file: its frames on the canonical body, and the camera.

The pieces are the synthetic protocol's (:mod:`eigenmotion.evaluation.protocol`): the motion
is retargeted onto the canonical body with the subject's own proportions
(``retarget(..., exact=True)``), and without a camera the protocol's virtual camera is placed
so that it sees every joint of the rendered frames, the root centred at mid-sequence. A camera
known by its intrinsics only (a file without R and t) is given that same placement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..cameras import Camera
from ..motion import Motion
from ..retarget import retarget, source_points

IN_FRONT_M = 0.05  # a joint nearer the camera's plane than this is "at or behind the camera"


class CameraViewError(ValueError):
    """A camera that cannot film the person: behind it, or never in its image."""


@dataclass(frozen=True, eq=False)
class MocapScene:
    """A mocap file's frames ready to render.

    Attributes
    ----------
    motion : the frames on the canonical body (the subject's own proportions)
    camera : the camera that sees them
    joints3d_mocap : (T, 19, 3) the file's own positions of the canonical joints (what the
        synthetic protocol measures against; the canonical body's joints differ from them by
        the retargeting error)
    frames : (T,) the file's frame of each rendered frame
    family : the file's skeleton family
    camera_placed : whether the camera's pose was chosen here (no camera given, or intrinsics only)
    """

    motion: Motion
    camera: Camera
    joints3d_mocap: NDArray
    frames: NDArray
    family: str
    camera_placed: bool


def leading_rest_frames(motion: Motion) -> int:
    """How many frames at the start are an artificial rest pose blending into the capture
    (:meth:`eigenmotion.Motion.without_leading_rest_frame`)."""
    return len(motion) - len(motion.without_leading_rest_frame())


def mocap_scene(
    motion: Motion, camera: Camera | None = None, start: int = 0, stop: int | None = None, every: int = 1
) -> MocapScene:
    """Frames ``start:stop:every`` of ``motion`` (the file's numbering; a leading rest pose is
    left out) on the canonical body, and the camera: ``camera`` as given when it has a pose,
    else the protocol's virtual camera (with ``camera``'s intrinsics and image size when given).

    Raises
    ------
    ValueError
        For an empty or out-of-range selection.
    CameraViewError
        For a camera that the person is at or behind, or never in the image of.
    """
    n = len(motion)
    stop = n if stop is None else stop
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    if not 0 <= start < stop <= n:
        raise ValueError(f"frames {start}:{stop} are out of range: the motion has {n} frames (0:{n})")
    first = max(start, leading_rest_frames(motion))
    if first >= stop:
        raise ValueError(f"frames {start}:{stop} hold only the rest pose that starts the capture")
    frames = np.arange(first, stop, every)
    part = motion[first:stop:every]
    from ..evaluation.protocol import virtual_camera  # the protocol's placement (evaluation sits above render)

    family, points = source_points(part)
    canonical = retarget(part, exact=True).motion
    placed = camera is None or not camera.posed
    if camera is None:
        cam = virtual_camera(points)
    elif not camera.posed:
        fx, fy = camera.K[0, 0], camera.K[1, 1]
        pose = virtual_camera(points, width=camera.width, height=camera.height, focal=float(np.sqrt(fx * fy)))
        cam = Camera(
            camera.K, pose.R_cam_world, pose.t_cam_world, camera.width, camera.height, camera.dist, camera.name
        )
    else:
        cam = camera
    if problem := view_problem(cam, canonical.positions()):
        raise CameraViewError(problem)
    return MocapScene(canonical, cam, points, frames, family, placed)


def joints_in_image(camera: Camera, joints3d: NDArray) -> NDArray:
    """(T, J) bool: the joints (T, J, 3) in front of the camera whose pixels fall in the image."""
    uv = camera.project(joints3d)
    inside = (uv[..., 0] >= -0.5) & (uv[..., 0] <= camera.width - 0.5)
    inside &= (uv[..., 1] >= -0.5) & (uv[..., 1] <= camera.height - 0.5)
    return inside & (camera.to_camera(joints3d)[..., 2] > 0)


def view_problem(camera: Camera, joints3d: NDArray) -> str | None:
    """Why ``camera`` cannot film the person whose joints (T, J, 3) are given, or None: a joint
    at or behind the camera, or no joint in the image in any frame."""
    z = camera.to_camera(joints3d)[..., 2]
    if np.any(z <= IN_FRONT_M):
        t = int(np.flatnonzero(np.any(z <= IN_FRONT_M, axis=1))[0])
        return (
            f"the person is at or behind the camera (first in frame {t}); check the camera's R and t "
            "(x_cam = R x_world + t, z forward)"
        )
    if not np.any(joints_in_image(camera, joints3d)):
        return f"the person is outside the camera's {camera.width}x{camera.height} image in every frame"
    return None
