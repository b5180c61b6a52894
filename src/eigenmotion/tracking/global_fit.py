"""Global fit (section 6.3): one style alpha for a whole sequence, phase and root pose per frame.

This is eq. 9 with a window of f = T + 1 frames. The Jacobian has an arrow structure (alpha
touches every residual; each frame's phase and pose only its own observations and the
second-difference priors of its neighbours), so the normal equations are assembled and solved
sparse; cost grows linearly with the sequence length.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..kinematics import forward, forward_with_jacobian
from .lm import LMOptions, levenberg_marquardt
from .window import Tracker, TrackResult


def _second_difference(n: int, width: int, offset: int, n_state: int, weight: NDArray) -> sp.csr_matrix:
    """Rows w * (x_j - 2 x_{j-1} + x_{j-2}) for j = 2..n-1, each x a block of ``width`` columns."""
    rows, cols, vals = [], [], []
    r = 0
    for j in range(2, n):
        for c in range(width):
            for k, coeff in ((j, 1.0), (j - 1, -2.0), (j - 2, 1.0)):
                rows.append(r)
                cols.append(offset + width * k + c)
                vals.append(coeff * weight[c])
            r += 1
    return sp.csr_matrix((vals, (rows, cols)), shape=(r, n_state))


def fit_global(tracker: Tracker, terms: Sequence, start: TrackResult, iterations: int = 15) -> TrackResult:
    """Refine a tracked sequence with one style for all frames (starting from ``start``)."""
    o = tracker.opt
    m, n = tracker.m, len(start.mu)
    n_state = m + n + 6 * n
    frames = np.arange(n)
    w_mu, w_g, _ = tracker.frame_weights(start.fps)
    prior = sp.vstack(
        [
            _second_difference(n, 1, m, n_state, np.array([w_mu])),
            _second_difference(n, 6, m + n, n_state, w_g),
            sp.csr_matrix(
                (np.sqrt(o.style_prior) / tracker._sd_alpha, (np.arange(m), np.arange(m))), shape=(m, n_state)
            ),
        ]
    ).tocsr()
    ratio = np.sqrt(o.obs_weight_ratio)

    def residuals(s: NDArray, with_jac: bool):
        alpha, mu, g = s[:m], s[m : m + n], s[m + n :].reshape(n, 6)
        pe = tracker.model.pose(mu, alpha)
        if with_jac:
            pos, jac = forward_with_jacobian(tracker.skel, g[:, :3], g[:, 3:], pe.pose)
        else:
            pos, jac = forward(tracker.skel, g[:, :3], g[:, 3:], pe.pose), None
        res = [prior @ s]
        blocks = [prior]
        for term in terms:
            r, jp = term.residuals(frames, pos, jac)
            n_r = r.shape[1]
            res.append(ratio * r.reshape(-1))
            if with_jac:
                jt = jp[..., 6:]
                j_alpha = (jt @ pe.d_alpha).reshape(-1, m)
                j_mu = np.einsum("fnd,fd->fn", jt, pe.d_mu).reshape(-1)
                j_g = jp[..., :6].reshape(-1, 6)
                row = np.arange(n * n_r)
                frame_of_row = np.repeat(frames, n_r)
                rows = np.concatenate([np.repeat(row, m), row, np.repeat(row, 6)])
                cols = np.concatenate(
                    [np.tile(np.arange(m), n * n_r), m + frame_of_row,
                     (m + n + 6 * frame_of_row[:, None] + np.arange(6)).reshape(-1)]
                )  # fmt: skip
                vals = np.concatenate([j_alpha.reshape(-1), j_mu, j_g.reshape(-1)])
                blocks.append(ratio * sp.csr_matrix((vals, (rows, cols)), shape=(n * n_r, n_state)))
        r_all = np.concatenate(res)
        return r_all, (sp.vstack(blocks).tocsr() if with_jac else None)

    s0 = np.concatenate([start.alpha.mean(0), start.mu, start.g.reshape(-1)])
    sol = levenberg_marquardt(residuals, s0, LMOptions(max_iterations=iterations))
    s, cost = sol.x, sol.cost
    alpha, mu, g = s[:m], s[m : m + n], s[m + n :].reshape(n, 6)
    angles = tracker.model.pose(mu, alpha).pose
    joints = forward(tracker.skel, g[:, :3], g[:, 3:], angles)
    cost_frame = np.full(n, cost / n)
    return TrackResult(np.tile(alpha, (n, 1)), mu, g, angles, joints, cost_frame, start.iterations, tracker.skel,
                       start.fps, start.reinitialised)  # fmt: skip
