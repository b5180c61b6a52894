"""Lines of sight against the body's ellipsoids: how far a line passes from the body, and its
derivatives with respect to the pose.

For an ellipsoid with centre c, axes Q (columns) and semi-axes D = diag(r), a line
x(s) = o + s v becomes, in the ellipsoid's unit-sphere coordinates y = D^-1 Q^T (x - c),
y(s) = y0 + s e. Its point nearest the centre is y* = y0 - (y0.e / e.e) e, at rho = |y*|:
the line meets the ellipsoid iff rho <= 1. Its distance from the surface is taken as

    d = (1 - 1 / rho) |D y*|     (rho > 1; 0 otherwise),

the world length of the part of the ray from the centre through y* that lies outside the
ellipsoid: exact for a sphere (the line's distance from the centre minus the radius), a
close, smooth upper bound for an ellipsoid, and cheap to differentiate in closed form.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .volume import PlacedVolume


def _sphere_coordinates(placed: PlacedVolume, origins: NDArray, directions: NDArray, parts: NDArray | None):
    radii = placed.volume.radii
    if parts is None:  # every part: (F, n, K, 3)
        c, q, r = placed.centres[:, None], placed.axes[:, None], radii
        o, v = origins[:, :, None], directions[:, :, None]
    else:  # one part per line: (F, n, 3)
        c = np.take_along_axis(placed.centres, parts[..., None], 1)
        q = np.take_along_axis(placed.axes, parts[..., None, None], 1)
        r = radii[parts]
        o, v = origins, directions
    y0 = np.einsum("...ac,...a->...c", q, o - c) / r
    e = np.einsum("...ac,...a->...c", q, v) / r
    return y0, e, r


def _nearest(y0: NDArray, e: NDArray) -> tuple[NDArray, NDArray]:
    s = -np.sum(y0 * e, -1) / np.sum(e * e, -1)
    y = y0 + s[..., None] * e
    return y, np.linalg.norm(y, axis=-1)


def line_distances(placed: PlacedVolume, origins: NDArray, directions: NDArray) -> NDArray:
    """(F, n, K) distance of each line (origins, directions (F, n, 3)) from each ellipsoid's
    surface, 0 where the line meets it (see the module notes)."""
    y0, e, r = _sphere_coordinates(placed, origins, directions, None)
    y, rho = _nearest(y0, e)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = (1.0 - 1.0 / rho) * np.linalg.norm(r * y, axis=-1)
    return np.where(rho > 1.0, d, 0.0)


def line_distance_jacobian(
    placed: PlacedVolume, origins: NDArray, directions: NDArray, parts: NDArray
) -> tuple[NDArray, NDArray]:
    """Distance of each line (F, n) from the ellipsoid ``parts`` (F, n) and its derivative
    (F, n, P) with respect to the pose parameters (the lines held fixed)."""
    if placed.d_centres is None or placed.d_axes is None:
        raise ValueError("the placed volume carries no derivatives")
    y0, e, r = _sphere_coordinates(placed, origins, directions, parts)
    y, rho = _nearest(y0, e)
    dc = np.take_along_axis(placed.d_centres, parts[..., None, None], 1)  # (F, n, 3, P)
    dq = np.take_along_axis(placed.d_axes, parts[..., None, None, None], 1)  # (F, n, 3, 3, P)
    c = np.take_along_axis(placed.centres, parts[..., None], 1)
    p = origins - c
    # y0 = D^-1 Q^T p:  dy0 = D^-1 (dQ^T p - Q^T dc);  e = D^-1 Q^T v:  de = D^-1 dQ^T v
    q = np.take_along_axis(placed.axes, parts[..., None, None], 1)
    dy0 = (np.einsum("...acp,...a->...cp", dq, p) - np.einsum("...ac,...ap->...cp", q, dc)) / r[..., None]
    de = np.einsum("...acp,...a->...cp", dq, directions) / r[..., None]
    ee = np.sum(e * e, -1)
    ye = np.sum(y0 * e, -1)
    s = -ye / ee
    ds = -(np.einsum("...c,...cp->...p", e, dy0) + np.einsum("...c,...cp->...p", y0, de)) / ee[..., None] + (
        2.0 * ye / ee**2
    )[..., None] * np.einsum("...c,...cp->...p", e, de)
    dy = dy0 + s[..., None, None] * de + e[..., None] * ds[..., None, :]
    hit = rho <= 1.0
    rho_s = np.where(hit, 2.0, rho)  # keeps the unused branch finite
    w = r * y
    wn = np.linalg.norm(w, axis=-1)
    wn_s = np.where(wn > 0, wn, 1.0)
    d = np.where(hit, 0.0, (1.0 - 1.0 / rho_s) * wn)
    d_rho = np.einsum("...c,...cp->...p", y, dy) / rho_s[..., None]
    d_wn = np.einsum("...c,...cp->...p", w, r[..., None] * dy) / wn_s[..., None]
    jac = (wn / rho_s**2)[..., None] * d_rho + (1.0 - 1.0 / rho_s)[..., None] * d_wn
    return d, np.where(hit[..., None], 0.0, jac)
