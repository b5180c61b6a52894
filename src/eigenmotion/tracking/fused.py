"""Compiled residuals and Jacobian of the joint-projection energy over a window (the hot path).

The same quantities as a :class:`~eigenmotion.tracking.terms.JointProjectionTerm` through
:class:`~eigenmotion.tracking.energy.WindowEnergy`'s general path (psi from the Catmull-Rom
eigen-motions, forward kinematics, pinhole projection, and the chain rule of eqs. 11-13), in
one compiled pass with no Python between the pieces; the state's layout comes from
:class:`~eigenmotion.tracking.layout.WindowLayout` (``mu_start``, ``g_start``). Used when the
window's one term offers :class:`~eigenmotion.tracking.protocol.CompiledWindow` arrays; the
general path stays the reference and the tests compare the two.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kinematics.fast import _kinematics


@njit(cache=True)
def _spline(mu, n_samples, cyclic, idx, w, dw):  # pragma: no cover - compiled
    if cyclic:
        u = (mu - np.floor(mu)) * n_samples
        k = int(np.floor(u))
        if k >= n_samples:
            k = n_samples - 1
        t = u - k
        for c in range(4):
            idx[c] = (k - 1 + c) % n_samples
        scale = float(n_samples)
        outside = False
    else:
        mc = min(max(mu, 0.0), 1.0)
        u = mc * (n_samples - 1)
        k = min(int(np.floor(u)), n_samples - 2)
        t = u - k
        for c in range(4):
            idx[c] = min(max(k - 1 + c, 0), n_samples - 1)
        scale = float(n_samples - 1)
        outside = mu < 0.0 or mu > 1.0
    t2 = t * t
    t3 = t2 * t
    w[0] = 0.5 * (-t3 + 2 * t2 - t)
    w[1] = 0.5 * (3 * t3 - 5 * t2 + 2)
    w[2] = 0.5 * (-3 * t3 + 4 * t2 + t)
    w[3] = 0.5 * (t3 - t2)
    dw[0] = 0.5 * (-3 * t2 + 4 * t - 1) * scale
    dw[1] = 0.5 * (9 * t2 - 10 * t) * scale
    dw[2] = 0.5 * (-9 * t2 + 8 * t + 1) * scale
    dw[3] = 0.5 * (3 * t2 - 2 * t) * scale
    if outside:
        for c in range(4):
            dw[c] = 0.0


@njit(cache=True)
def projection_window(
    basis,
    cyclic,
    parents,
    offsets,
    pre,
    start,
    axis,
    desc,
    own,
    kmat,
    rot,
    trans,
    target,
    sw,
    joints,
    s,
    m,
    f,
    mu_start,
    g_start,
    want_jac,
    r_out,
    j_out,
):  # pragma: no cover - compiled
    _n_basis, n_samples, n_dofs = basis.shape
    n_kp = joints.shape[0]
    n_joints = parents.shape[0]
    idx = np.empty(4, np.int64)
    w = np.empty(4)
    dw = np.empty(4)
    angles = np.zeros((f, 3 + n_dofs))
    root = np.empty((f, 3))
    d_mu = np.zeros((f, n_dofs))
    d_alpha = np.zeros((f, n_dofs, m))
    for j in range(f):
        _spline(s[mu_start + j], n_samples, cyclic, idx, w, dw)
        g0 = g_start + 6 * j
        for c in range(3):
            root[j, c] = s[g0 + c]
            angles[j, c] = s[g0 + 3 + c]
        for d in range(n_dofs):
            val = 0.0
            dval = 0.0
            for c in range(4):
                b0 = basis[0, idx[c], d]
                val += w[c] * b0
                dval += dw[c] * b0
            for i in range(m):
                a_i = 0.0
                da_i = 0.0
                for c in range(4):
                    bi = basis[1 + i, idx[c], d]
                    a_i += w[c] * bi
                    da_i += dw[c] * bi
                d_alpha[j, d, i] = a_i
                val += s[i] * a_i
                dval += s[i] * da_i
            angles[j, 3 + d] = val
            d_mu[j, d] = dval
    pos = np.empty((f, n_joints, 3))
    glob = np.empty((f, n_joints, 3, 3))
    n_par = 6 + n_dofs
    jac = np.zeros((f, n_joints, 3, n_par)) if want_jac else np.zeros((1, 1, 1, 1))
    axes = np.zeros((f if want_jac else 1, 3 + n_dofs, 3))
    _kinematics(parents, offsets, pre, start, axis, desc, own, root, angles, want_jac, pos, glob, jac, axes)
    fx, fy, cx, cy = kmat[0, 0], kmat[1, 1], kmat[0, 2], kmat[1, 2]
    n_state = j_out.shape[1]  # the layout's n_state (unused without the Jacobian)
    dr = np.empty((2, n_par))
    for j in range(f):
        for k in range(n_kp):
            jt = joints[k]
            x = rot[0, 0] * pos[j, jt, 0] + rot[0, 1] * pos[j, jt, 1] + rot[0, 2] * pos[j, jt, 2] + trans[0]
            y = rot[1, 0] * pos[j, jt, 0] + rot[1, 1] * pos[j, jt, 1] + rot[1, 2] * pos[j, jt, 2] + trans[1]
            z = rot[2, 0] * pos[j, jt, 0] + rot[2, 1] * pos[j, jt, 1] + rot[2, 2] * pos[j, jt, 2] + trans[2]
            iz = 1.0 / z
            wk = sw[j, k]
            row = 2 * (j * n_kp + k)
            r_out[row] = (fx * x * iz + cx - target[j, k, 0]) * wk
            r_out[row + 1] = (fy * y * iz + cy - target[j, k, 1]) * wk
            if not want_jac:
                continue
            # d pixel / d world point = d pixel / d camera point @ R
            a0 = fx * iz * wk
            a2 = -fx * x * iz * iz * wk
            b1 = fy * iz * wk
            b2 = -fy * y * iz * iz * wk
            for p in range(n_par):
                j0 = jac[j, jt, 0, p]
                j1 = jac[j, jt, 1, p]
                j2 = jac[j, jt, 2, p]
                c0 = rot[0, 0] * j0 + rot[0, 1] * j1 + rot[0, 2] * j2
                c1 = rot[1, 0] * j0 + rot[1, 1] * j1 + rot[1, 2] * j2
                c2 = rot[2, 0] * j0 + rot[2, 1] * j1 + rot[2, 2] * j2
                dr[0, p] = a0 * c0 + a2 * c2
                dr[1, p] = b1 * c1 + b2 * c2
            for e in range(2):
                rr = row + e
                for col in range(n_state):
                    j_out[rr, col] = 0.0
                for i in range(m):
                    acc = 0.0
                    for d in range(n_dofs):
                        acc += dr[e, 6 + d] * d_alpha[j, d, i]
                    j_out[rr, i] = acc
                acc = 0.0
                for d in range(n_dofs):
                    acc += dr[e, 6 + d] * d_mu[j, d]
                j_out[rr, mu_start + j] = acc
                for c in range(6):
                    j_out[rr, g_start + 6 * j + c] = dr[e, c]
