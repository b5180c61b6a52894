"""Retargeting: fit the canonical body model to a source motion's 3D joint positions.

Per subject, bone lengths are the median distances between the mapped source points; per
frame, the root pose and joint angles minimise the squared distance between canonical and
source points (batched Levenberg-Marquardt over all frames with the analytic kinematic
Jacobian), with soft hinge limits; frames left with a large error are solved again
warm-started from their neighbour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..kinematics import forward, forward_with_frames, forward_with_jacobian
from ..motion import Motion
from ..rotations import matrix_to_euler
from ..skeleton import Skeleton
from .canonical import CANONICAL_JOINTS, canonical_skeleton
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
    skel: Skeleton, x: NDArray, points: NDArray, prior_frames: float = ANATOMICAL_PRIOR_FRAMES
) -> Skeleton:
    """Rest offsets that best explain the source points given the fitted joint frames.

    With the frames fixed, each offset is linear in the data: the mean over frames of the
    source bone vector expressed in the parent's frame, pulled towards the template by
    ``prior_frames`` pseudo-frames.
    """
    _, glob = forward_with_frames(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    offsets = skel.offsets.copy()
    for j in range(1, skel.n_joints):
        p = skel.parents[j]
        local = np.einsum("tba,tb->ta", glob[:, p], points[:, j] - points[:, p])
        offsets[j] = (local.sum(0) + prior_frames * skel.offsets[j]) / (len(local) + prior_frames)
    return skel.replace(offsets=offsets)


def retarget(
    motion: Motion, family: str | None = None, skeleton: Skeleton | None = None, exact: bool = False
) -> RetargetResult:
    """Fit the canonical body model to ``motion`` (any supported family).

    Two uses want two kinds of offsets. Learning compares joint angles across trials, and an
    angle means something only relative to its bone's rest direction, so by default the
    offsets are pulled towards the template's (2 rounds, ``ANATOMICAL_PRIOR_FRAMES``): the
    same motion gives the same angles in every trial and family. Tracking a person with
    their own body wants the offsets that reproduce their joints best (``exact=True``: 4
    rounds, ``EXACT_PRIOR_FRAMES``): e.g. the template's hip directions differ from a real
    pelvis by tens of degrees, a few millimetres of systematic mismatch that a monocular
    tracker turns into centimetres of depth (the body looks a little too big or too small).

    Parameters
    ----------
    motion : Motion
    family : str, optional
        Force a family of :data:`FAMILY_MAPS` instead of detecting it.
    skeleton : Skeleton, optional
        A canonical skeleton to use as is (e.g. the subject's from another trial); by default
        bone lengths and offsets are estimated from this motion.
    exact : bool
        Offsets fitted to the data rather than kept near the template (see above).

    Raises
    ------
    MotionFileError
        When the skeleton matches no supported family.
    """
    fam, pts = source_points(motion, family)
    skel = canonical_skeleton(estimate_lengths(pts)) if skeleton is None else skeleton
    root_pos, root_rot = initial_root(pts)
    x0 = np.concatenate([root_pos, root_rot, np.zeros((len(pts), skel.n_dofs))], axis=1)
    # body shape from every `stride`-th frame, then every frame warm-started from the nearest one
    stride = max(1, len(pts) // 100)
    sub = slice(None, None, stride)
    xs, _ = fit_pose_batch(skel, pts[sub], x0[sub])
    rounds, prior = (4, EXACT_PRIOR_FRAMES) if exact else (2, ANATOMICAL_PRIOR_FRAMES)
    for _ in range(rounds if skeleton is None else 0):
        skel = refine_offsets(skel, xs, pts[sub], prior)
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
    out = Motion(skel, x[:, :3], x[:, 3:6], x[:, 6:], fps=motion.fps, source=motion.source)
    err = np.linalg.norm(out.positions() - pts, axis=-1) * 1000.0
    return RetargetResult(out, fam, err)
