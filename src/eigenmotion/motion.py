"""``Motion``: a skeleton plus per-frame root pose and joint angles."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .kinematics import forward
from .skeleton import Skeleton


def _frozen(a, shape_tail: tuple[int, ...], name: str) -> NDArray:
    arr = np.array(a, dtype=float, copy=True)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ValueError(f"{name} has shape {arr.shape}, expected (T, {', '.join(map(str, shape_tail))})")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise ValueError(f"{name} holds NaN or inf (first at frame {bad})")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Motion:
    """A motion: what every reader returns.

    Parameters
    ----------
    skeleton : Skeleton
    root_position : array_like, shape (T, 3)
        Root translation per frame, metres.
    root_rotation : array_like, shape (T, 3)
        Root Euler angles per frame, radians, in ``skeleton.root_axes`` product order.
    angles : array_like, shape (T, D)
        Joint angles per frame, radians, in ``skeleton.dof_names`` order.
    fps : float
        Frames per second.
    source : str, optional
        Where the motion came from (a file path).
    """

    skeleton: Skeleton
    root_position: NDArray[np.float64]
    root_rotation: NDArray[np.float64]
    angles: NDArray[np.float64]
    fps: float
    source: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "root_position", _frozen(self.root_position, (3,), "root_position"))
        object.__setattr__(self, "root_rotation", _frozen(self.root_rotation, (3,), "root_rotation"))
        object.__setattr__(self, "angles", _frozen(self.angles, (self.skeleton.n_dofs,), "angles"))
        n = len(self.angles)
        if len(self.root_position) != n or len(self.root_rotation) != n:
            raise ValueError("root_position, root_rotation and angles must have the same number of frames")
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps must be positive, got {self.fps}")
        object.__setattr__(self, "fps", float(self.fps))

    def __len__(self) -> int:
        return len(self.angles)

    def __getitem__(self, index: slice) -> Motion:
        """Frames ``index`` (a slice) as a new Motion."""
        if not isinstance(index, slice):
            raise TypeError("Motion supports slicing only, e.g. motion[10:50]")
        return replace(
            self,
            root_position=self.root_position[index],
            root_rotation=self.root_rotation[index],
            angles=self.angles[index],
            fps=self.fps / (index.step or 1),
        )

    @property
    def joint_names(self) -> list[str]:
        return list(self.skeleton.names)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return max(len(self) - 1, 0) / self.fps

    def pose_vectors(self) -> NDArray[np.float64]:
        """Per frame ``[root_position, root_rotation, angles]``, shape (T, 6 + D)."""
        return np.concatenate([self.root_position, self.root_rotation, self.angles], axis=1)

    def positions(self) -> NDArray[np.float64]:
        """World joint positions, metres, shape (T, J, 3), in ``joint_names`` order."""
        return forward(self.skeleton, self.root_position, self.root_rotation, self.angles)

    def without_leading_rest_frame(self, jump_m: float = 0.05) -> Motion:
        """Drop frame 0 when it is an artificial rest pose (as the cgspeed BVH conversions add).

        Frame 0 counts as artificial when some joint jumps more than ``jump_m`` to frame 1
        while the next frame-to-frame motion is ten times smaller.
        """
        if len(self) < 3:
            return self
        p = forward(self.skeleton, self.root_position[:3], self.root_rotation[:3], self.angles[:3])
        d01 = float(np.linalg.norm(p[1] - p[0], axis=-1).max())
        d12 = float(np.linalg.norm(p[2] - p[1], axis=-1).max())
        return self[1:] if d01 > jump_m and d01 > 10 * d12 else self
