"""3D point clouds on an implicit-surface body (section 6.1, eqs. 14-19).

The body's ellipsoids (:class:`~eigenmotion.body.BodyVolume`) become field functions
(eq. 14): f_i(x) = b_i exp(-a d_i(x)), with d_i(x) = |y|^2 the algebraic distance of x from
the ellipsoid's centre in its unit-sphere coordinates y = D^-1 Q^T (x - c) (1 on its surface).
With b_i = 1 and C = exp(-a) every primitive's level set f_i = C is its own ellipsoid. A body
part's field is the sum of its primitives' (eq. 15; each ellipsoid is a part of its own here,
so the level set is exactly the volume the silhouettes and the renderer use), the skin is the
union of the parts' level sets (eq. 16), a point belongs to the part whose field is nearest
C (eq. 17), and its residual is that part's field minus C (eq. 18), here relative to C and
divided by ``sigma``: r = (f^b(x) / C - 1) / sigma. Near the skin, f / C - 1 is about
-2 a delta / rho for a point delta metres outside a part of radius rho along the normal (a
point 1 cm off a 7 cm thigh: -0.57 with a = 2).

Stereo clouds carry outliers; the field ignores them by construction: far from every part
the field and its derivatives vanish. A point whose best part's field is below
``outlier_field`` x C (about ``sqrt(1 + ln(1 / outlier_field) / a)`` radii from it) is not
observed (residual 0), so that the refinement's noise estimate does not count it.

The same vanishing makes the field's basin narrow: a limb a radius off its points feels
almost nothing (exp(-6) of C at two radii). The default residual is therefore the level set's
first-order (Sampson) distance, (d_i - 1) / |grad_x d_i| in metres, exact on the skin's
normal to first order and growing with the distance; points further than ``max_distance``
from every part are the outliers. Both are differentiated analytically (tested against
finite differences).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ...body import BodyVolume
from ...kinematics import PosedBody
from ...skeleton import Skeleton
from .stereo_kernel import DISTANCE, FIELD, stereo_kernel

FIELD_DECAY = 2.0  # a in eq. 14: C = exp(-a) on a primitive's surface
SEARCH_POINTS = 300  # points per frame the start search uses


@dataclass(frozen=True, eq=False)
class PointClouds:
    """Point clouds of T frames, padded to one array.

    Attributes
    ----------
    points : (T, N, 3) world points, metres; rows of NaN where a frame has fewer than N
    """

    points: NDArray

    def __post_init__(self) -> None:
        pts = np.array(self.points, float)
        if pts.ndim != 3 or pts.shape[2] != 3:
            raise ValueError(f"point clouds must have shape (T, N, 3), got {pts.shape}")
        pts.flags.writeable = False
        object.__setattr__(self, "points", pts)

    @classmethod
    def from_frames(cls, clouds: Sequence[NDArray], max_points: int | None = 2000, seed: int = 0) -> PointClouds:
        """One cloud (n_t, 3) per frame; frames with more than ``max_points`` finite points keep a
        random ``max_points`` of them (seeded)."""
        rng = np.random.default_rng(seed)
        kept = []
        for t, cloud in enumerate(clouds):
            c = np.asarray(cloud, float)
            if c.ndim != 2 or c.shape[1] != 3:
                raise ValueError(f"frame {t}: a point cloud must have shape (n, 3), got {c.shape}")
            c = c[np.isfinite(c).all(1)]
            if max_points is not None and len(c) > max_points:
                c = c[rng.choice(len(c), max_points, replace=False)]
            kept.append(c)
        n = max([len(c) for c in kept] + [1])
        out = np.full((len(kept), n, 3), np.nan)
        for t, c in enumerate(kept):
            out[t, : len(c)] = c
        return cls(out)

    @property
    def n_frames(self) -> int:
        return len(self.points)

    def valid(self) -> NDArray:
        return np.isfinite(self.points).all(-1)


@dataclass(frozen=True, eq=False)
class ImplicitSurfaceTerm:
    """``O^stereo`` (eq. 18) for every point of every frame's cloud.

    Attributes
    ----------
    clouds : the observed points
    volume : the body's primitives
    residual : ``"field"``: the paper's f^b / C - 1 (eq. 18, relative to C), or ``"distance"``
        (the default): the same level set's first-order distance, (d_i - 1) / |grad_x d_i|
        (metres), which grows with the distance instead of vanishing, so that a start a
        few centimetres off a thin limb still feels its points
    sigma : ``"field"``: spread of a point's relative field error f / C - 1 (about
        2 a delta / rho, see the module notes)
    decay : a of eq. 14
    outlier_field : ``"field"``: a point whose best part's field is below this times C is an
        outlier
    sigma_m : ``"distance"``: a point's spread about the skin, metres (stereo noise)
    max_distance : ``"distance"``: a point further than this from every part is an outlier
    """

    clouds: PointClouds
    volume: BodyVolume
    residual: str = "distance"
    sigma: float = 0.3
    decay: float = FIELD_DECAY
    outlier_field: float = 0.05
    sigma_m: float = 0.01
    max_distance: float = 0.15
    _valid: NDArray = field(init=False, repr=False)
    _points: NDArray = field(init=False, repr=False)  # NaN -> 0

    def __post_init__(self) -> None:
        if self.residual not in ("field", "distance"):
            raise ValueError(f"residual must be 'field' or 'distance', got {self.residual!r}")
        if not (self.sigma > 0 and self.decay > 0 and self.sigma_m > 0 and self.max_distance > 0):
            raise ValueError("sigma, decay, sigma_m and max_distance must be positive")
        if not 0 < self.outlier_field < 1:
            raise ValueError("outlier_field must be in (0, 1)")
        object.__setattr__(self, "_valid", self.clouds.valid())
        object.__setattr__(self, "_points", np.nan_to_num(self.clouds.points))

    @property
    def n_frames(self) -> int:
        return self.clouds.n_frames

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        """The compiled pass (:func:`stereo_kernel`); equal to :meth:`reference_residuals`."""
        frames = np.asarray(frames)
        with_jac = body.jacobian is not None
        placed = self.volume.place(body, axes_derivatives=False)
        n_f, n_p = len(frames), self._points.shape[1]
        n_par = body.jacobian.shape[-1] if body.jacobian is not None else 0
        if with_jac:
            w = np.ascontiguousarray(body.rotation_jacobian[:, self.volume.joints])
            assert placed.d_centres is not None
            dc = np.ascontiguousarray(placed.d_centres)
        else:
            w = dc = np.zeros((n_f, self.volume.n_parts, 3, 0))
        field_mode = self.residual == "field"
        r = np.zeros((n_f, n_p))
        jac = np.zeros((n_f, n_p, n_par))
        stereo_kernel(
            np.ascontiguousarray(self._points[frames]),
            np.ascontiguousarray(self._valid[frames]),
            np.ascontiguousarray(placed.centres),
            np.ascontiguousarray(placed.axes),
            np.ascontiguousarray(self.volume.radii, dtype=float),
            w,
            dc,
            FIELD if field_mode else DISTANCE,
            1.0 / (self.sigma if field_mode else self.sigma_m),
            float(self.decay),
            float(self.outlier_field if field_mode else self.max_distance),
            with_jac,
            r,
            jac,
        )
        return r, (jac if with_jac else None)

    def reference_residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        """The same residuals and Jacobian in numpy (the compiled pass's twin)."""
        frames = np.asarray(frames)
        placed = self.volume.place(body)
        x = self._points[frames]
        rel = x[:, :, None, :] - placed.centres[:, None]  # (F, N, K, 3)
        y = np.einsum("fkac,fnka->fnkc", placed.axes, rel) / self.volume.radii  # unit-sphere coordinates
        sq = np.sum(y * y, -1)  # d_i, the algebraic distance
        if self.residual == "field":
            value = np.exp(-self.decay * (sq - 1.0)) - 1.0  # f_i / C - 1, eq. 18 relative to C
            part = np.argmin(np.abs(value), axis=-1)  # eq. 17
            best = np.take_along_axis(value, part[..., None], -1)[..., 0]
            ok = self._valid[frames] & (best + 1.0 >= self.outlier_field)
            scale = 1.0 / self.sigma
        else:
            w = y / self.volume.radii  # D^-1 y: grad_x |y|^2 = 2 Q w
            norm_w = np.maximum(np.linalg.norm(w, axis=-1), 1e-12)
            value = (sq - 1.0) / (2.0 * norm_w)  # first-order distance from the surface, metres
            part = np.argmin(np.abs(value), axis=-1)
            best = np.take_along_axis(value, part[..., None], -1)[..., 0]
            ok = self._valid[frames] & (np.abs(best) <= self.max_distance)
            scale = 1.0 / self.sigma_m
        r = np.where(ok, best * scale, 0.0)
        if placed.d_centres is None or placed.d_axes is None:
            return r, None
        # the residual's gradient in unit-sphere coordinates, per point in its part
        yb = np.take_along_axis(y, part[..., None, None], 2)[:, :, 0]  # (F, N, 3)
        rb = self.volume.radii[part]  # (F, N, 3)
        if self.residual == "field":
            # d(f/C) = -a (f/C) d|y|^2 = -a (f/C) 2 y . dy
            grad = (-2.0 * self.decay * (best + 1.0))[..., None] * yb
        else:
            # delta = (|y|^2 - 1) / (2 |w|), w = D^-1 y: d delta = (y / |w| - delta w D^-1 / |w|^2) . dy
            wb = yb / rb
            nw = np.maximum(np.linalg.norm(wb, axis=-1), 1e-12)[..., None]
            grad = yb / nw - best[..., None] * (wb / rb) / nw**2
        grad = np.where(ok[..., None], grad * scale, 0.0)
        # dy = D^-1 Q^T (dQ Q^T (x - c) ... ): with the part's frame turning at w_p (dQ = [w_p]x Q),
        # dy_p = D^-1 Q^T ((x - c) x w_p - dc_p), so grad . dy_p = w_p . (v x (x - c)) - v . dc_p
        # with v = Q D^-1 grad: per part, two (n, 3) @ (3, P) products
        q = placed.axes  # (F, K, 3, 3)
        v = np.einsum("fnac,fnc->fna", q[np.arange(len(frames))[:, None], part], grad / rb)
        relb = np.take_along_axis(rel, part[..., None, None], 2)[:, :, 0]
        a = np.cross(v, relb)
        w = body.rotation_jacobian[:, self.volume.joints]  # (F, K, 3, P)
        jac = np.zeros(r.shape + (w.shape[-1],))
        for f in range(len(frames)):
            for k in np.unique(part[f][ok[f]]):
                rows = np.flatnonzero((part[f] == k) & ok[f])
                jac[f, rows] = a[f, rows] @ w[f, k] - v[f, rows] @ placed.d_centres[f, k]
        return r, jac

    def observed(self, frames: NDArray) -> NDArray:
        return self._valid[np.asarray(frames)]

    @property
    def known_noise(self) -> bool:
        """The refinement keeps ``sigma``: an outlier's residual is 0 whatever the noise, so the
        residuals' RMS would understate it."""
        return True

    def subset(self, frames: NDArray) -> ImplicitSurfaceTerm:
        return replace(self, clouds=PointClouds(self.clouds.points[np.asarray(frames)]))

    def coarse(self) -> ImplicitSurfaceTerm:
        """At most ``SEARCH_POINTS`` points per frame (an even spread of the cloud's order), for
        the start search."""
        n = self.clouds.points.shape[1]
        if n <= SEARCH_POINTS:
            return self
        keep = np.linspace(0, n - 1, SEARCH_POINTS).round().astype(int)
        return replace(self, clouds=PointClouds(self.clouds.points[:, keep]))

    def locate(self, skeleton: Skeleton, frame: int) -> NDArray | None:
        """The cloud's median point (a body's points gather about the pelvis), or None."""
        pts = self.clouds.points[frame][self._valid[frame]]
        return np.median(pts, axis=0) if len(pts) else None
