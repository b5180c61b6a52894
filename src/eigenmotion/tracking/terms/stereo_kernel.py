"""The implicit-surface term's residuals and Jacobian in one compiled pass over the points
(:class:`~eigenmotion.tracking.terms.stereo.ImplicitSurfaceTerm`; its numpy twin is
``ImplicitSurfaceTerm.reference_residuals``, tested equal)."""

from __future__ import annotations

import numpy as np
from numba import njit

FIELD, DISTANCE = 0, 1


@njit(cache=True)
def stereo_kernel(points, valid, centres, axes, radii, w, dc, mode, scale, decay, cutoff, with_jac, r, jac):
    """Fill ``r`` (F, N) and, with ``with_jac``, ``jac`` (F, N, P) (both zero on entry).

    points (F, N, 3), valid (F, N), centres (F, K, 3), axes (F, K, 3, 3) (columns), radii (K, 3),
    w (F, K, 3, P) the angular velocity of each part's frame per parameter, dc (F, K, 3, P) the
    centres' derivatives; ``mode`` FIELD (f / C - 1) or DISTANCE (first-order distance), times
    ``scale``; a point beyond ``cutoff`` (FIELD: f / C below it; DISTANCE: farther) is an outlier."""
    n_f, n_p = points.shape[0], points.shape[1]
    n_k = centres.shape[1]
    n_par = w.shape[3]
    rel = np.empty(3)
    y = np.empty(3)
    best_rel = np.empty(3)
    best_y = np.empty(3)
    g0 = np.empty(3)  # the residual's gradient in unit-sphere coordinates
    v = np.empty(3)
    for f in range(n_f):
        for i in range(n_p):
            if not valid[f, i]:
                continue
            best_abs = np.inf
            best_val = 0.0
            best_k = -1
            for k in range(n_k):
                sq = 0.0
                wn = 0.0
                for a in range(3):
                    rel[a] = points[f, i, a] - centres[f, k, a]
                for c in range(3):
                    s = 0.0
                    for a in range(3):
                        s += axes[f, k, a, c] * rel[a]
                    y[c] = s / radii[k, c]
                    sq += y[c] * y[c]
                    wn += (y[c] / radii[k, c]) ** 2
                if mode == FIELD:
                    val = np.exp(-decay * (sq - 1.0)) - 1.0
                else:
                    val = (sq - 1.0) / (2.0 * max(np.sqrt(wn), 1e-12))
                if abs(val) < best_abs:
                    best_abs, best_val, best_k = abs(val), val, k
                    for a in range(3):
                        best_rel[a] = rel[a]
                        best_y[a] = y[a]
            if mode == FIELD:
                ok = best_val + 1.0 >= cutoff
            else:
                ok = abs(best_val) <= cutoff
            if not ok:
                continue
            r[f, i] = best_val * scale
            if not with_jac:
                continue
            k = best_k
            # gradient in unit-sphere coordinates, then v = Q D^-1 grad, a = v x (x - c)
            if mode == FIELD:
                for c in range(3):
                    g0[c] = -2.0 * decay * (best_val + 1.0) * best_y[c] * scale
            else:
                nw2 = 0.0
                for c in range(3):
                    nw2 += (best_y[c] / radii[k, c]) ** 2
                nw = max(np.sqrt(nw2), 1e-12)
                for c in range(3):
                    wc = best_y[c] / radii[k, c]
                    g0[c] = (best_y[c] / nw - best_val * (wc / radii[k, c]) / (nw * nw)) * scale
            for a in range(3):
                v[a] = 0.0
                for c in range(3):
                    v[a] += axes[f, k, a, c] * g0[c] / radii[k, c]
            cx = v[1] * best_rel[2] - v[2] * best_rel[1]
            cy = v[2] * best_rel[0] - v[0] * best_rel[2]
            cz = v[0] * best_rel[1] - v[1] * best_rel[0]
            for p in range(n_par):
                jac[f, i, p] = (
                    cx * w[f, k, 0, p]
                    + cy * w[f, k, 1, p]
                    + cz * w[f, k, 2, p]
                    - v[0] * dc[f, k, 0, p]
                    - v[1] * dc[f, k, 1, p]
                    - v[2] * dc[f, k, 2, p]
                )
