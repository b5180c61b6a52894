"""Plain, per-frame reference kinematics: easy to read, used to check the fast kernels.

The fast batched kernels in :mod:`eigenmotion.kinematics.fast` must agree with these
functions to rounding error; the benchmark script compares their speed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..rotations import axis_rotation, rotvec_left_jacobian, rotvec_to_matrix
from ..skeleton import ROTVEC, Skeleton


def _local_matrices(skel: Skeleton, q: NDArray) -> list[NDArray]:
    """Per joint ``A_j @ prod(R_axis(theta)) @ A_j^T`` and the partial products of each dof."""
    out = []
    k = 0
    for j, axes in enumerate(skel.joint_axes):
        m = skel.pre_rotations[j].copy()
        if axes == ROTVEC:
            m = m @ rotvec_to_matrix(q[k : k + 3])
            k += 3
        else:
            for ax in axes:
                m = m @ axis_rotation("xyz".index(ax), q[k])
                k += 1
        out.append(m @ skel.pre_rotations[j].T)
    return out


def forward_reference(skel: Skeleton, root_position: NDArray, root_rotation: NDArray, angles: NDArray) -> NDArray:
    """Joint positions, shape (T, J, 3), one frame and one joint at a time."""
    t_count = len(angles)
    pos = np.zeros((t_count, skel.n_joints, 3))
    for t in range(t_count):
        q = np.concatenate([root_rotation[t], angles[t]])
        local = _local_matrices(skel, q)
        glob = [np.eye(3)] * skel.n_joints
        for j in range(skel.n_joints):
            p = skel.parents[j]
            if p < 0:
                glob[j] = local[j]
                pos[t, j] = root_position[t] + skel.offsets[j]
                continue
            glob[j] = glob[p] @ local[j]
            frame = glob[j] if skel.convention == "own" else glob[p]
            pos[t, j] = pos[t, p] + frame @ skel.offsets[j]
    return pos


def jacobian_reference(skel: Skeleton, root_position: NDArray, root_rotation: NDArray, angles: NDArray) -> NDArray:
    """d positions / d pose parameters, shape (T, J, 3, 6 + D), by the cross-product rule."""
    t_count = len(angles)
    n_par = 6 + skel.n_dofs
    jac = np.zeros((t_count, skel.n_joints, 3, n_par))
    pos = forward_reference(skel, root_position, root_rotation, angles)
    own = skel.convention == "own"
    for t in range(t_count):
        q = np.concatenate([root_rotation[t], angles[t]])
        glob: list[NDArray] = []
        col = 3
        for j, axes in enumerate(skel.joint_axes):
            p = skel.parents[j]
            parent_frame = np.eye(3) if p < 0 else glob[p]
            a = skel.pre_rotations[j]
            m = a.copy()
            pivot = pos[t, p] if (own and p >= 0) else pos[t, j]
            moved = skel.descendants[j] & ((np.arange(skel.n_joints) != j) | (own and p >= 0))
            if axes == ROTVEC:
                v = q[col - 3 : col]
                axes_world = parent_frame @ a @ rotvec_left_jacobian(v)
                for c in range(3):
                    for i in np.flatnonzero(moved):
                        jac[t, i, :, col + c] = np.cross(axes_world[:, c], pos[t, i] - pivot)
                glob.append(parent_frame @ a @ rotvec_to_matrix(v) @ a.T)
                col += 3
                continue
            for ax in axes:
                i_ax = "xyz".index(ax)
                world_axis = parent_frame @ m[:, i_ax]
                for i in np.flatnonzero(moved):
                    jac[t, i, :, col] = np.cross(world_axis, pos[t, i] - pivot)
                m = m @ axis_rotation(i_ax, q[col - 3])
                col += 1
            glob.append(parent_frame @ m @ a.T)
        jac[t, :, :, :3] = np.eye(3)
    return jac
