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

    def without_leading_rest_frame(self, factor: float = 3.0, max_frames: int = 30) -> Motion:
        """Drop an artificial rest pose at the start and the frames that blend out of it.

        The cgspeed BVH conversions prepend a T-pose frame and blend from it into the capture
        over a few frames, where joints jump tens of centimetres per frame. Leading frames
        whose largest joint step exceeds ``factor`` times the median step of the motion (and
        1 cm) are dropped, up to ``max_frames``; a motion without such a start is returned as is.
        """
        if len(self) < 3:
            return self
        p = forward(self.skeleton, self.root_position, self.root_rotation, self.angles)
        step = np.linalg.norm(np.diff(p, axis=0), axis=-1).max(axis=1)
        limit = max(factor * float(np.median(step)), 0.01)
        k = 0
        while k < min(max_frames, len(step)) and step[k] > limit:
            k += 1
        return self[k:] if k else self
