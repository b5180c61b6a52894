"""The PCA motion model (section 3.1): psi(mu, alpha) = Theta_0(mu) + sum_i alpha_i Theta_i(mu).

A training motion is S poses of D joint angles sampled at phases ``mu_k``; flattened, the
M motions are the rows of the data matrix whose principal directions are the eigen-motions.
Between samples, each eigen-motion is a Catmull-Rom spline in mu (periodic for cyclic models,
clamped at the ends for acyclic ones), so psi and its derivatives in mu and alpha are exact
and cheap: ``d psi / d alpha_i = Theta_i(mu)``, ``d psi / d mu = Theta_0'(mu) + sum alpha_i Theta_i'(mu)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


def spline_weights(mu: NDArray, n_samples: int, cyclic: bool) -> tuple[NDArray, NDArray, NDArray]:
    """Catmull-Rom sample indices (F, 4), weights (F, 4) and d weights / d mu (F, 4)."""
    mu = np.asarray(mu, dtype=float)
    if cyclic:
        u = np.mod(mu, 1.0) * n_samples  # samples at k / S, k = 0..S-1, periodic
        k = np.floor(u).astype(int)
        t = u - k
        idx = np.mod(k[:, None] + np.arange(-1, 3), n_samples)
        scale = float(n_samples)
    else:
        u = np.clip(mu, 0.0, 1.0) * (n_samples - 1)  # samples at k / (S - 1), ends clamped
        k = np.minimum(np.floor(u).astype(int), n_samples - 2)
        t = u - k
        idx = np.clip(k[:, None] + np.arange(-1, 3), 0, n_samples - 1)
        scale = float(n_samples - 1)
    t2, t3 = t * t, t * t * t
    w = 0.5 * np.stack([-t3 + 2 * t2 - t, 3 * t3 - 5 * t2 + 2, -3 * t3 + 4 * t2 + t, t3 - t2], axis=1)
    dw = 0.5 * np.stack([-3 * t2 + 4 * t - 1, 9 * t2 - 10 * t, -9 * t2 + 8 * t + 1, 3 * t2 - 2 * t], axis=1)
    if not cyclic:
        outside = (mu < 0.0) | (mu > 1.0)  # clamped: constant beyond the ends
        dw[outside] = 0.0
    return idx, w, dw * scale


def sample_phases(n_samples: int, cyclic: bool) -> NDArray:
    """Phases of the stored samples: k / S (cyclic, S unique samples) or k / (S - 1)."""
    return np.arange(n_samples) / (n_samples if cyclic else n_samples - 1)


@dataclass(frozen=True)
class PoseEval:
    """psi at F phases with its derivatives.

    Attributes
    ----------
    pose : ndarray, shape (F, D)
    d_alpha : ndarray, shape (F, D, m)
    d_mu : ndarray, shape (F, D)
    """

    pose: NDArray
    d_alpha: NDArray
    d_mu: NDArray


class PCAMotionModel:
    """Linear subspace model of time-normalised motions (sklearn-style estimator).

    Parameters
    ----------
    n_components : int, optional
        m. By default the smallest m with Q(m) >= ``variance``.
    variance : float
        Target fraction of variance Q(m) when ``n_components`` is not given (paper: 0.9).
    cyclic : bool
        Whether the phase is periodic (walk, run) or clamped (golf).

    Attributes (after ``fit``)
    --------------------------
    mean_ : (S, D) mean motion Theta_0
    components_ : (m, S, D) eigen-motions Theta_i (orthonormal as flattened vectors)
    eigen_motions_ : (r, S, D) every eigen-motion with a non-zero eigenvalue (components_ is the first m)
    eigenvalues_ : (r,) all non-zero eigenvalues lambda_i, decreasing
    n_components_ : int
    noise_variance_ : float, the PPCA sigma^2 (mean discarded variance per dimension)
    training_alpha_ : (M, m) style coefficients of the training motions
    """

    def __init__(self, n_components: int | None = None, variance: float = 0.9, cyclic: bool = True):
        self.n_components = n_components
        self.variance = variance
        self.cyclic = cyclic

    # ------------------------------------------------------------------ fitting
    def fit(self, motions: NDArray) -> PCAMotionModel:
        """Learn from ``motions`` of shape (M, S, D) (M >= 2)."""
        x = np.asarray(motions, dtype=float)
        if x.ndim != 3:
            raise ValueError(f"motions must have shape (M, S, D), got {x.shape}")
        if len(x) < 2:
            raise ValueError(f"need at least 2 training motions, got {len(x)}")
        if not np.all(np.isfinite(x)):
            raise ValueError("training motions contain NaN or inf")
        m_count, s, d = x.shape
        flat = x.reshape(m_count, -1)
        mean = flat.mean(0)
        _, sv, vt = np.linalg.svd(flat - mean, full_matrices=False)
        # deterministic signs: the largest-magnitude entry of each eigen-motion is positive
        signs = np.sign(vt[np.arange(len(vt)), np.argmax(np.abs(vt), axis=1)])
        signs[signs == 0] = 1.0
        vt *= signs[:, None]
        lam = sv**2 / (m_count - 1)
        keep = lam > lam.max() * 1e-12 if lam.max() > 0 else np.zeros_like(lam, bool)
        lam, vt = lam[keep], vt[keep]
        if len(lam) == 0:
            raise ValueError("all training motions are identical; nothing to learn")
        q = np.cumsum(lam) / lam.sum()
        if self.n_components is not None:
            m = int(self.n_components)
            if not 1 <= m <= len(lam):
                raise ValueError(f"n_components={m} must be between 1 and {len(lam)}")
        else:
            m = int(np.searchsorted(q, self.variance - 1e-12) + 1)
        self.mean_ = mean.reshape(s, d)
        self.eigen_motions_ = vt.reshape(len(vt), s, d)
        self.eigenvalues_ = lam
        self._all_training_alpha = (flat - mean) @ vt.T
        self._set_components(m)
        return self

    def _set_components(self, m: int) -> None:
        self.n_components_ = m
        self.components_ = self.eigen_motions_[:m]
        self.training_alpha_ = self._all_training_alpha[:, :m]
        dim = self.mean_.size
        self.noise_variance_ = float(self.eigenvalues_[m:].sum() / max(dim - m, 1))
        self._stack()

    def truncated(self, m: int) -> PCAMotionModel:
        """The same model with its first ``m`` eigen-motions (1 <= m <= all that are stored)."""
        if not 1 <= m <= len(self.eigen_motions_):
            raise ValueError(f"m must be between 1 and {len(self.eigen_motions_)}, got {m}")
        out = PCAMotionModel(n_components=m, variance=self.variance, cyclic=self.cyclic)
        out.mean_, out.eigen_motions_, out.eigenvalues_ = self.mean_, self.eigen_motions_, self.eigenvalues_
        out._all_training_alpha = self._all_training_alpha
        out._set_components(m)
        return out

    def _stack(self) -> None:
        self._basis = np.concatenate([self.mean_[None], self.components_], axis=0)  # (m + 1, S, D)

    @property
    def basis(self) -> NDArray:
        """(m + 1, S, D): the mean motion then the m eigen-motions, S samples of D angles each
        (the Catmull-Rom control points of psi; read-only)."""
        view = self._basis.view()
        view.flags.writeable = False
        return view

    @classmethod
    def from_arrays(cls, mean, eigen_motions, eigenvalues, cyclic, training_alpha, n_components) -> PCAMotionModel:
        """Rebuild a fitted model (``eigen_motions`` and ``training_alpha`` may hold more than m)."""
        obj = cls(n_components=n_components, cyclic=cyclic)
        obj.mean_ = np.asarray(mean, float)
        obj.eigen_motions_ = np.asarray(eigen_motions, float)
        obj.eigenvalues_ = np.asarray(eigenvalues, float)
        obj._all_training_alpha = np.asarray(training_alpha, float)
        obj._set_components(int(n_components))
        return obj

    # ----------------------------------------------------------------- queries
    @property
    def n_samples(self) -> int:
        return int(self.mean_.shape[0])

    @property
    def n_dofs(self) -> int:
        return int(self.mean_.shape[1])

    def q(self, m: int | None = None) -> NDArray:
        """Q(m) of eq. 5 (a 0-d array) for one m; all of Q(1..r) when m is None."""
        q = np.cumsum(self.eigenvalues_) / self.eigenvalues_.sum()
        return q if m is None else q[m - 1]

    def motion(self, alpha: NDArray) -> NDArray:
        """Theta_0 + sum_i alpha_i Theta_i at the stored samples, shape (..., S, D)."""
        a = np.asarray(alpha, float)
        return self.mean_ + np.tensordot(a, self.components_, axes=(-1, 0))

    def project(self, motions: NDArray) -> NDArray:
        """Style coefficients of motions (..., S, D) (orthogonal projection), shape (..., m)."""
        x = np.asarray(motions, float) - self.mean_
        return np.tensordot(x, self.components_, axes=([-2, -1], [1, 2]))

    def reconstruct(self, motions: NDArray, m: int | None = None) -> NDArray:
        """Project onto the first m eigen-motions and back."""
        m = self.n_components_ if m is None else m
        a = self.project(motions)[..., :m]
        return self.mean_ + np.tensordot(a, self.components_[:m], axes=(-1, 0))

    def pose(self, mu: NDArray, alpha: NDArray) -> PoseEval:
        """psi(mu, alpha) with derivatives, for F phases sharing one alpha (m,) or each its own (F, m)."""
        mu = np.atleast_1d(np.asarray(mu, float))
        a = np.asarray(alpha, float)
        idx, w, dw = spline_weights(mu, self.n_samples, self.cyclic)
        samples = self._basis[:, idx]  # (m + 1, F, 4, D)
        at = np.einsum("kfsd,fs->fkd", samples, w)  # (F, m + 1, D)
        dat = np.einsum("kfsd,fs->fkd", samples, dw)
        coef = np.broadcast_to(a, (len(mu), self.n_components_))
        pose = at[:, 0] + np.einsum("fk,fkd->fd", coef, at[:, 1:])
        d_mu = dat[:, 0] + np.einsum("fk,fkd->fd", coef, dat[:, 1:])
        return PoseEval(pose, np.swapaxes(at[:, 1:], 1, 2), d_mu)

    def angles(self, mu: NDArray, alpha: NDArray, chunk: int = 256) -> NDArray:
        """psi(mu, alpha) alone, (F, D): :meth:`pose` without its derivatives, evaluated
        ``chunk`` phases at a time, so that a long sequence needs no (m + 1, F, 4, D) basis."""
        mu = np.atleast_1d(np.asarray(mu, float))
        a = np.asarray(alpha, float)
        out = np.empty((len(mu), self.mean_.shape[-1]))
        for start in range(0, len(mu), chunk):
            part = slice(start, start + chunk)
            idx, w, _ = spline_weights(mu[part], self.n_samples, self.cyclic)
            at = np.einsum("kfsd,fs->fkd", self._basis[:, idx], w)  # (f, m + 1, D)
            coef = np.broadcast_to(a if a.ndim == 1 else a[part], (len(at), self.n_components_))
            out[part] = at[:, 0] + np.einsum("fk,fkd->fd", coef, at[:, 1:])
        return out

    # ------------------------------------------------------------- densities
    def log_prior(self, alpha: NDArray) -> NDArray:
        """log N(alpha; 0, diag(lambda_1..m)), the PPCA prior on style."""
        a = np.asarray(alpha, float)
        lam = self.eigenvalues_[: self.n_components_]
        return -0.5 * ((a**2 / lam).sum(-1) + np.log(2 * np.pi * lam).sum())

    def log_density(self, motions: NDArray) -> NDArray:
        """Probabilistic PCA log density of whole motions (..., S, D)."""
        x = np.asarray(motions, float) - self.mean_
        flat = x.reshape(x.shape[:-2] + (-1,))
        dim = flat.shape[-1]
        m = self.n_components_
        lam = self.eigenvalues_[:m]
        s2 = max(self.noise_variance_, 1e-12)
        a = flat @ self.components_.reshape(m, -1).T
        resid = (flat**2).sum(-1) - (a**2).sum(-1)
        maha = (a**2 / lam).sum(-1) + resid / s2
        logdet = np.log(lam).sum() + (dim - m) * np.log(s2)
        return -0.5 * (maha + logdet + dim * np.log(2 * np.pi))

    def sample_alpha(self, rng: np.random.Generator, n: int = 1, scale: float = 1.0) -> NDArray:
        """Style coefficients drawn from the PPCA prior, shape (n, m)."""
        lam = self.eigenvalues_[: self.n_components_]
        return rng.normal(size=(n, self.n_components_)) * np.sqrt(lam) * scale
