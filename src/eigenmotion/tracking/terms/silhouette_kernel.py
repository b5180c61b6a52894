"""The silhouette term's residuals and Jacobian in one compiled pass (undistorted cameras).

The same quantities as :meth:`SilhouetteTerm.residuals`' array path (the reference, which the
tests compare with this): per foreground sample, the line of sight's distance from the nearest
ellipsoid (:mod:`eigenmotion.body.sight`), capped; per surface point, the distance transform
outside the mask at its projection.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def silhouette_kernel(
    centres,
    axes,
    radii,
    d_centres,
    d_axes,
    origin,
    rays,
    ray_ok,
    rim,
    kmat,
    rot,
    trans,
    outside,
    image_of,
    frame_ok,
    sw_los,
    sw_out,
    max_distance,
    want_jac,
    r_out,
    j_out,
):  # pragma: no cover - compiled
    n_frames, n_parts = centres.shape[0], centres.shape[1]
    n_samples = rays.shape[1]
    n_rim = rim.shape[1]
    n_par = d_centres.shape[3] if want_jac else 0
    height, width = outside.shape[1], outside.shape[2]  # outside: every frame's; image_of[f]: frame f's
    fx, fy, cx, cy = kmat[0, 0], kmat[1, 1], kmat[0, 2], kmat[1, 2]
    y0 = np.empty(3)
    e = np.empty(3)
    p = np.empty(3)
    for f in range(n_frames):
        # ---- lines of sight
        for s in range(n_samples):
            r_out[f, s] = 0.0
            if want_jac:
                for q in range(n_par):
                    j_out[f, s, q] = 0.0
            if not ray_ok[f, s]:
                continue
            best = np.inf
            best_k = -1
            for k in range(n_parts):
                for c in range(3):
                    acc_y = 0.0
                    acc_e = 0.0
                    for a in range(3):
                        acc_y += axes[f, k, a, c] * (origin[a] - centres[f, k, a])
                        acc_e += axes[f, k, a, c] * rays[f, s, a]
                    y0[c] = acc_y / radii[k, c]
                    e[c] = acc_e / radii[k, c]
                ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
                ye = y0[0] * e[0] + y0[1] * e[1] + y0[2] * e[2]
                t = -ye / ee
                rho2 = 0.0
                w2 = 0.0
                for c in range(3):
                    yc = y0[c] + t * e[c]
                    rho2 += yc * yc
                    w2 += (radii[k, c] * yc) ** 2
                rho = np.sqrt(rho2)
                if rho <= 1.0:
                    best = 0.0
                    best_k = k
                    break
                d = (1.0 - 1.0 / rho) * np.sqrt(w2)
                if d < best:
                    best = d
                    best_k = k
            if best <= 0.0:
                continue
            r_out[f, s] = min(best, max_distance) * sw_los
            if not want_jac or best >= max_distance:
                continue
            k = best_k
            for a in range(3):
                p[a] = origin[a] - centres[f, k, a]
            for c in range(3):
                acc_y = 0.0
                acc_e = 0.0
                for a in range(3):
                    acc_y += axes[f, k, a, c] * p[a]
                    acc_e += axes[f, k, a, c] * rays[f, s, a]
                y0[c] = acc_y / radii[k, c]
                e[c] = acc_e / radii[k, c]
            ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
            ye = y0[0] * e[0] + y0[1] * e[1] + y0[2] * e[2]
            t = -ye / ee
            y = np.empty(3)
            w = np.empty(3)
            for c in range(3):
                y[c] = y0[c] + t * e[c]
                w[c] = radii[k, c] * y[c]
            rho = np.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
            wn = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            for q in range(n_par):
                dy0 = np.empty(3)
                de = np.empty(3)
                for c in range(3):
                    a_y = 0.0
                    a_e = 0.0
                    for a in range(3):
                        a_y += d_axes[f, k, a, c, q] * p[a] - axes[f, k, a, c] * d_centres[f, k, a, q]
                        a_e += d_axes[f, k, a, c, q] * rays[f, s, a]
                    dy0[c] = a_y / radii[k, c]
                    de[c] = a_e / radii[k, c]
                e_dy0 = e[0] * dy0[0] + e[1] * dy0[1] + e[2] * dy0[2]
                y0_de = y0[0] * de[0] + y0[1] * de[1] + y0[2] * de[2]
                e_de = e[0] * de[0] + e[1] * de[1] + e[2] * de[2]
                dt = -(e_dy0 + y0_de) / ee + 2.0 * ye / (ee * ee) * e_de
                d_rho = 0.0
                d_wn = 0.0
                for c in range(3):
                    dyc = dy0[c] + t * de[c] + e[c] * dt
                    d_rho += y[c] * dyc
                    d_wn += w[c] * radii[k, c] * dyc
                d_rho /= rho
                d_wn /= wn
                j_out[f, s, q] = (wn / (rho * rho) * d_rho + (1.0 - 1.0 / rho) * d_wn) * sw_los
        # ---- surface points outside the mask
        for k in range(n_parts):
            for m in range(n_rim):
                row = n_samples + k * n_rim + m
                x = np.empty(3)
                for a in range(3):
                    acc = centres[f, k, a]
                    for c in range(3):
                        acc += axes[f, k, a, c] * rim[k, m, c]
                    x[a] = acc
                pc = np.empty(3)
                for i in range(3):
                    pc[i] = rot[i, 0] * x[0] + rot[i, 1] * x[1] + rot[i, 2] * x[2] + trans[i]
                iz = 1.0 / pc[2]
                u = fx * pc[0] * iz + cx
                v = fy * pc[1] * iz + cy
                # bilinear distance transform (pixel centres at integer + 0.5), clamped
                xs = min(max(u - 0.5, 0.0), width - 1.000001)
                ys = min(max(v - 0.5, 0.0), height - 1.000001)
                x0 = int(np.floor(xs))
                yy0 = int(np.floor(ys))
                ax = xs - x0
                ay = ys - yy0
                im = image_of[f]
                i00 = outside[im, yy0, x0]
                i01 = outside[im, yy0, x0 + 1]
                i10 = outside[im, yy0 + 1, x0]
                i11 = outside[im, yy0 + 1, x0 + 1]
                top = i00 + ax * (i01 - i00)
                bottom = i10 + ax * (i11 - i10)
                scale = sw_out if frame_ok[f] else 0.0
                r_out[f, row] = (top + ay * (bottom - top)) * scale
                if not want_jac:
                    continue
                du = ((1 - ay) * (i01 - i00) + ay * (i11 - i10)) if 0.0 < u - 0.5 < width - 1 else 0.0
                dv = (bottom - top) if 0.0 < v - 0.5 < height - 1 else 0.0
                # d value / d camera point, then / d world point
                gx = du * fx * iz
                gy = dv * fy * iz
                gz = -(du * fx * pc[0] + dv * fy * pc[1]) * iz * iz
                gw = np.empty(3)
                for a in range(3):
                    gw[a] = (gx * rot[0, a] + gy * rot[1, a] + gz * rot[2, a]) * scale
                for q in range(n_par):
                    acc = 0.0
                    for a in range(3):
                        dx = d_centres[f, k, a, q]
                        for c in range(3):
                            dx += d_axes[f, k, a, c, q] * rim[k, m, c]
                        acc += gw[a] * dx
                    j_out[f, row, q] = acc
