"""The joint tree: a ``parents`` array, rest offsets and per-joint rotation channels."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .glossary import AXES

Convention = Literal["parent", "own"]


ROTVEC = "v"  # joint_axes entry of a 3-dof joint parameterised by a rotation vector


def n_axes_dofs(axes: str) -> int:
    """Number of dofs of a joint with these rotation axes (``"v"`` is a 3-dof rotation vector)."""
    return 3 if axes == ROTVEC else len(axes)


def _mat3_mul(a: NDArray, b: NDArray) -> NDArray:
    """``a @ b`` of two 3x3 matrices, summed over the inner index from first to last."""
    return a[:, 0, None] * b[None, 0, :] + a[:, 1, None] * b[None, 1, :] + a[:, 2, None] * b[None, 2, :]


def _readonly(a: NDArray) -> NDArray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Skeleton:
    """An articulated skeleton.

    Parameters
    ----------
    names : tuple of str, length J
        Joint (point) names. Index 0 is the root.
    parents : array_like of int, shape (J,)
        Parent index of each joint, ``-1`` for the root; parents come before children.
    offsets : array_like, shape (J, 3)
        Rest offset of each joint from its parent, metres (see ``convention``).
    joint_axes : tuple of str, length J
        Rotation channels of each joint in product order (``"zyx"``: ``Rz @ Ry @ Rx``);
        ``""`` for a joint without rotation; ``"v"`` for a 3-dof rotation vector
        (exponential map, ``R = exp([v]x)``), which has no gimbal lock and no angle wraps for
        rotations below pi. The root always has three distinct Euler axes.
    pre_rotations : array_like, shape (J, 3, 3), optional
        Constant frame ``A_j`` of each joint's channels: ``L_j = A_j E_j(theta) A_j^T``
        (the ASF ``axis`` line). Identity when omitted.
    limits : array_like, shape (D, 2), optional
        Lower / upper limit of each non-root dof, radians; ``(-inf, inf)`` when omitted.
    convention : {"parent", "own"}
        ``"parent"`` (BVH): an offset is rotated by the parent's frame, so a joint's rotation
        moves its children. ``"own"`` (ASF): an offset is rotated by the joint's own frame,
        so a bone's rotation moves its own distal end.
    family : str
        Free-form name of the skeleton family (``"acclaim"``, ``"bvh"``, ``"canonical"``...).
    source_unit : float
        Metres per length unit of the file the skeleton was read from (for its motion files).
    source_root_channels : tuple of str
        The file's root channel order (``("tx", "ty", "tz", "rx", "ry", "rz")`` for CMU ASF).
    """

    names: tuple[str, ...]
    parents: NDArray[np.intp]
    offsets: NDArray[np.float64]
    joint_axes: tuple[str, ...]
    # ``None`` is replaced by identities / infinite limits in __post_init__
    pre_rotations: NDArray[np.float64] = None  # type: ignore[assignment]
    limits: NDArray[np.float64] = None  # type: ignore[assignment]
    convention: Convention = "parent"
    family: str = "generic"
    source_unit: float = 1.0
    source_root_channels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.names)
        parents = np.asarray(self.parents, dtype=np.intp)
        offsets = np.asarray(self.offsets, dtype=float)
        if parents.shape != (n,):
            raise ValueError(f"parents has shape {parents.shape}, expected ({n},)")
        if offsets.shape != (n, 3):
            raise ValueError(f"offsets has shape {offsets.shape}, expected ({n}, 3)")
        if n == 0 or parents[0] != -1:
            raise ValueError("joint 0 must be the root (parent -1)")
        if np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, n)):
            raise ValueError("every non-root joint's parent must come before it")
        if len(set(self.names)) != n:
            raise ValueError("joint names must be unique")
        if len(self.joint_axes) != n:
            raise ValueError(f"joint_axes has {len(self.joint_axes)} entries, expected {n}")
        for j, (name, axes) in enumerate(zip(self.names, self.joint_axes, strict=True)):
            if axes == ROTVEC and j > 0:
                continue
            if any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
                raise ValueError(f"joint {name!r}: bad rotation axes {axes!r}")
        root_axes = self.joint_axes[0]
        if len(root_axes) != 3:
            raise ValueError(f"the root needs three rotation axes, got {root_axes!r}")
        if not np.all(np.isfinite(offsets)):
            raise ValueError("offsets contain NaN or inf")
        pre = np.broadcast_to(np.eye(3), (n, 3, 3)) if self.pre_rotations is None else self.pre_rotations
        pre = np.asarray(pre, dtype=float)
        if pre.shape != (n, 3, 3):
            raise ValueError(f"pre_rotations has shape {pre.shape}, expected ({n}, 3, 3)")
        d = sum(n_axes_dofs(a) for a in self.joint_axes[1:])
        lim = np.tile([-np.inf, np.inf], (d, 1)) if self.limits is None else np.asarray(self.limits, float)
        if lim.shape != (d, 2):
            raise ValueError(f"limits has shape {lim.shape}, expected ({d}, 2)")
        if self.convention not in ("parent", "own"):
            raise ValueError(f"convention must be 'parent' or 'own', got {self.convention!r}")
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "joint_axes", tuple(self.joint_axes))
        object.__setattr__(self, "parents", _readonly(parents))
        object.__setattr__(self, "offsets", _readonly(offsets))
        object.__setattr__(self, "pre_rotations", _readonly(pre))
        object.__setattr__(self, "limits", _readonly(lim))

    # ----------------------------------------------------------- new skeletons
    def replace(self, **fields) -> Skeleton:
        """A copy with the given fields changed (names as in the constructor); every other
        field, ``pre_rotations`` and ``convention`` included, is kept."""
        return dataclasses.replace(self, **fields)

    def scaled(self, factor: float) -> Skeleton:
        """A copy with every rest offset times ``factor`` (bone lengths scaled alike); every
        other field is kept."""
        return self.replace(offsets=self.offsets * factor)

    # ----------------------------------------------------------------- sizes
    @property
    def n_joints(self) -> int:
        return len(self.names)

    @cached_property
    def dof_start(self) -> NDArray[np.intp]:
        """Start index of each joint's non-root dofs in the angle vector, shape (J + 1,)."""
        counts = [0] + [n_axes_dofs(a) for a in self.joint_axes[1:]]
        return _readonly(np.concatenate([[0], np.cumsum(counts)]).astype(np.intp))

    @property
    def n_dofs(self) -> int:
        """D, the number of non-root joint angles."""
        return int(self.dof_start[-1])

    @property
    def root_axes(self) -> str:
        return self.joint_axes[0]

    @cached_property
    def dof_names(self) -> list[str]:
        """``"<joint>.r<axis>"`` for every non-root dof, in angle-vector order."""
        out: list[str] = []
        for n, axes in zip(self.names[1:], self.joint_axes[1:], strict=True):
            out.extend(f"{n}.v{a}" for a in AXES) if axes == ROTVEC else out.extend(f"{n}.r{a}" for a in axes)
        return out

    @cached_property
    def pose_parameter_names(self) -> list[str]:
        """Names of the Jacobian columns: root translation, root rotation, then the dofs."""
        root = self.names[0]
        return [f"{root}.t{a}" for a in AXES] + [f"{root}.r{a}" for a in self.root_axes] + self.dof_names

    @cached_property
    def dof_joint(self) -> NDArray[np.intp]:
        """Joint index owning each non-root dof, shape (D,)."""
        return _readonly(np.repeat(np.arange(self.n_joints), [0] + [n_axes_dofs(a) for a in self.joint_axes[1:]]))

    @cached_property
    def children(self) -> list[list[int]]:
        out: list[list[int]] = [[] for _ in self.names]
        for j, p in enumerate(self.parents[1:], start=1):
            out[p].append(j)
        return out

    @cached_property
    def descendants(self) -> NDArray[np.bool_]:
        """``descendants[j, i]`` is True when joint i is j or lies below j, shape (J, J)."""
        n = self.n_joints
        m = np.eye(n, dtype=bool)
        for j in range(n - 1, 0, -1):
            m[self.parents[j]] |= m[j]
        return _readonly(m)

    def index(self, name: str) -> int:
        """Index of a joint by name; a clear error for an unknown name."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"no joint named {name!r}; joints are {', '.join(self.names)}") from None

    # ------------------------------------------------------------ geometry
    def rest_positions(self) -> NDArray[np.float64]:
        """Joint positions with all angles zero and the root at the origin, shape (J, 3).

        With every angle zero a joint's local frame is ``A_j A_j^T``; the frames are chained
        down the tree and each offset is turned by the parent's frame (``"parent"``) or the
        joint's own (``"own"``). The products are formed term by term in the order the
        kinematics kernels use, so the result is exactly ``kinematics.forward`` at the zero pose.
        """
        n = self.n_joints
        pre = self.pre_rotations
        pos = np.zeros((n, 3))
        frames = np.empty((n, 3, 3))
        eye = np.eye(3)
        for j in range(n):
            p = int(self.parents[j])
            frames[j] = _mat3_mul(eye if p < 0 else frames[p], _mat3_mul(pre[j], pre[j].T))
            if p < 0:
                pos[j] = 0.0 + self.offsets[j]  # the root at the origin
                continue
            f = frames[j] if self.convention == "own" else frames[p]
            o = self.offsets[j]
            pos[j] = pos[p] + f[:, 0] * o[0] + f[:, 1] * o[1] + f[:, 2] * o[2]
        return pos

    def bone_lengths(self) -> NDArray[np.float64]:
        """Length of each joint's offset, shape (J,)."""
        return np.linalg.norm(self.offsets, axis=1)

    def kernel_arrays(self) -> tuple:
        """Flat arrays the compiled kinematics kernels take (root dofs included first)."""
        return self._kernel_arrays

    @cached_property
    def _kernel_arrays(self) -> tuple:
        counts = [n_axes_dofs(a) for a in self.joint_axes]
        start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        # axis code per dof: 0, 1, 2 for an Euler axis, 3 for a rotation-vector component
        codes = [[3, 3, 3] if axes == ROTVEC else [AXES.index(a) for a in axes] for axes in self.joint_axes]
        axis = np.array([c for cs in codes for c in cs], dtype=np.int64)
        return (
            np.ascontiguousarray(self.parents, dtype=np.int64),
            np.ascontiguousarray(self.offsets),
            np.ascontiguousarray(self.pre_rotations),
            start,
            axis,
            np.ascontiguousarray(self.descendants),
            self.convention == "own",
        )
