"""Where the unknowns sit, and the chain rule from pose derivatives to state derivatives.

The window's state (eq. 7) is ``S_t = [alpha (m), mu_t..mu_{t+f-1}, g_t..g_{t+f-1} (6 each)]``:
:class:`WindowLayout` packs and unpacks it, for the Python path and the compiled kernel alike.

A term differentiates its residuals with respect to a frame's pose parameters
``[g (6), theta (D)]``; with ``theta = psi(mu, alpha) (+ delta)`` (eqs. 11-13),
:func:`frame_state_jacobian` turns them into derivatives with respect to the frame's own
unknowns ``[alpha (m), mu (1), g (6) (, delta (D))]`` — the one chain rule the window and the
refinement share (the compiled kernel has its own copy, tested equal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..models import PoseEval


@dataclass(frozen=True)
class WindowLayout:
    """Eq. 7's state for a window of ``f`` frames and ``m`` eigen-motions."""

    m: int
    f: int

    @property
    def n_state(self) -> int:
        return self.m + 7 * self.f

    @property
    def mu_start(self) -> int:
        return self.m

    @property
    def g_start(self) -> int:
        return self.m + self.f

    @property
    def alpha(self) -> slice:
        return slice(0, self.m)

    @property
    def mu(self) -> slice:
        return slice(self.m, self.m + self.f)

    @property
    def g(self) -> slice:
        return slice(self.g_start, self.n_state)

    def g_of(self, j: int) -> slice:
        """Frame j's root pose (6 unknowns)."""
        return slice(self.g_start + 6 * j, self.g_start + 6 * j + 6)

    def pack(self, alpha: NDArray, mu: NDArray, g: NDArray) -> NDArray:
        return np.concatenate([np.asarray(alpha, float), np.asarray(mu, float), np.asarray(g, float).reshape(-1)])

    def unpack(self, s: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """(alpha (m,), mu (f,), g (f, 6)) — views of ``s``."""
        return s[self.alpha], s[self.mu], s[self.g].reshape(self.f, 6)

    def scatter(self, block: NDArray) -> NDArray:
        """Per-frame state derivatives (f, n, m + 7) from :func:`frame_state_jacobian` -> the
        window's dense Jacobian rows (f * n, n_state), frame by frame."""
        f, n, _ = block.shape
        m = self.m
        full = np.zeros((f, n, self.n_state))
        full[:, :, :m] = block[..., :m]
        full[np.arange(f), :, self.mu_start + np.arange(f)] = block[..., m]
        for j in range(f):
            full[j, :, self.g_of(j)] = block[j, :, m + 1 : m + 7]
        return full.reshape(f * n, self.n_state)


def frame_state_jacobian(jp: NDArray, pe: PoseEval, residual: bool = False) -> NDArray:
    """d r / d [alpha, mu, g (, delta)] per frame, (F, n, m + 7 (+ D)), from the derivatives
    ``jp`` (F, n, 6 + D (+ more)) with respect to each frame's pose parameters (columns beyond
    6 + D, e.g. the body's offsets, are not the frame's and are dropped) and psi's derivatives
    ``pe`` (eqs. 11-13). ``residual``: theta = psi + delta, and delta's columns are d r / d theta."""
    n_pose = 6 + pe.pose.shape[-1]
    jt = jp[..., 6:n_pose]
    parts = [jt @ pe.d_alpha, np.einsum("fnd,fd->fn", jt, pe.d_mu)[..., None], jp[..., :6]]
    return np.concatenate(parts + ([jt] if residual else []), axis=-1)
