"""The posed body: what every observation term sees of a pose, computed once per evaluation.

A :class:`PosedBody` holds, for F frames, the joint positions, every joint's global frame (the
rotation of the bone segments it carries) and, when derivatives are wanted, their Jacobians
with respect to the pose parameters — root translation (3), root rotation (3), the D joint
angles, and optionally the skeleton's rest offsets (the body's proportions, 3 (J - 1) more
columns). Points attached to a joint's frame (the surface of a volumetric primitive, a
marker) are placed and differentiated through :meth:`PosedBody.attached`.

Parameter columns follow :attr:`eigenmotion.Skeleton.pose_parameter_names`, then the offsets
of joints 1..J-1 (x, y, z each) when ``with_offsets``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..skeleton import Skeleton
from .fast import run_kinematics


@dataclass(frozen=True, eq=False)
class PosedBody:
    """A skeleton posed in F frames.

    Attributes
    ----------
    skeleton : the posed skeleton (its rest offsets are the body's proportions)
    positions : (F, J, 3) world joint positions, metres
    frames : (F, J, 3, 3) global joint frames (columns: the frame's axes in world coordinates)
    jacobian : (F, J, 3, P) d positions / d parameters, or None (no derivatives asked)
    dof_axes : (F, 3 + D, 3) world axis of every rotation dof (root rotation first), or None
    n_offsets : how many of the P columns are rest offsets (0, or 3 (J - 1), the last ones)
    """

    skeleton: Skeleton
    positions: NDArray
    frames: NDArray
    jacobian: NDArray | None = None
    dof_axes: NDArray | None = None
    n_offsets: int = 0

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_parameters(self) -> int:
        """P, the Jacobians' last dimension (0 without derivatives)."""
        return 0 if self.jacobian is None else self.jacobian.shape[-1]

    @property
    def n_pose(self) -> int:
        """6 + D: the pose parameters among the P columns (the offsets follow)."""
        return 6 + self.skeleton.n_dofs

    def select(self, index: NDArray | slice) -> PosedBody:
        """The same body in some of its frames (``index`` into the F frames)."""

        def pick(a: NDArray | None) -> NDArray | None:
            return None if a is None else a[index]

        return PosedBody(
            self.skeleton,
            self.positions[index],
            self.frames[index],
            pick(self.jacobian),
            pick(self.dof_axes),
            self.n_offsets,
        )

    @cached_property
    def rotation_jacobian(self) -> NDArray:
        """(F, J, 3, P): per parameter, the angular velocity (world) of each joint frame —
        d frames[t, j] / d p = [w]x frames[t, j] with w this column. Translations and offsets
        do not turn a frame (zero columns)."""
        if self.dof_axes is None or self.jacobian is None:
            raise ValueError("this posed body was computed without derivatives")
        skel = self.skeleton
        start = skel.kernel_arrays()[3]
        owner = np.repeat(np.arange(skel.n_joints), np.diff(start))  # joint of each rotation dof
        turns = skel.descendants[owner].T  # (J, n_rot): dof k turns frame j
        out = np.zeros(self.jacobian.shape)
        out[..., 3 : 3 + len(owner)] = np.einsum("jk,fkc->fjck", turns, self.dof_axes)
        return out

    def attached(self, joint: int, local: ArrayLike) -> tuple[NDArray, NDArray | None]:
        """World positions (F, n, 3) of points fixed in ``joint``'s frame at ``local`` (n, 3)
        (or (F, n, 3)) relative to the joint, and their Jacobian (F, n, 3, P) (None without
        derivatives): x = p_j + G_j l, dx = dp_j + w x (G_j l)."""
        loc = np.asarray(local, float)
        g = self.frames[:, joint]
        arm = np.einsum("fab,fnb->fna", g, np.broadcast_to(loc, (self.n_frames,) + loc.shape[-2:]))
        x = self.positions[:, joint, None, :] + arm
        if self.jacobian is None:
            return x, None
        w = self.rotation_jacobian[:, joint]  # (F, 3, P)
        # w x arm, per column: (F, n, 3, P)
        cross = np.stack(
            [
                w[:, None, 1] * arm[..., 2, None] - w[:, None, 2] * arm[..., 1, None],
                w[:, None, 2] * arm[..., 0, None] - w[:, None, 0] * arm[..., 2, None],
                w[:, None, 0] * arm[..., 1, None] - w[:, None, 1] * arm[..., 0, None],
            ],
            axis=2,
        )
        return x, self.jacobian[:, joint, None] + cross


def pose_body(
    skel: Skeleton,
    root_position: ArrayLike,
    root_rotation: ArrayLike,
    angles: ArrayLike,
    with_jacobian: bool = False,
    with_offsets: bool = False,
) -> PosedBody:
    """Pose ``skel`` in F frames: root translation (F, 3), root Euler angles (F, 3) (in
    ``skel.root_axes`` product order) and joint angles (F, D). ``with_offsets`` adds the
    derivatives with respect to the rest offsets (the parent (BVH) convention only)."""
    a = np.atleast_2d(np.asarray(angles, float))
    if a.ndim != 2 or a.shape[1] != skel.n_dofs:
        raise ValueError(f"angles have shape {np.shape(angles)}, expected (F, {skel.n_dofs})")
    n = len(a)
    t = np.broadcast_to(np.asarray(root_position, float), (n, 3))
    r = np.broadcast_to(np.asarray(root_rotation, float), (n, 3))
    q = np.concatenate([r, a], axis=1)
    pos, glob, jac, axes = run_kinematics(skel.kernel_arrays(), t, q, with_jacobian)
    n_off = 0
    if with_jacobian and with_offsets:
        assert jac is not None
        jac = np.concatenate([jac, offset_jacobian(skel, glob)], axis=-1)
        n_off = 3 * (skel.n_joints - 1)
    return PosedBody(skel, pos, glob, jac, axes, n_off)


def offset_jacobian(skel: Skeleton, frames: NDArray) -> NDArray:
    """d positions / d rest offsets of the non-root joints, (..., J, 3, 3 (J - 1)).

    ``frames`` are the global joint frames (..., J, 3, 3). With the BVH convention a joint sits
    at its parent plus the parent's frame times its offset, so offset j moves joint j and
    everything below it by the parent's frame.
    """
    if skel.convention != "parent":
        raise ValueError("offset derivatives need a skeleton with the parent (BVH) convention")
    batch = frames.shape[:-3]
    n = skel.n_joints
    out = np.zeros(batch + (n, 3, 3 * (n - 1)))
    for j in range(1, n):
        p = int(skel.parents[j])
        out[..., j, :, :] = out[..., p, :, :]
        out[..., j, :, 3 * (j - 1) : 3 * j] = frames[..., p, :, :]
    return out
