"""Jacobians of problems whose unknowns come frame by frame, and their banded normal equations.

In the whole-sequence refinement every residual is either a constant linear prior, or belongs
to one frame (an observation: its rows touch that frame's unknowns only), or to a pair of
consecutive frames (a foot that must not slide). Kept in those blocks, J^T J is assembled
directly as a band — the per-frame blocks by batched dense products, the constant priors'
part once — instead of by a general sparse matrix product, and solved by a banded Cholesky
factorisation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import solveh_banded


@dataclass
class FrameLayout:
    """Where each frame's P unknowns sit in the state vector (``frame_cols``, (n, P)), and the
    constant rows ``const`` (sparse, all columns) whose part of J^T J is computed once (on the
    first :meth:`FrameBlockJacobian.normal_equations`; that needs every unknown to belong to
    one frame — ``frame_cols`` a permutation of the state)."""

    frame_cols: NDArray
    const: sp.csr_matrix

    def __post_init__(self) -> None:
        self.n, self.p = self.frame_cols.shape
        self._band: tuple | None = None

    def band_parts(self) -> tuple[NDArray, NDArray, NDArray]:
        """(order: band position -> state index, its inverse, the const rows' J^T J as a band)."""
        if self._band is None:
            order = self.frame_cols.reshape(-1)
            if not np.array_equal(np.sort(order), np.arange(self.const.shape[1])):
                raise ValueError("a banded solve needs every unknown in exactly one frame")
            inverse = np.empty_like(order)
            inverse[order] = np.arange(len(order))
            gram = (self.const.T @ self.const).tocsr()
            rows = np.repeat(np.arange(gram.shape[0]), np.diff(gram.indptr))
            i, j = inverse[rows], inverse[gram.indices]
            low = i >= j
            width = max(int((i[low] - j[low]).max()) if low.any() else 0, 2 * self.p - 1)
            band = np.zeros((width + 1, len(order)))
            np.add.at(band, (i[low] - j[low], j[low]), gram.data[low])
            self._band = (order, inverse, band)
        return self._band


@dataclass
class FrameBlockJacobian:
    """J = [const; blocks...] in residual order. A ``("frame", V)`` block holds rows of each
    frame on its own unknowns, V (n, R, P); a ``("pair", A, B)`` block rows of each pair of
    consecutive frames, A on frame t - 1's and B on frame t's unknowns, both (n - 1, R, P)."""

    layout: FrameLayout
    blocks: list[tuple]

    @property
    def shape(self) -> tuple[int, int]:
        rows = self.layout.const.shape[0] + sum(b[1].shape[0] * b[1].shape[1] for b in self.blocks)
        return rows, self.layout.const.shape[1]

    def tosparse(self) -> sp.csr_matrix:
        lay = self.layout
        n_state = lay.const.shape[1]

        def rows_on(values: NDArray, cols: NDArray) -> sp.csr_matrix:
            n_rows = values.shape[0] * values.shape[1]
            ri = np.repeat(np.arange(n_rows), lay.p)
            ci = np.broadcast_to(cols[:, None, :], values.shape).reshape(-1)
            return sp.csr_matrix((values.reshape(-1), (ri, ci)), shape=(n_rows, n_state))

        parts = [lay.const]
        for kind, *vals in self.blocks:
            if kind == "frame":
                parts.append(rows_on(vals[0], lay.frame_cols))
            else:
                parts.append(rows_on(vals[0], lay.frame_cols[:-1]) + rows_on(vals[1], lay.frame_cols[1:]))
        return sp.vstack(parts, format="csr")

    def toarray(self) -> NDArray:
        return self.tosparse().toarray()

    def normal_equations(self, r: NDArray) -> tuple[BandedNormal, NDArray]:
        """J^T J (as a band, frame order) and J^T r (state order)."""
        lay = self.layout
        n, p = lay.n, lay.p
        order, inverse, const_band = lay.band_parts()
        ab = const_band.copy()
        n0 = lay.const.shape[0]
        g = lay.const.T @ r[:n0]
        gb = np.zeros((n, p))  # per-frame parts of J^T r, frame order
        diag = np.zeros((n, p, p))  # J^T J blocks of each frame with itself
        off = np.zeros((n - 1, p, p)) if n > 1 else None  # of frame t with frame t - 1
        at = n0
        for kind, *vals in self.blocks:
            rows = vals[0].shape[0] * vals[0].shape[1]
            rk = r[at : at + rows].reshape(vals[0].shape[:2])[..., None]
            at += rows
            if kind == "frame":
                vt = np.swapaxes(vals[0], 1, 2)
                diag += vt @ vals[0]
                gb += (vt @ rk)[..., 0]
            else:
                a, b = vals
                at_, bt = np.swapaxes(a, 1, 2), np.swapaxes(b, 1, 2)
                diag[:-1] += at_ @ a
                diag[1:] += bt @ b
                assert off is not None
                off += bt @ a
                gb[:-1] += (at_ @ rk)[..., 0]
                gb[1:] += (bt @ rk)[..., 0]
        pl, ql = np.tril_indices(p)
        ab[(pl - ql)[None, :], (p * np.arange(n))[:, None] + ql[None, :]] += diag[:, pl, ql]
        if off is not None and off.any():
            pf, qf = np.divmod(np.arange(p * p), p)  # the whole block lies below the diagonal
            ab[(p + pf - qf)[None, :], (p * np.arange(n - 1))[:, None] + qf[None, :]] += off.reshape(n - 1, -1)
        g = np.asarray(g, float).copy()
        g[order] += gb.reshape(-1)
        return BandedNormal(ab, order, inverse), g


@dataclass
class BandedNormal:
    """A symmetric positive-definite matrix stored as its lower band in frame order."""

    band: NDArray
    order: NDArray
    inverse: NDArray

    def diagonal(self) -> NDArray:
        return self.band[0][self.inverse]

    def solve(self, damping: NDArray, b: NDArray) -> NDArray:
        """(H + diag(damping))^-1 b, in state order."""
        ab = self.band.copy()
        ab[0] += damping[self.order]
        return solveh_banded(ab, b[self.order], lower=True)[self.inverse]
