"""Retargeting: fit the canonical body model to a source motion's 3D joint positions.

Per subject, bone lengths are the median distances between the mapped source points, and the
rest directions of the bones are the source's own rest posture (:func:`rest_skeleton`); per
frame, the root pose and joint angles minimise the squared distance between canonical and
source points (batched Levenberg-Marquardt over all frames with the analytic kinematic
Jacobian), with soft hinge limits; frames left with a large error are solved again
warm-started from their neighbour.

Why the source's rest posture: a joint angle is a rotation away from its bone's rest
direction, and a rest direction is a convention, not something the points show (turning a
joint's frame and its children's offsets together moves no point). Every file family carries
its convention in its own rest pose (the posture of all-zero angles), and motion converted
from one family to another keeps the joint rotations relative to those rest poses, not the
joint positions: the cgspeed Daz-friendly BVH family puts the hip joints at the height of its
root (the CMU ASF root sits 10 cm above them), its head point between the eyes, 45 degrees in
front of the head joint, and bends its rest elbows by 17 degrees, yet a subject's pelvis and
knee rotations are the same in both families. Fitted to one fixed template, each family's
rest geometry was absorbed by a different frame at every joint (the cgspeed pelvis came out
pitched about 25 degrees against the ASF one, the chest 30-40, every child compensating),
and the first eigen-motion of a model learned from both families separated the families.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..kinematics import forward, forward_with_frames, forward_with_jacobian
from ..motion import Motion
from ..rotations import matrix_to_euler
from ..skeleton import Skeleton
from .canonical import CANONICAL_JOINTS, DIRECTIONS, canonical_skeleton
from .families import point_groups


@dataclass(frozen=True)
class RetargetResult:
    """A motion on the canonical skeleton and how well it matches the source points.

    Attributes
    ----------
    motion : Motion
        The canonical-skeleton motion (same frames and fps as the source).
    family : str
        Source skeleton family.
    error_mm : ndarray, shape (T, 19)
        Distance between each canonical joint and its source point, millimetres.
    """

    motion: Motion
    family: str
    error_mm: NDArray[np.float64]

    @property
    def mean_error_mm(self) -> float:
        return float(self.error_mm.mean())


def source_points(motion: Motion, family: str | None = None) -> tuple[str, NDArray]:
    """The source's positions of the canonical joints, shape (T, 19, 3)."""
    fam, groups = point_groups(motion.skeleton, family)
    pos = motion.positions()
    return fam, np.stack([pos[:, g].mean(axis=1) for g in groups], axis=1)


def estimate_lengths(points: NDArray) -> NDArray:
    """Per canonical joint, the median distance to its parent over all frames (metres)."""
    skel = canonical_skeleton()
    lengths = np.zeros(len(CANONICAL_JOINTS))
    for j in range(1, len(CANONICAL_JOINTS)):
        d = np.linalg.norm(points[:, j] - points[:, skel.parents[j]], axis=-1)
        lengths[j] = max(float(np.median(d)), 1e-3)
    return lengths


def _axis_frames() -> NDArray:
    """The 24 rotations that permute the coordinate axes (with signs), shape (24, 3, 3)."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            m = np.zeros((3, 3))
            m[np.arange(3), perm] = signs
            if np.linalg.det(m) > 0:
                out.append(m)
    return np.array(out)


_AXIS_FRAMES = _axis_frames()
# Limbs turned at their first joint so that one bone (named by its end) hangs as in the template:
# the shin of a leg, the upper arm of an arm (see rest_skeleton).
_LIMBS = {
    "l_hip": ("l_ankle", ("l_knee", "l_ankle", "l_toe")),
    "r_hip": ("r_ankle", ("r_knee", "r_ankle", "r_toe")),
    "l_shoulder": ("l_elbow", ("l_elbow", "l_wrist")),
    "r_shoulder": ("r_elbow", ("r_elbow", "r_wrist")),
}
# A bone's rest direction is the source's where the source's rest pose is a plausible one (the
# posture the template draws: standing, limbs lowered) and the template's beyond this angle.
REST_TOLERANCE_DEG = 60.0
# The source's rest frame is taken to be its coordinate axes when the rest pose (hip line,
# trunk) is within this angle of them, and the rest pose's own hip line and trunk otherwise.
REST_FRAME_TOLERANCE_DEG = 30.0


def _frame_of(x: NDArray, up: NDArray) -> NDArray:
    """Rotation with columns x (normalised), up made orthogonal to x, and their cross product."""
    x = x / (np.linalg.norm(x, axis=-1, keepdims=True) + 1e-12)
    y = up - (up * x).sum(-1, keepdims=True) * x
    y = y / (np.linalg.norm(y, axis=-1, keepdims=True) + 1e-12)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def _turn(a: NDArray, b: NDArray) -> NDArray:
    """The smallest rotation taking direction ``a`` to direction ``b``."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)  # half a turn about an axis normal to a
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def rest_points(source: Skeleton, family: str | None = None) -> NDArray:
    """The source's rest pose (all angles zero) at the canonical joints, shape (19, 3)."""
    _, groups = point_groups(source, family)
    rest = source.rest_positions()
    return np.stack([rest[g].mean(axis=0) for g in groups])


def rest_skeleton(source: Skeleton, lengths: NDArray, family: str | None = None) -> Skeleton:
    """The canonical skeleton whose zero pose is the source's own rest posture.

    The source's rest pose, at the canonical joints, is expressed in its rest frame (the
    source's coordinate axes that are nearest its hip line and trunk: the root's own frame),
    each leg and arm is turned at its first joint so that one of its bones hangs along the
    template's direction (a T-pose's arms come down; the bends within a limb stay), and each
    bone takes that rest direction with the given length. The bone that hangs is the shin of a
    leg and the upper arm of an arm: with those, one subject's walks in the CMU ASF and cgspeed
    Daz families agree (hip flexion within 1 degree; turning the thigh instead leaves the Daz
    rest pose's 7.6-degree knee bend as 7 degrees more hip flexion, found on subject 07 and the
    same on subject 02). A bone whose direction is more than
    :data:`REST_TOLERANCE_DEG` from the template's (no rest pose of a standing person) keeps the
    template's; so does every bone when the source has no usable rest pose.
    """
    idx = CANONICAL_JOINTS.index
    template = canonical_skeleton(lengths)
    rest = rest_points(source, family)
    rest = rest - rest[idx("pelvis")]
    hips = 0.5 * (rest[idx("l_hip")] + rest[idx("r_hip")])
    shoulders = 0.5 * (rest[idx("l_shoulder")] + rest[idx("r_shoulder")])
    across, up = rest[idx("l_hip")] - rest[idx("r_hip")], shoulders - hips
    if not np.all(np.isfinite(rest)) or min(np.linalg.norm(across), np.linalg.norm(up)) < 1e-6:
        return template
    frame = _frame_of(across, up)
    nearest = _AXIS_FRAMES[int(np.argmax(np.einsum("kij,ij->k", _AXIS_FRAMES, frame)))]
    cos = np.clip((np.trace(nearest.T @ frame) - 1.0) / 2.0, -1.0, 1.0)
    if np.degrees(np.arccos(cos)) <= REST_FRAME_TOLERANCE_DEG:
        frame = nearest
    rest = rest @ frame  # coordinates along the rest frame's axes
    for first, (hanging, chain) in _LIMBS.items():
        base = rest[idx(first)]
        end = idx(hanging)
        turn = _turn(rest[end] - rest[template.parents[end]], DIRECTIONS[end])
        for joint in chain:
            rest[idx(joint)] = base + turn @ (rest[idx(joint)] - base)
    offsets = template.offsets.copy()
    limit = np.cos(np.radians(REST_TOLERANCE_DEG))
    for j in range(1, len(CANONICAL_JOINTS)):
        bone = rest[j] - rest[template.parents[j]]
        norm = np.linalg.norm(bone)
        if norm > 1e-6 and float(np.dot(bone / norm, DIRECTIONS[j])) >= limit:
            offsets[j] = bone / norm * lengths[j]
    return template.replace(offsets=offsets)


def initial_root(points: NDArray) -> tuple[NDArray, NDArray]:
    """Root position and ``"yxz"`` Euler orientation from the hip line and the spine."""
    idx = CANONICAL_JOINTS.index
    x = points[:, idx("l_hip")] - points[:, idx("r_hip")]
    up = points[:, idx("spine")] - points[:, idx("pelvis")]
    x /= np.linalg.norm(x, axis=-1, keepdims=True) + 1e-12
    y = up - (up * x).sum(-1, keepdims=True) * x
    y /= np.linalg.norm(y, axis=-1, keepdims=True) + 1e-12
    z = np.cross(x, y)
    rot = np.stack([x, y, z], axis=-1)
    return points[:, idx("pelvis")].copy(), np.unwrap(matrix_to_euler(rot, "yxz"), axis=0)


def _limit_residuals(skel: Skeleton, x: NDArray, weight: float) -> tuple[NDArray, NDArray]:
    lo, hi = skel.limits[:, 0], skel.limits[:, 1]
    a = x[:, 6:]
    below = np.where(a < lo, a - lo, 0.0)
    above = np.where(a > hi, a - hi, 0.0)
    r = weight * (below + above)
    jd = weight * ((a < lo) | (a > hi)).astype(float)
    return r, jd


def fit_pose_batch(
    skel: Skeleton,
    targets: NDArray,
    x0: NDArray,
    weights: NDArray | None = None,
    iterations: int = 40,
    angle_prior: float = 1e-3,
    limit_weight: float = 1.0,
) -> tuple[NDArray, NDArray]:
    """Least-squares pose per frame (independent frames, solved together).

    Parameters
    ----------
    skel : Skeleton
    targets : ndarray, shape (T, J, 3)
        Wanted joint positions (NaN = no constraint on that joint).
    x0 : ndarray, shape (T, 6 + D)
        Starting pose vectors ``[root position, root rotation, angles]``.
    weights : ndarray, shape (J,), optional
        Per-joint weights.

    Returns
    -------
    x : ndarray, shape (T, 6 + D)
    rms : ndarray, shape (T,)
        Root-mean-square joint distance at the solution, metres.
    """
    n_frames, n_par = x0.shape
    valid = np.isfinite(targets).all(axis=-1)
    w = np.ones(skel.n_joints) if weights is None else np.asarray(weights, float)
    wj = (valid * w[None, :])[..., None]  # (T, J, 1)
    tgt = np.where(np.isfinite(targets), targets, 0.0)
    prior = np.sqrt(angle_prior)

    def residuals(x: NDArray, with_jac: bool):
        if with_jac:
            pos, jac = forward_with_jacobian(skel, x[:, :3], x[:, 3:6], x[:, 6:])
        else:
            pos, jac = forward(skel, x[:, :3], x[:, 3:6], x[:, 6:]), None
        r_pos = ((pos - tgt) * np.sqrt(wj)).reshape(n_frames, -1)
        r_lim, jd = _limit_residuals(skel, x, limit_weight)
        r = np.concatenate([r_pos, prior * x[:, 6:], r_lim], axis=1)
        if not with_jac:
            return r, None
        assert jac is not None
        j_pos = (jac * np.sqrt(wj)[..., None]).reshape(n_frames, -1, n_par)
        d = skel.n_dofs
        j_extra = np.zeros((n_frames, 2 * d, n_par))
        j_extra[:, np.arange(d), 6 + np.arange(d)] = prior
        j_extra[:, d + np.arange(d), 6 + np.arange(d)] = jd
        return r, np.concatenate([j_pos, j_extra], axis=1)

    x = x0.copy()
    mu = np.full(n_frames, 1e-3)
    r, jac = residuals(x, True)
    cost = (r**2).sum(1)
    eye = np.eye(n_par)
    for _ in range(iterations):
        assert jac is not None
        jt = np.swapaxes(jac, 1, 2)
        h = jt @ jac
        g = (jt @ r[..., None])[..., 0]
        damp = mu[:, None, None] * (h * eye + 1e-9 * eye)
        step = -np.linalg.solve(h + damp, g[..., None])[..., 0]
        x_new = x + step
        r_new, _ = residuals(x_new, False)
        cost_new = (r_new**2).sum(1)
        better = cost_new < cost
        x[better] = x_new[better]
        mu = np.where(better, mu / 3.0, mu * 4.0).clip(1e-9, 1e9)
        if not better.any() and mu.min() >= 1e8:
            break
        r, jac = residuals(x, True)
        cost = (r**2).sum(1)
        if np.all(np.abs(step).max(1) < 1e-8):
            break
    pos = forward_with_jacobian(skel, x[:, :3], x[:, 3:6], x[:, 6:])[0]
    d2 = np.where(valid, ((pos - tgt) ** 2).sum(-1), 0.0)
    rms = np.sqrt(d2.sum(1) / np.maximum(valid.sum(1), 1))
    return x, rms


ANATOMICAL_PRIOR_FRAMES = 20.0  # offsets pulled towards the template: angles mean the same in every trial
EXACT_PRIOR_FRAMES = 1.0  # offsets from the data (a guard for very short motions)


def refine_offsets(
    skel: Skeleton,
    x: NDArray,
    points: NDArray,
    prior_frames: float = ANATOMICAL_PRIOR_FRAMES,
    toward: NDArray | None = None,
) -> Skeleton:
    """Rest offsets that best explain the source points given the fitted joint frames.

    With the frames fixed, each offset is linear in the data: the mean over frames of the
    source bone vector expressed in the parent's frame, pulled by ``prior_frames``
    pseudo-frames towards ``toward`` (J, 3) (by default the skeleton's own offsets).
    """
    _, glob = forward_with_frames(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    target = skel.offsets if toward is None else np.asarray(toward, float)
    offsets = skel.offsets.copy()
    for j in range(1, skel.n_joints):
        p = skel.parents[j]
        local = np.einsum("tba,tb->ta", glob[:, p], points[:, j] - points[:, p])
        offsets[j] = (local.sum(0) + prior_frames * target[j]) / (len(local) + prior_frames)
    return skel.replace(offsets=offsets)


FLIP_RAD = np.radians(45.0)  # a joint angle that changes more between frames has left its branch
FLIP_TOLERANCE_M = 0.001  # the continuous solution may explain a frame this much worse (rms)


def _follow_branches(skel: Skeleton, pts: NDArray, x: NDArray, rms: NDArray) -> None:
    """Make the joint angles continuous where the fit of a frame jumped to another solution.

    Frames are solved independently, and near a singular posture (a straight arm's twist, an
    ankle's Euler axes in line) a frame can land on another branch that places the joints
    almost as well (or, at the start of a motion, one that places them worse) with angles tens
    of degrees away: a spike in the angles that the points do not have. Sweeping forwards and
    then backwards, a frame whose angles jump by more than :data:`FLIP_RAD` from its
    predecessor's in the sweep is solved again from the predecessor's solution, and takes it
    unless it explains the points :data:`FLIP_TOLERANCE_M` worse. In place.
    """
    n = len(x)
    for order in (range(1, n), range(n - 2, -1, -1)):
        for t in order:
            prev = t - 1 if order.step == 1 else t + 1
            if np.abs(x[t, 6:] - x[prev, 6:]).max() <= FLIP_RAD:
                continue
            start = x[prev : prev + 1].copy()
            start[0, :3] = x[t, :3]
            start[0, 3:6] = x[t, 3:6] + np.round((x[prev, 3:6] - x[t, 3:6]) / (2 * np.pi)) * 2 * np.pi
            xt, rt = fit_pose_batch(skel, pts[t : t + 1], start, iterations=60)
            if rt[0] <= rms[t] + FLIP_TOLERANCE_M:
                x[t], rms[t] = xt[0], rt[0]


def retarget(
    motion: Motion, family: str | None = None, skeleton: Skeleton | None = None, exact: bool = False
) -> RetargetResult:
    """Fit the canonical body model to ``motion`` (any supported family).

    The bones' rest directions start as the source's own rest posture (:func:`rest_skeleton`),
    so that a joint angle means the same rotation in every family. Two uses then want two
    kinds of offsets. Learning compares joint angles across trials, so by default the offsets
    stay near that rest posture (2 rounds, ``ANATOMICAL_PRIOR_FRAMES``). Tracking a person with
    their own body wants the offsets that reproduce their joints best (``exact=True``: 4
    rounds, ``EXACT_PRIOR_FRAMES``): a few millimetres of systematic mismatch, which a monocular
    tracker turns into centimetres of depth (the body looks a little too big or too small).
    Both start from the same rest posture, so their angles agree (to a degree or two).

    Parameters
    ----------
    motion : Motion
    family : str, optional
        Force a family of :data:`FAMILY_MAPS` instead of detecting it.
    skeleton : Skeleton, optional
        A canonical skeleton to use as is (e.g. the subject's from another trial); by default
        bone lengths and offsets are estimated from this motion.
    exact : bool
        Offsets fitted to the data rather than kept near the source's rest posture (see above).

    Raises
    ------
    MotionFileError
        When the skeleton matches no supported family.
    """
    fam, pts = source_points(motion, family)
    skel = rest_skeleton(motion.skeleton, estimate_lengths(pts), fam) if skeleton is None else skeleton
    rest = skel.offsets
    root_pos, root_rot = initial_root(pts)
    x0 = np.concatenate([root_pos, root_rot, np.zeros((len(pts), skel.n_dofs))], axis=1)
    # body shape from every `stride`-th frame, then every frame warm-started from the nearest one
    stride = max(1, len(pts) // 100)
    sub = slice(None, None, stride)
    xs, _ = fit_pose_batch(skel, pts[sub], x0[sub])
    rounds, prior = (4, EXACT_PRIOR_FRAMES) if exact else (2, ANATOMICAL_PRIOR_FRAMES)
    for _ in range(rounds if skeleton is None else 0):
        skel = refine_offsets(skel, xs, pts[sub], prior, toward=rest)
        xs, _ = fit_pose_batch(skel, pts[sub], xs, iterations=15)
    nearest = np.minimum(np.round(np.arange(len(pts)) / stride).astype(int), len(xs) - 1)
    x = xs[nearest]
    x[:, :3] = root_pos
    x, rms = fit_pose_batch(skel, pts, x, iterations=15)
    # frames that ended far worse than typical: solve again from the neighbour's solution
    bad = np.flatnonzero(rms > 3.0 * np.median(rms) + 0.005)
    for t in bad:
        src = int(t) - 1 if t > 0 else min(int(t) + 1, len(x) - 1)
        start = x[src : src + 1].copy()
        start[0, :3] = root_pos[t]
        xt, rt = fit_pose_batch(skel, pts[t : t + 1], start, iterations=60)
        if rt[0] < rms[t]:
            x[t], rms[t] = xt[0], rt[0]
    x[:, 3:6] = np.unwrap(x[:, 3:6], axis=0)
    _follow_branches(skel, pts, x, rms)
    out = Motion(skel, x[:, :3], x[:, 3:6], x[:, 6:], fps=motion.fps, source=motion.source)
    err = np.linalg.norm(out.positions() - pts, axis=-1) * 1000.0
    return RetargetResult(out, fam, err)
