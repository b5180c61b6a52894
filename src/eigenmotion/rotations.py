"""Batched rotation helpers (matrices act on column vectors, Euler angles in product order)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from .glossary import AXES

FloatArray = NDArray[np.float64]


def axis_rotation(axis: int, angle: ArrayLike) -> FloatArray:
    """Rotation matrices about a coordinate axis.

    Parameters
    ----------
    axis : int
        0, 1 or 2 for x, y, z.
    angle : array_like, shape (...)
        Angles in radians.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> np.round(axis_rotation(2, np.pi / 2) @ [1.0, 0.0, 0.0], 6)
    array([0., 1., 0.])
    """
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def euler_to_matrix(angles: ArrayLike, axes: str) -> FloatArray:
    """``R = R_{axes[0]}(a0) @ R_{axes[1]}(a1) @ ...`` for angles of shape (..., len(axes))."""
    a = np.asarray(angles, dtype=float)
    if a.shape[-1] != len(axes):
        raise ValueError(f"angles have {a.shape[-1]} components, axes {axes!r} need {len(axes)}")
    out = np.broadcast_to(np.eye(3), a.shape[:-1] + (3, 3)).copy()
    for k, ax in enumerate(axes):
        out = out @ axis_rotation(AXES.index(ax), a[..., k])
    return out


def matrix_to_euler(matrix: ArrayLike, axes: str) -> FloatArray:
    """Inverse of :func:`euler_to_matrix` for three distinct axes (shape (..., 3, 3) -> (..., 3))."""
    if len(axes) != 3 or len(set(axes)) != 3:
        raise ValueError(f"matrix_to_euler needs three distinct axes, got {axes!r}")
    m = np.asarray(matrix, dtype=float)
    flat = m.reshape(-1, 3, 3)
    # scipy's upper-case sequences are intrinsic: 'ZYX' -> Rz @ Ry @ Rx, our product order.
    out = Rotation.from_matrix(flat).as_euler(axes.upper())
    return out.reshape(m.shape[:-2] + (3,))


def unwrap_angles(angles: ArrayLike, axis: int = 0) -> FloatArray:
    """Remove 2*pi jumps along the time axis so that angle curves stay continuous."""
    return np.unwrap(np.asarray(angles, dtype=float), axis=axis)


def skew(v: ArrayLike) -> FloatArray:
    """Cross-product matrices ``[v]x``, shape (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotvec_to_matrix(v: ArrayLike) -> FloatArray:
    """``exp([v]x)`` for rotation vectors of shape (..., 3)."""
    v = np.asarray(v, dtype=float)
    return Rotation.from_rotvec(v.reshape(-1, 3)).as_matrix().reshape(v.shape[:-1] + (3, 3))


def rotvec_left_jacobian(v: ArrayLike) -> FloatArray:
    """Left Jacobian of SO(3): ``d exp([v]x) = [J_l(v) dv]x exp([v]x)``, shape (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1)[..., None, None]
    k = skew(v)
    small = th < 1e-6
    ths = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ths)) / ths**2)
    b = np.where(small, 1.0 / 6.0 - th**2 / 120.0, (ths - np.sin(ths)) / ths**3)
    return np.eye(3) + a * k + b * (k @ k)
