"""Baseline (a): no motion prior. Each frame's root pose and all joint angles are solved
directly (LM, warm-started from the previous frame) against the same observation terms, with
only the hinge limits and a weak pull towards the previous frame's angles."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..kinematics import forward, pose_body
from ..skeleton import Skeleton
from ..tracking.lm import LMOptions, levenberg_marquardt
from ..tracking.window import TrackResult


def track_no_prior(
    skel: Skeleton,
    terms: Sequence,
    x0: NDArray,
    n_frames: int,
    fps: float,
    iterations: int = 10,
    sigma_angle: float = 0.2,
) -> TrackResult:
    """Track with per-frame joint angles. ``x0`` (6 + D,) is the first frame's starting pose."""
    d = skel.n_dofs
    lo, hi = skel.limits[:, 0], skel.limits[:, 1]
    x = np.asarray(x0, float).copy()
    out = np.zeros((n_frames, 6 + d))
    cost = np.zeros(n_frames)
    iters = np.zeros(n_frames, int)
    for t in range(n_frames):
        prev = x.copy()
        frame = np.array([t])

        def fun(s: NDArray, with_jac: bool, prev=prev, frame=frame):
            q = s[None]
            body = pose_body(skel, q[:, :3], q[:, 3:6], q[:, 6:], with_jacobian=with_jac)
            res, jacs = [], []
            for term in terms:
                r, jp = term.residuals(frame, body)
                res.append(r[0])
                if with_jac:
                    jacs.append(jp[0])
            a = s[6:]
            res.append((a - prev[6:]) / sigma_angle)
            res.append(10.0 * (np.minimum(a - lo, 0) + np.maximum(a - hi, 0)))
            if not with_jac:
                return np.concatenate(res), None
            j_smooth = np.zeros((d, 6 + d))
            j_smooth[:, 6:] = np.eye(d) / sigma_angle
            j_lim = np.zeros((d, 6 + d))
            j_lim[:, 6:] = np.diag(10.0 * ((a < lo) | (a > hi)))
            return np.concatenate(res), np.concatenate([*jacs, j_smooth, j_lim])

        sol = levenberg_marquardt(fun, x, LMOptions(max_iterations=iterations))
        x = sol.x
        out[t], cost[t], iters[t] = x, sol.cost, sol.iterations
    joints = forward(skel, out[:, :3], out[:, 3:6], out[:, 6:])
    return TrackResult(
        np.zeros((n_frames, 0)), np.zeros(n_frames), out[:, :6], out[:, 6:], joints, cost, iters, skel, fps
    )
