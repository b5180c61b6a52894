"""Batched forward kinematics and analytic pose Jacobians.

Pose parameters follow :attr:`eigenmotion.Skeleton.pose_parameter_names`:
root translation (3), root rotation (3, Euler in ``skeleton.root_axes`` product order),
then the D joint angles.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..skeleton import Skeleton
from .fast import run_kinematics
from .posed import PosedBody, offset_jacobian, pose_body
from .reference import forward_reference, jacobian_reference

__all__ = [
    "PosedBody",
    "forward",
    "forward_reference",
    "forward_with_frames",
    "forward_with_frames_and_jacobian",
    "forward_with_jacobian",
    "jacobian_reference",
    "offset_jacobian",
    "pose_body",
]


def _prepare(skel: Skeleton, root_position: ArrayLike, root_rotation: ArrayLike, angles: ArrayLike):
    a = np.asarray(angles, dtype=float)
    batch = a.shape[:-1]
    if a.shape[-1:] != (skel.n_dofs,):
        raise ValueError(f"angles have shape {a.shape}, expected (..., {skel.n_dofs})")
    t = np.broadcast_to(np.asarray(root_position, dtype=float), batch + (3,))
    r = np.broadcast_to(np.asarray(root_rotation, dtype=float), batch + (3,))
    n = int(np.prod(batch, dtype=np.int64))
    q = np.concatenate([r.reshape(n, 3), a.reshape(n, skel.n_dofs)], axis=1)
    return batch, t.reshape(n, 3), q


def forward(skel: Skeleton, root_position: ArrayLike, root_rotation: ArrayLike, angles: ArrayLike) -> NDArray:
    """World joint positions.

    Parameters
    ----------
    skel : Skeleton
    root_position : array_like, shape (..., 3)
        Root translation, metres.
    root_rotation : array_like, shape (..., 3)
        Root Euler angles (radians) in ``skel.root_axes`` product order.
    angles : array_like, shape (..., D)
        Joint angles, radians.

    Returns
    -------
    ndarray, shape (..., J, 3)
    """
    batch, t, q = _prepare(skel, root_position, root_rotation, angles)
    pos, _, _, _ = run_kinematics(skel.kernel_arrays(), t, q, False)
    return pos.reshape(batch + (skel.n_joints, 3))


def forward_with_frames(
    skel: Skeleton, root_position: ArrayLike, root_rotation: ArrayLike, angles: ArrayLike
) -> tuple[NDArray, NDArray]:
    """Positions (..., J, 3) and global joint frames (..., J, 3, 3)."""
    batch, t, q = _prepare(skel, root_position, root_rotation, angles)
    pos, glob, _, _ = run_kinematics(skel.kernel_arrays(), t, q, False)
    return pos.reshape(batch + (skel.n_joints, 3)), glob.reshape(batch + (skel.n_joints, 3, 3))


def forward_with_jacobian(
    skel: Skeleton, root_position: ArrayLike, root_rotation: ArrayLike, angles: ArrayLike
) -> tuple[NDArray, NDArray]:
    """Positions (..., J, 3) and their Jacobian (..., J, 3, 6 + D) w.r.t. the pose parameters."""
    batch, t, q = _prepare(skel, root_position, root_rotation, angles)
    pos, _, jac, _ = run_kinematics(skel.kernel_arrays(), t, q, True)
    assert jac is not None
    return pos.reshape(batch + (skel.n_joints, 3)), jac.reshape(batch + (skel.n_joints, 3, 6 + skel.n_dofs))


def forward_with_frames_and_jacobian(
    skel: Skeleton, root_position: ArrayLike, root_rotation: ArrayLike, angles: ArrayLike
) -> tuple[NDArray, NDArray, NDArray]:
    """Positions (..., J, 3), global joint frames (..., J, 3, 3) and the pose Jacobian
    (..., J, 3, 6 + D), from one run of the kernel."""
    batch, t, q = _prepare(skel, root_position, root_rotation, angles)
    pos, glob, jac, _ = run_kinematics(skel.kernel_arrays(), t, q, True)
    assert jac is not None
    n = skel.n_joints
    return pos.reshape(batch + (n, 3)), glob.reshape(batch + (n, 3, 3)), jac.reshape(batch + (n, 3, 6 + skel.n_dofs))
