"""eigenmotion's canonical body model: the joints of the paper's skeleton.

19 points, BVH convention (a joint's rotation moves its children), Y up, facing +z, left +x,
standing with the arms hanging down at rest. Ball joints (hips, spine, chest, shoulders) are
rotation vectors (no gimbal lock, no wraps below pi); knees and elbows are hinges; ankles and
the neck have two Euler axes. The root orientation is Euler ``"yxz"`` (heading first), so a
person can turn any number of times with a continuous, unwrapped heading.
Only bone lengths differ from one subject to the next.
"""

from __future__ import annotations

import numpy as np

from ..motion import Motion
from ..skeleton import Skeleton, n_axes_dofs

# name, parent, rest direction (unit after normalising), rotation channels, default length (m)
_LAYOUT: list[tuple[str, str | None, tuple[float, float, float], str, float]] = [
    ("pelvis", None, (0, 0, 0), "yxz", 0.0),
    ("l_hip", "pelvis", (1.0, -0.8, 0.05), "v", 0.11),
    ("l_knee", "l_hip", (0, -1, 0), "x", 0.42),
    ("l_ankle", "l_knee", (0, -1, 0), "yx", 0.41),
    ("l_toe", "l_ankle", (0, -0.45, 1), "", 0.15),
    ("r_hip", "pelvis", (-1.0, -0.8, 0.05), "v", 0.11),
    ("r_knee", "r_hip", (0, -1, 0), "x", 0.42),
    ("r_ankle", "r_knee", (0, -1, 0), "yx", 0.41),
    ("r_toe", "r_ankle", (0, -0.45, 1), "", 0.15),
    ("spine", "pelvis", (0, 1, 0), "v", 0.13),
    ("chest", "spine", (0, 1, 0), "v", 0.25),
    ("neck", "chest", (0, 1, 0.1), "xz", 0.15),
    ("head", "neck", (0, 1, 0.1), "", 0.10),
    ("l_shoulder", "chest", (1, 0.2, 0), "v", 0.19),
    ("l_elbow", "l_shoulder", (0, -1, 0), "x", 0.28),
    ("l_wrist", "l_elbow", (0, -1, 0), "", 0.25),
    ("r_shoulder", "chest", (-1, 0.2, 0), "v", 0.19),
    ("r_elbow", "r_shoulder", (0, -1, 0), "x", 0.28),
    ("r_wrist", "r_elbow", (0, -1, 0), "", 0.25),
]

CANONICAL_JOINTS: tuple[str, ...] = tuple(row[0] for row in _LAYOUT)
PARENTS = np.array([-1 if row[1] is None else CANONICAL_JOINTS.index(row[1]) for row in _LAYOUT])
DIRECTIONS = np.array([np.array(row[2], float) / max(np.linalg.norm(row[2]), 1e-12) for row in _LAYOUT])
DEFAULT_LENGTHS = np.array([row[4] for row in _LAYOUT])
AXES = tuple(row[3] for row in _LAYOUT)

# Loose anatomical limits (radians) of the hinges, used as soft bounds by fitting and tracking.
HINGE_LIMITS = {"l_knee": (-0.2, 2.8), "r_knee": (-0.2, 2.8), "l_elbow": (-2.8, 0.2), "r_elbow": (-2.8, 0.2)}


def canonical_skeleton(lengths: np.ndarray | None = None) -> Skeleton:
    """The canonical skeleton with the given bone lengths (shape (19,), metres; entry 0 unused)."""
    ln = DEFAULT_LENGTHS if lengths is None else np.asarray(lengths, dtype=float)
    if ln.shape != (len(CANONICAL_JOINTS),):
        raise ValueError(f"lengths must have shape ({len(CANONICAL_JOINTS)},), got {ln.shape}")
    if np.any(ln[1:] <= 0) or not np.all(np.isfinite(ln)):
        raise ValueError("bone lengths must be positive and finite")
    limits = []
    for name, axes in zip(CANONICAL_JOINTS[1:], AXES[1:], strict=True):
        n = n_axes_dofs(axes)
        limits.extend([HINGE_LIMITS.get(name, (-np.inf, np.inf))] * n)
    return Skeleton(
        names=CANONICAL_JOINTS,
        parents=PARENTS,
        offsets=DIRECTIONS * ln[:, None],
        joint_axes=AXES,
        limits=np.array(limits),
        convention="parent",
        family="canonical",
    )


def bone_lengths_of(skeleton: Skeleton) -> np.ndarray:
    """The per-joint lengths of a canonical skeleton (inverse of :func:`canonical_skeleton`)."""
    if skeleton.names != CANONICAL_JOINTS:
        raise ValueError("not a canonical skeleton")
    return skeleton.bone_lengths()


def _mirror_plan(skeleton) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the joint-angle vector of a canonical skeleton: the source index and sign of each
    mirrored dof, and the joint each joint trades places with."""
    names = list(skeleton.names)
    partner = np.array(
        [
            names.index("r_" + n[2:]) if n.startswith("l_") else names.index("l_" + n[2:]) if n.startswith("r_") else i
            for i, n in enumerate(names)
        ]
    )
    source, sign = [], []
    for j in range(1, len(names)):
        axes, k = skeleton.joint_axes[j], partner[j]
        first = skeleton.dof_start[k]
        if axes == "v":  # reflecting x: the rotation vector (vx, vy, vz) becomes (vx, -vy, -vz)
            source += [first, first + 1, first + 2]
            sign += [1.0, -1.0, -1.0]
        else:  # an Euler axis: x angles keep their sign, y and z angles change it
            source += [first + c for c in range(len(axes))]
            sign += [1.0 if a == "x" else -1.0 for a in axes]
    return np.array(source, int), np.array(sign), partner


def mirror_motion(motion: Motion) -> Motion:
    """The motion reflected through the body's sagittal plane (world x -> -x), left and right
    traded: what the same person would do with the other foot leading. Its joint positions are
    exactly the original's reflected, with each l_/r_ pair swapped (on the mirrored skeleton:
    offsets reflected and traded too). Canonical skeletons only."""
    skel = motion.skeleton
    if skel.family != "canonical":
        raise ValueError("mirroring needs a motion on the canonical body model (retarget it first)")
    source, sign, partner = _mirror_plan(skel)
    flip = np.array([-1.0, 1.0, 1.0])
    offsets = skel.offsets[partner] * flip
    limits = skel.limits[source] if skel.limits is not None else None
    if limits is not None:  # a negated axis has mirrored bounds
        limits = np.where(sign[:, None] > 0, limits, -limits[:, ::-1])
    mirrored = skel.replace(offsets=offsets, limits=limits)
    root_sign = np.array([1.0 if a == "x" else -1.0 for a in skel.root_axes])
    return Motion(
        mirrored,
        motion.root_position * flip,
        motion.root_rotation * root_sign,
        motion.angles[:, source] * sign,
        fps=motion.fps,
        source=motion.source,
    )
