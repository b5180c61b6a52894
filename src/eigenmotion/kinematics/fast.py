"""Compiled, batched forward kinematics and pose Jacobians (the tracker's hot path).

One ordered pass over the joints computes global frames and positions; the Jacobian pass
reuses them: the column of a rotation dof is ``w x (p_i - pivot)`` for every point ``i`` it
moves, where ``w`` is the dof's axis in world coordinates.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True, inline="always")
def _mat3_mul(a, b, out):  # pragma: no cover - compiled
    for r in range(3):
        for c in range(3):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]


@njit(cache=True, inline="always")
def _mul_axis_rot(m, axis, angle, out):  # pragma: no cover - compiled
    """out = m @ R_axis(angle)."""
    c = np.cos(angle)
    s = np.sin(angle)
    i = (axis + 1) % 3
    j = (axis + 2) % 3
    for r in range(3):
        out[r, axis] = m[r, axis]
        out[r, i] = m[r, i] * c + m[r, j] * s
        out[r, j] = -m[r, i] * s + m[r, j] * c


@njit(cache=True)
def _rotvec(v0, v1, v2, rot, jl):  # pragma: no cover - compiled
    """rot = exp([v]x) and jl = left Jacobian of SO(3) at v."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    th = np.sqrt(th2)
    if th < 1e-6:
        a = 1.0 - th2 / 6.0  # sin(th)/th
        b = 0.5 - th2 / 24.0  # (1-cos)/th^2
        c = 1.0 / 6.0 - th2 / 120.0  # (th-sin)/th^3
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
        c = (th - np.sin(th)) / (th2 * th)
    k = ((0.0, -v2, v1), (v2, 0.0, -v0), (-v1, v0, 0.0))
    for r in range(3):
        for col in range(3):
            kk = k[r][0] * k[0][col] + k[r][1] * k[1][col] + k[r][2] * k[2][col]
            e = 1.0 if r == col else 0.0
            rot[r, col] = e + a * k[r][col] + b * kk
            jl[r, col] = e + b * k[r][col] + c * kk


@njit(cache=True)
def _kinematics(
    parents, offsets, pre, start, axis, desc, own, root_pos, q, want_jac, pos, glob, jac, axes
):  # pragma: no cover
    n_frames = q.shape[0]
    n_joints = parents.shape[0]
    m = np.empty((3, 3))
    tmp = np.empty((3, 3))
    eye = np.eye(3)
    # world axis of every rotation dof, per frame (``axes``, (T, n_rot, 3); (1, n_rot, 3) unused
    # without the Jacobian)
    rot = np.empty((3, 3))
    jl = np.empty((3, 3))
    for t in range(n_frames):
        waxis = axes[t if want_jac else 0]
        for j in range(n_joints):
            p = parents[j]
            parent_frame = eye if p < 0 else glob[t, p]
            for r in range(3):
                for c in range(3):
                    m[r, c] = pre[j, r, c]
            s0 = start[j]
            if start[j + 1] > s0 and axis[s0] == 3:
                # rotation-vector joint: m = A_j exp([v]x); dof axes = G_parent A_j J_l(v)
                _rotvec(q[t, s0], q[t, s0 + 1], q[t, s0 + 2], rot, jl)
                _mat3_mul(pre[j], rot, m)
                if want_jac:
                    _mat3_mul(parent_frame, pre[j], tmp)
                    for c in range(3):
                        for r in range(3):
                            waxis[s0 + c, r] = tmp[r, 0] * jl[0, c] + tmp[r, 1] * jl[1, c] + tmp[r, 2] * jl[2, c]
                s0 = start[j + 1]
            for k in range(s0, start[j + 1]):
                if want_jac:
                    # axis of dof k in world: G_parent @ (A_j @ R_<k)[:, axis_k]
                    a = axis[k]
                    for r in range(3):
                        waxis[k, r] = (
                            parent_frame[r, 0] * m[0, a] + parent_frame[r, 1] * m[1, a] + parent_frame[r, 2] * m[2, a]
                        )
                _mul_axis_rot(m, axis[k], q[t, k], tmp)
                for r in range(3):
                    for c in range(3):
                        m[r, c] = tmp[r, c]
            # local = m @ A_j^T ; glob_j = parent_frame @ local
            for r in range(3):
                for c in range(3):
                    tmp[r, c] = m[r, 0] * pre[j, c, 0] + m[r, 1] * pre[j, c, 1] + m[r, 2] * pre[j, c, 2]
            _mat3_mul(parent_frame, tmp, glob[t, j])
            if p < 0:
                for r in range(3):
                    pos[t, j, r] = root_pos[t, r] + offsets[j, r]
            else:
                f = glob[t, j] if own else glob[t, p]
                for r in range(3):
                    pos[t, j, r] = (
                        pos[t, p, r] + f[r, 0] * offsets[j, 0] + f[r, 1] * offsets[j, 1] + f[r, 2] * offsets[j, 2]
                    )
        if not want_jac:
            continue
        for i in range(n_joints):
            for r in range(3):
                jac[t, i, r, r] = 1.0
        for j in range(n_joints):
            p = parents[j]
            moves_self = own and p >= 0
            pv = pos[t, p] if moves_self else pos[t, j]
            for k in range(start[j], start[j + 1]):
                col = 3 + k
                w0 = waxis[k, 0]
                w1 = waxis[k, 1]
                w2 = waxis[k, 2]
                for i in range(j, n_joints):
                    if not desc[j, i] or (i == j and not moves_self):
                        continue
                    d0 = pos[t, i, 0] - pv[0]
                    d1 = pos[t, i, 1] - pv[1]
                    d2 = pos[t, i, 2] - pv[2]
                    jac[t, i, 0, col] = w1 * d2 - w2 * d1
                    jac[t, i, 1, col] = w2 * d0 - w0 * d2
                    jac[t, i, 2, col] = w0 * d1 - w1 * d0


def run_kinematics(
    arrays: tuple, root_position: NDArray, q: NDArray, want_jac: bool
) -> tuple[NDArray, NDArray, NDArray | None, NDArray | None]:
    """Call the compiled kernel; ``q`` holds the root rotation then the joint angles per frame.

    Returns positions (T, J, 3), global joint frames (T, J, 3, 3) and, with ``want_jac``, the
    position Jacobian (T, J, 3, 3 + n_rot) and the world axis of every rotation dof (T, n_rot, 3).
    """
    parents, offsets, pre, start, axis, desc, own = arrays
    n_frames = q.shape[0]
    n_joints = parents.shape[0]
    pos = np.empty((n_frames, n_joints, 3))
    glob = np.empty((n_frames, n_joints, 3, 3))
    jac = np.zeros((n_frames, n_joints, 3, 3 + q.shape[1])) if want_jac else np.zeros((1, 1, 1, 1))
    axes = np.zeros((n_frames if want_jac else 1, q.shape[1], 3))
    _kinematics(
        parents,
        offsets,
        pre,
        start,
        axis,
        desc,
        own,
        np.ascontiguousarray(root_position, dtype=np.float64),
        np.ascontiguousarray(q, dtype=np.float64),
        want_jac,
        pos,
        glob,
        jac,
        axes,
    )
    return pos, glob, (jac if want_jac else None), (axes if want_jac else None)
