"""The priors of eq. 10, for the sliding window and the whole sequence alike.

Every prior is linear in the state: rows ``w * (A s - b)`` — second differences of the phase
and the root pose (smooth motion), first differences of the phase about the training cadence,
the PPCA prior on the style and its random walk in time. :class:`PriorWeights` holds their
square-root weights at one frame rate (from the model, the options and the fps);
:class:`LinearPrior` collects rows as sparse entries, densely for a window or as a CSR matrix
for a sequence; :func:`window_prior` assembles the window's (eq. 7's layout, with the two
committed frames before it held fixed), and :class:`WindowPrior` keeps its structure, which
every window of a track shares, so that each window only forms its right-hand side.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..models import MotionModel
from .layout import WindowLayout
from .options import TrackerOptions

_COEFFS = {1: (1.0, -1.0), 2: (1.0, -2.0, 1.0)}


def cadence(model: MotionModel, fps: float) -> tuple[float, float]:
    """Mean phase advance per frame of the model's training cycles at ``fps``, and its spread
    (floored at 20 % of the mean)."""
    d = model.durations
    mean = model.mean_duration()
    rel = float(np.std(d) / mean) if d is not None and len(d) > 1 else 0.0
    rate = 1.0 / (mean * fps)
    return rate, rate * max(rel, 0.2)


@dataclass(frozen=True)
class PriorWeights:
    """Square-root weights of eq. 10's priors at one frame rate.

    Attributes
    ----------
    mu : phase second difference
    g : (6,) root pose second difference (translation, then angles)
    alpha_rate : the style's change from one frame (or window) to the next
    alpha : (m,) the PPCA prior on the style, sqrt(style_prior) / sqrt(lambda_i)
    style_sd : (m,) sqrt(lambda_i), the prior standard deviations of the style
    cadence_rate : expected phase advance per frame (cyclic models; 0 otherwise)
    cadence : weight of the phase advance about ``cadence_rate`` (0: no cadence prior)
    """

    mu: float
    g: NDArray
    alpha_rate: float
    alpha: NDArray
    style_sd: NDArray
    cadence_rate: float = 0.0
    cadence: float = 0.0

    @classmethod
    def of(cls, model: MotionModel, options: TrackerOptions, fps: float, m: int | None = None) -> PriorWeights:
        """The weights ``options`` ask for at ``fps``, for the first ``m`` eigen-motions."""
        m = model.n_components if m is None else m
        dt2 = 1.0 / fps**2
        sd = np.sqrt(model.pca.eigenvalues_[:m])
        rate, spread = cadence(model, fps) if model.cyclic else (0.0, 1.0)
        use_cadence = model.cyclic and options.cadence_prior > 0
        return cls(
            mu=1.0 / (options.sigma_mu_accel * dt2),
            g=np.array([1.0 / (options.sigma_root_accel * dt2)] * 3 + [1.0 / (options.sigma_rot_accel * dt2)] * 3),
            alpha_rate=1.0 / (options.sigma_alpha_rate / np.sqrt(fps)),
            alpha=np.sqrt(options.style_prior) / sd,
            style_sd=sd,
            cadence_rate=rate,
            cadence=float(np.sqrt(options.cadence_prior) / spread) if use_cadence else 0.0,
        )

    def with_root_accel(self, sigma: float, fps: float) -> PriorWeights:
        """The same weights with the root translation's acceleration sd ``sigma`` (m/s^2)."""
        g = self.g.copy()
        g[:3] = fps**2 / sigma
        return replace(self, g=g)


class LinearPrior:
    """Rows ``A s - b`` over a state of ``n_state`` unknowns, collected as sparse entries."""

    def __init__(self, n_state: int):
        self.n_state = n_state
        self.n_rows = 0
        self._rows: list[NDArray] = []
        self._cols: list[NDArray] = []
        self._vals: list[NDArray] = []
        self._rhs: list[NDArray] = []

    def add(
        self, rows: NDArray, cols: NDArray, vals: NDArray, count: int, rhs: NDArray | None = None, scale: float = 1.0
    ) -> None:
        """``count`` rows with entries (rows, cols, vals) (rows numbered 0..count-1), right-hand
        side ``rhs`` (zeros when None), all times ``scale``."""
        self._rows.append(np.asarray(rows, np.intp) + self.n_rows)
        self._cols.append(np.asarray(cols, np.intp))
        self._vals.append(np.asarray(vals, float) * scale)
        self._rhs.append(np.zeros(count) if rhs is None else np.asarray(rhs, float).reshape(count) * scale)
        self.n_rows += count

    def difference(
        self,
        n: int,
        width: int,
        offset: int,
        weight: NDArray | float,
        order: int,
        history: NDArray | None = None,
        target: NDArray | None = None,
        scale: float = 1.0,
    ) -> None:
        """Rows ``weight * (finite difference of order 1 or 2 of x_j - target_j)`` for frames j of
        n, where frame j's ``width`` unknowns sit at ``offset + width * j``. ``history`` (h,
        width) holds fixed values of frames -h..-1 (their part goes to the right-hand side);
        frames whose difference would reach before the history get no row. ``target`` (n,
        width) is subtracted from the difference (zero when None)."""
        coeffs = _COEFFS[order]
        h = 0 if history is None else len(history)
        j = np.arange(max(order - h, 0), n)
        if not len(j):
            return
        w = np.broadcast_to(np.asarray(weight, float), (width,))
        c = np.arange(width)
        row = ((j - j[0])[:, None] * width + c).reshape(-1)
        rhs = np.zeros((len(j), width))
        rows, cols, vals = [], [], []
        for k, a in enumerate(coeffs):
            frame = j - k
            inside = frame >= 0
            rows.append(row.reshape(len(j), width)[inside].reshape(-1))
            cols.append((offset + frame[inside, None] * width + c).reshape(-1))
            vals.append(np.tile(a * w, int(inside.sum())))
            if (~inside).any():
                assert history is not None
                rhs[~inside] -= a * w * np.asarray(history, float).reshape(h, width)[frame[~inside]]
        if target is not None:
            rhs += w * np.asarray(target, float).reshape(n, width)[j]
        self.add(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), len(j) * width, rhs, scale)

    def diagonal(
        self, cols: NDArray, weight: NDArray | float, target: NDArray | None = None, scale: float = 1.0
    ) -> None:
        """Rows ``weight * (s[cols] - target)``, one per column."""
        cols = np.asarray(cols, np.intp)
        w = np.broadcast_to(np.asarray(weight, float), cols.shape)
        rhs = None if target is None else w * np.asarray(target, float)
        self.add(np.arange(len(cols)), cols, w, len(cols), rhs, scale)

    def dense(self) -> tuple[NDArray, NDArray]:
        """(A (rows, n_state), b (rows,)); entries are placed, not summed (each (row, col) once)."""
        a = np.zeros((self.n_rows, self.n_state))
        if self._rows:
            a[np.concatenate(self._rows), np.concatenate(self._cols)] = np.concatenate(self._vals)
        return a, self.rhs()

    def sparse(self) -> tuple[sp.csr_matrix, NDArray]:
        """(A as CSR (duplicate entries summed), b)."""
        if not self._rows:
            return sp.csr_matrix((0, self.n_state)), np.zeros(0)
        a = sp.csr_matrix(
            (np.concatenate(self._vals), (np.concatenate(self._rows), np.concatenate(self._cols))),
            shape=(self.n_rows, self.n_state),
        )
        return a, self.rhs()

    def rhs(self) -> NDArray:
        return np.concatenate(self._rhs) if self._rhs else np.zeros(0)


def window_prior(
    weights: PriorWeights,
    layout: WindowLayout,
    history_mu: NDArray,
    history_g: NDArray,
    alpha_hat: NDArray | None = None,
    activity: NDArray | None = None,
) -> tuple[NDArray, NDArray]:
    """The window's prior rows (A, b), dense, over eq. 7's state: smooth phase and root pose
    (second differences leaning on up to two committed frames, ``history_mu`` (h,) and
    ``history_g`` (h, 6)), the phase advancing at the cadence times the legs' ``activity``
    (f,) (cyclic models), the PPCA style prior, and the style's change from the previous
    window's ``alpha_hat``."""
    f, m = layout.f, layout.m
    prior = LinearPrior(layout.n_state)
    prior.difference(f, 1, layout.mu_start, weights.mu, 2, history=np.asarray(history_mu).reshape(-1, 1))
    prior.difference(f, 6, layout.g_start, weights.g, 2, history=np.asarray(history_g).reshape(-1, 6))
    if weights.cadence > 0:
        act = np.ones(f) if activity is None else np.asarray(activity, float)
        last = np.asarray(history_mu)[-1:].reshape(-1, 1)
        prior.difference(f, 1, layout.mu_start, weights.cadence, 1, history=last, target=weights.cadence_rate * act)
    prior.diagonal(np.arange(m), weights.alpha)
    if alpha_hat is not None:
        prior.diagonal(np.arange(m), weights.alpha_rate, alpha_hat)
    return prior.dense()


@dataclass(frozen=True, eq=False)
class WindowPrior:
    """The window's prior rows for one structure — window length f, h committed frames, with or
    without the previous window's style: ``a`` is fixed and the right-hand side is linear in
    the values the rows lean on, b = ``b_of`` @ [history_mu (h), history_g (6h), activity (f),
    alpha_hat (m, when used)]."""

    a: NDArray
    b_of: NDArray
    h: int
    with_alpha_hat: bool

    @classmethod
    def build(cls, weights: PriorWeights, layout: WindowLayout, h: int, with_alpha_hat: bool) -> WindowPrior:
        f, m = layout.f, layout.m
        n_extra = 7 * h + f + (m if with_alpha_hat else 0)

        def assemble(x: NDArray) -> tuple[NDArray, NDArray]:
            alpha_hat = x[7 * h + f :] if with_alpha_hat else None
            return window_prior(weights, layout, x[:h], x[h : 7 * h].reshape(h, 6), alpha_hat, x[7 * h : 7 * h + f])

        a, b0 = assemble(np.zeros(n_extra))
        b_of = np.column_stack([assemble(np.eye(n_extra)[i])[1] - b0 for i in range(n_extra)]) if n_extra else None
        a.flags.writeable = False
        return cls(a, np.zeros((len(a), 0)) if b_of is None else b_of, h, with_alpha_hat)

    def rows(
        self, history_mu: NDArray, history_g: NDArray, alpha_hat: NDArray | None, activity: NDArray
    ) -> tuple[NDArray, NDArray]:
        """(A, b) for these values (A shared, read-only)."""
        parts = [
            np.asarray(history_mu, float).reshape(-1),
            np.asarray(history_g, float).reshape(-1),
            np.asarray(activity, float).reshape(-1),
        ]
        if self.with_alpha_hat:
            assert alpha_hat is not None
            parts.append(np.asarray(alpha_hat, float))
        return self.a, self.b_of @ np.concatenate(parts)
