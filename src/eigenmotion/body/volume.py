"""The body's volume: ellipsoids attached to the canonical skeleton's bones.

Each primitive turns with one joint's frame (the frame that carries its bone) and sits between
that joint and the bone's far end (its centre a blend of the two joints' positions, plus an
offset fixed in the frame), so that on a :class:`~eigenmotion.kinematics.PosedBody` it is
placed, and differentiated with respect to the pose and the body's offsets (a longer bone
moves its ellipsoid's centre), through the posed body alone.
Sizes come from the bone lengths (the long semi-axis spans the bone, overlapping the joints a
little) and from per-part girths, fractions of the body's stature, times an overall ``girth``
a user can set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..kinematics import PosedBody
from ..shape import stature as body_stature
from ..skeleton import Skeleton

OVERLAP = 1.1  # the long semi-axis: half the bone's length times this

# part name: (frame joint, far joint, (across radius x, across radius z) as fractions of stature)
# The frame joint carries the bone from itself to the far joint (the parent (BVH) convention).
PARTS: dict[str, tuple[str, str, tuple[float, float]]] = {
    "pelvis": ("pelvis", "spine", (0.085, 0.06)),
    "abdomen": ("spine", "chest", (0.08, 0.055)),
    "thorax": ("chest", "neck", (0.095, 0.06)),
    "neck": ("neck", "head", (0.025, 0.025)),
    "l_thigh": ("l_hip", "l_knee", (0.04, 0.04)),
    "l_shin": ("l_knee", "l_ankle", (0.028, 0.028)),
    "l_foot": ("l_ankle", "l_toe", (0.026, 0.018)),
    "r_thigh": ("r_hip", "r_knee", (0.04, 0.04)),
    "r_shin": ("r_knee", "r_ankle", (0.028, 0.028)),
    "r_foot": ("r_ankle", "r_toe", (0.026, 0.018)),
    "l_upper_arm": ("l_shoulder", "l_elbow", (0.025, 0.025)),
    "l_forearm": ("l_elbow", "l_wrist", (0.02, 0.02)),
    "r_upper_arm": ("r_shoulder", "r_elbow", (0.025, 0.025)),
    "r_forearm": ("r_elbow", "r_wrist", (0.02, 0.02)),
}
HEAD_RADIUS = 0.062  # the head: a sphere-like ellipsoid above the head joint (fraction of stature)


def _frame_from_axis(axis: NDArray) -> NDArray:
    """A rotation whose first column is ``axis`` (unit), the others completing it smoothly."""
    a = axis / np.linalg.norm(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    b = np.cross(helper, a)
    b /= np.linalg.norm(b)
    return np.column_stack([a, b, np.cross(a, b)])


@dataclass(frozen=True, eq=False)
class BodyVolume:
    """K ellipsoids, each rigid in one joint's frame.

    Attributes
    ----------
    names : (K,) part names
    joints : (K,) int, the joint whose frame carries each ellipsoid
    far : (K,) int, the joint at the bone's far end (the frame's joint itself for a part on no bone)
    blend : (K,) where the centre sits between the two: (1 - blend) p_joint + blend p_far ...
    centres : (K, 3) ... plus this offset in the joint's frame, metres
    axes : (K, 3, 3) the ellipsoid's axes in that frame (columns; a rotation)
    radii : (K, 3) semi-axes along those columns, metres
    """

    names: tuple[str, ...]
    joints: NDArray
    far: NDArray
    blend: NDArray
    centres: NDArray
    axes: NDArray
    radii: NDArray

    def __post_init__(self) -> None:
        k = len(self.names)
        shapes = {"joints": (k,), "far": (k,), "blend": (k,), "centres": (k, 3), "axes": (k, 3, 3), "radii": (k, 3)}
        for name, shape in shapes.items():
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"BodyVolume.{name} must have shape {shape}, got {np.shape(getattr(self, name))}")
        if not np.all(np.asarray(self.radii) > 0):
            raise ValueError("BodyVolume.radii must be positive")

    @classmethod
    def from_skeleton(cls, skel: Skeleton, girth: float = 1.0, stature: float | None = None) -> BodyVolume:
        """The canonical body's ellipsoids sized from ``skel``'s bone lengths; across-radii are
        per-part fractions of ``stature`` (default: the skeleton's, :func:`eigenmotion.shape.stature`) times
        ``girth``."""
        if not girth > 0:
            raise ValueError(f"girth must be positive, got {girth}")
        if stature is None:
            stature = body_stature(skel)
        names, joints, fars, blend, centres, axes, radii = [], [], [], [], [], [], []
        for part, (frame, far, (rx, rz)) in PARTS.items():
            if frame not in skel.names or far not in skel.names:
                continue
            bone = skel.offsets[skel.index(far)]
            length = float(np.linalg.norm(bone))
            if length < 1e-6:
                continue
            names.append(part)
            joints.append(skel.index(frame))
            fars.append(skel.index(far))
            blend.append(0.5)
            centres.append(np.zeros(3))
            axes.append(_frame_from_axis(bone))
            radii.append([0.5 * length * OVERLAP, girth * rx * stature, girth * rz * stature])
        if "head" in skel.names:
            head = skel.index("head")
            r = girth * HEAD_RADIUS * stature
            names.append("head")
            joints.append(head)
            fars.append(head)
            blend.append(0.0)
            centres.append(np.array([0.0, 0.6 * r, 0.0]))
            axes.append(np.eye(3))
            radii.append([0.85 * r, 1.1 * r, r])
        return cls(
            tuple(names),
            np.array(joints, np.int64),
            np.array(fars, np.int64),
            np.array(blend),
            np.array(centres),
            np.array(axes),
            np.array(radii),
        )

    @property
    def n_parts(self) -> int:
        return len(self.names)

    def place(self, body: PosedBody, axes_derivatives: bool = True) -> PlacedVolume:
        """The ellipsoids on a posed body: world centres and axes, with their derivatives
        when ``body`` has them (the axes' only with ``axes_derivatives``: they are the part's
        frame turning, ``body.rotation_jacobian``, which a caller may use directly)."""
        g = body.frames[:, self.joints]  # (F, K, 3, 3)
        lam = self.blend[:, None]
        arm = np.einsum("fkab,kb->fka", g, self.centres)
        centres = (1 - lam) * body.positions[:, self.joints] + lam * body.positions[:, self.far] + arm
        axes = np.einsum("fkab,kbc->fkac", g, self.axes)
        d_centres = d_axes = None
        if body.jacobian is not None:
            w = body.rotation_jacobian[:, self.joints]  # (F, K, 3, P)
            lam4 = lam[:, :, None]
            d_centres = (1 - lam4) * body.jacobian[:, self.joints] + lam4 * body.jacobian[:, self.far]
            d_centres = d_centres + _cross_columns(w, arm)
            if axes_derivatives:
                d_axes = np.stack([_cross_columns(w, axes[..., c]) for c in range(3)], axis=-2)  # (F, K, 3, 3, P)
        return PlacedVolume(self, centres, axes, d_centres, d_axes)


def _cross_columns(w: NDArray, v: NDArray) -> NDArray:
    """w x v per column: w (..., 3, P), v (..., 3) -> (..., 3, P)."""
    return np.stack(
        [
            w[..., 1, :] * v[..., 2, None] - w[..., 2, :] * v[..., 1, None],
            w[..., 2, :] * v[..., 0, None] - w[..., 0, :] * v[..., 2, None],
            w[..., 0, :] * v[..., 1, None] - w[..., 1, :] * v[..., 0, None],
        ],
        axis=-2,
    )


@dataclass(frozen=True, eq=False)
class PlacedVolume:
    """A :class:`BodyVolume` in F posed frames.

    Attributes
    ----------
    volume : the primitives
    centres : (F, K, 3) world centres, metres
    axes : (F, K, 3, 3) world axes (columns)
    d_centres : (F, K, 3, P) d centres / d parameters, or None
    d_axes : (F, K, 3, 3, P) d axes / d parameters (column c at [..., :, c, :]), or None
    """

    volume: BodyVolume
    centres: NDArray
    axes: NDArray
    d_centres: NDArray | None = None
    d_axes: NDArray | None = None

    def ray_hits(self, origins: NDArray, directions: NDArray) -> tuple[NDArray, NDArray]:
        """Where rays first meet the body, per frame: ``origins`` and unit ``directions`` (F, n,
        3) -> (depth along the ray (F, n), inf where it misses; the part hit (F, n), -1)."""
        radii = self.volume.radii
        # in each ellipsoid's unit-sphere coordinates: y = D^-1 Q^T (x - c)
        rel = origins[:, :, None, :] - self.centres[:, None]  # (F, n, K, 3)
        y0 = np.einsum("fkac,fnka->fnkc", self.axes, rel) / radii
        dy = np.einsum("fkac,fna->fnkc", self.axes, directions) / radii
        a = np.sum(dy * dy, -1)
        b = np.sum(y0 * dy, -1)
        c = np.sum(y0 * y0, -1) - 1.0
        disc = b * b - a * c
        with np.errstate(invalid="ignore"):
            s = (-b - np.sqrt(disc)) / a
        s = np.where((disc >= 0) & (s > 0), s, np.inf)
        part = np.argmin(s, axis=-1)
        depth = np.take_along_axis(s, part[..., None], -1)[..., 0]
        return depth, np.where(np.isfinite(depth), part, -1)

    def sphere_coordinates(self, points: NDArray, parts: NDArray) -> NDArray:
        """Unit-sphere coordinates y = D^-1 Q^T (x - c) (F, n, 3) of world ``points`` (F, n, 3) in
        the ellipsoids ``parts`` (F, n): a point on the surface has |y| = 1, and keeps its y as
        the body moves."""
        c = np.take_along_axis(self.centres, parts[..., None], 1)
        q = np.take_along_axis(self.axes, parts[..., None, None], 1)
        return np.einsum("fnac,fna->fnc", q, points - c) / self.volume.radii[parts]

    def points_at(self, parts: NDArray, sphere: NDArray) -> tuple[NDArray, NDArray | None]:
        """World positions (F, n, 3) of unit-sphere coordinates ``sphere`` (F, n, 3) on the
        ellipsoids ``parts`` (F, n), and their Jacobian (F, n, 3, P) (None without derivatives):
        x = c + Q D y."""
        local = sphere * self.volume.radii[parts]
        c = np.take_along_axis(self.centres, parts[..., None], 1)
        q = np.take_along_axis(self.axes, parts[..., None, None], 1)
        x = c + np.einsum("fnac,fnc->fna", q, local)
        if self.d_centres is None or self.d_axes is None:
            return x, None
        dc = np.take_along_axis(self.d_centres, parts[..., None, None], 1)
        dq = np.take_along_axis(self.d_axes, parts[..., None, None, None], 1)
        return x, dc + np.einsum("fnacp,fnc->fnap", dq, local)
