"""What an observation term is: the protocol every cue speaks, and the capabilities some add.

An observation term (eq. 8) sees, for the frames of a window or of a whole sequence, the
:class:`~eigenmotion.kinematics.PosedBody` (joint positions, joint frames and their Jacobians
with respect to the pose parameters, computed once per evaluation and shared by every term)
and returns its residuals with their Jacobian. The window, the refinement and the cues know
terms only through :class:`ObservationTerm` and the optional capabilities below; a new cue is
one new class that implements the protocol.

Capabilities (checked with ``isinstance``, all ``runtime_checkable``):

- :class:`JointObservations`: the term observes model joints directly (2D pixels, 3D points),
  so the cues read off observations (leg activity, foot speed, the hands' height) can use it;
- :class:`Locates`: the term can guess where the subject stands (the start search begins there);
- :class:`SeenByCameras`: the term's observations come through cameras, which the body must
  stay in front of;
- :class:`CompiledWindow`: the term can hand the window its arrays for the compiled
  joint-projection kernel (the hot path);
- :class:`KnownNoise`: the term's weights are its noise model, which the refinement must not
  re-estimate from the residuals;
- :class:`Coarsens`: the term has a lighter version (fewer samples) for the start search,
  which solves the first window for a whole grid of phases and headings;
- :class:`UsesEstimate`: the term's data depend on the current estimate of the frames before
  (optical flow: points of the body at t - 1 matched into frame t); the window and the
  refinement hand it that estimate and use the term it returns, whose residuals are again
  per frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from numpy.typing import NDArray

from ..cameras import Camera
from ..kinematics import PosedBody
from ..skeleton import Skeleton


@runtime_checkable
class ObservationTerm(Protocol):
    """A term of the observation energy: residuals (F, n) and Jacobian (F, n, P)."""

    @property
    def n_frames(self) -> int:
        """How many frames of observations the term holds (frames are numbered 0..)."""
        ...

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        """Whitened residuals (F, n) of ``frames`` (F,) at ``body`` (posed in those F frames),
        and their Jacobian (F, n, P) with respect to ``body``'s parameters — None when the body
        carries no derivatives. Frame f's residuals depend on frame f's parameters only."""
        ...

    def observed(self, frames: NDArray) -> NDArray:
        """(F, n) mask of the residuals that carry an observation (not missing, weight > 0)."""
        ...

    def subset(self, frames: NDArray) -> ObservationTerm:
        """The same term seeing only ``frames`` (renumbered 0..)."""
        ...


@runtime_checkable
class JointObservations(Protocol):
    """A term observing model joints directly, in its own units (pixels, metres)."""

    @property
    def joints(self) -> NDArray:
        """(K,) model joint index of each observed column."""
        ...

    def tracks(self) -> NDArray:
        """(T, K, c) the observations, NaN where missing."""
        ...

    def metres_per_unit(self, points: NDArray) -> NDArray:
        """(T, K) metres per unit of the observations near world ``points`` (T, K, 3)."""
        ...

    def heights(self) -> NDArray:
        """(T, K) each observation's height along the world's up direction (in its units;
        an image's upward direction for pixels)."""
        ...


@runtime_checkable
class Locates(Protocol):
    """A term that can guess where the subject is."""

    def locate(self, skeleton: Skeleton, frame: int) -> NDArray | None:
        """A guess of the root's world position (3,) at ``frame``, or None."""
        ...


@runtime_checkable
class SeenByCameras(Protocol):
    """A term whose observations come through cameras."""

    @property
    def cameras(self) -> tuple[Camera, ...]: ...


@runtime_checkable
class KnownNoise(Protocol):
    """A term whose weights the refinement keeps: its residuals are not observation errors of
    one spread (e.g. distances that are 0 wherever the body explains the observation, whose
    RMS says nothing about the noise)."""

    @property
    def known_noise(self) -> bool: ...


@runtime_checkable
class UsesEstimate(Protocol):
    """A term whose residuals at frame j use the estimate at frame j - 1 (held fixed)."""

    def at_estimate(self, frames: NDArray, previous: PosedBody) -> ObservationTerm:
        """The term for ``frames`` (F,) given ``previous``, the body posed at ``frames - 1``
        (F frames; ignored where a frame is 0). The returned term is asked about those
        frames only, numbered as here."""
        ...


@runtime_checkable
class Coarsens(Protocol):
    """A term that can stand in for itself, lighter, in the start search."""

    def coarse(self) -> ObservationTerm:
        """The same observations, fewer of them (the same frames and units)."""
        ...


@dataclass(frozen=True)
class ProjectionArrays:
    """What the compiled joint-projection kernel needs of a term over some frames: pixels
    ``target`` (F, K, 2) (0 where missing), square-root weights ``sqrt_w`` (F, K) (0 where
    missing), ``joints`` (K,) int64 and an undistorted pinhole camera."""

    camera: Camera
    target: NDArray
    sqrt_w: NDArray
    joints: NDArray


@runtime_checkable
class CompiledWindow(Protocol):
    """A term the window may evaluate in the compiled kernel instead of through
    :meth:`ObservationTerm.residuals` (same residuals and Jacobian, tested equal)."""

    def projection_arrays(self, frames: NDArray) -> ProjectionArrays | None:
        """The kernel's arrays for ``frames``, or None when the term's options (a robust
        loss, lens distortion) need the general path."""
        ...
