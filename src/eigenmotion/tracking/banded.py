"""Jacobians of problems whose unknowns come frame by frame, and their banded normal equations.

In the whole-sequence refinement every residual is either a constant linear prior, or belongs
to one frame (an observation: its rows touch that frame's unknowns only), or to a pair of
consecutive frames (a foot that must not slide). Kept in those blocks, J^T J is assembled
directly as a band — the per-frame blocks by batched dense products, the constant priors'
part once — instead of by a general sparse matrix product, and solved by a banded Cholesky
factorisation.

A few unknowns may be shared by all frames (the body's proportions): they come last in the
state, a frame's rows may touch them too, and J^T J becomes a band bordered by a few dense
rows and columns (an arrowhead), solved by the Schur complement of the band.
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
    first :meth:`FrameBlockJacobian.normal_equations`; that needs every unknown but the last
    ``n_global`` to belong to one frame — ``frame_cols`` a permutation of the rest). The
    ``n_global`` last unknowns are shared by all frames."""

    frame_cols: NDArray
    const: sp.csr_matrix
    n_global: int = 0

    def __post_init__(self) -> None:
        self.n, self.p = self.frame_cols.shape
        self._band: tuple | None = None

    def band_parts(self) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        """(order: band position -> state index, its inverse, the const rows' J^T J as a band,
        their frame x global part (N_f, S) in band order, their global x global part (S, S))."""
        if self._band is None:
            order = self.frame_cols.reshape(-1)
            n_frame = self.const.shape[1] - self.n_global
            if not np.array_equal(np.sort(order), np.arange(n_frame)):
                raise ValueError("a banded solve needs every unknown but the shared ones in exactly one frame")
            inverse = np.empty(self.const.shape[1], dtype=np.intp)
            inverse[order] = np.arange(len(order))
            inverse[n_frame:] = -1
            gram = (self.const.T @ self.const).tocsr()
            rows = np.repeat(np.arange(gram.shape[0]), np.diff(gram.indptr))
            cols, vals = gram.indices, gram.data
            ff = (rows < n_frame) & (cols < n_frame)
            i, j = inverse[rows[ff]], inverse[cols[ff]]
            low = i >= j
            width = max(int((i[low] - j[low]).max()) if low.any() else 0, 2 * self.p - 1)
            band = np.zeros((width + 1, len(order)))
            np.add.at(band, (i[low] - j[low], j[low]), vals[ff][low])
            fs = np.zeros((len(order), self.n_global))
            ss = np.zeros((self.n_global, self.n_global))
            sel = (rows < n_frame) & (cols >= n_frame)
            np.add.at(fs, (inverse[rows[sel]], cols[sel] - n_frame), vals[sel])
            sel = (rows >= n_frame) & (cols >= n_frame)
            np.add.at(ss, (rows[sel] - n_frame, cols[sel] - n_frame), vals[sel])
            self._band = (order, inverse, band, fs, ss)
        return self._band


@dataclass
class FrameBlockJacobian:
    """J = [const; blocks...] in residual order. A ``("frame", V)`` block holds rows of each
    frame on its own unknowns, V (n, R, P); a ``("pair", A, B)`` block rows of each pair of
    consecutive frames, A on frame t - 1's and B on frame t's unknowns, both (n - 1, R, P).
    Either may end with G, the same rows on the shared unknowns ((n, R, S) or (n - 1, R, S)); a
    ``("shared", G)`` block holds rows on the shared unknowns alone, G (R, S)."""

    layout: FrameLayout
    blocks: list[tuple]

    @property
    def shape(self) -> tuple[int, int]:
        rows = self.layout.const.shape[0] + sum(_n_rows(b) for b in self.blocks)
        return rows, self.layout.const.shape[1]

    def tosparse(self) -> sp.csr_matrix:
        lay = self.layout
        n_state = lay.const.shape[1]

        def rows_on(values: NDArray, cols: NDArray) -> sp.csr_matrix:
            n_rows = values.shape[0] * values.shape[1]
            ri = np.repeat(np.arange(n_rows), lay.p)
            ci = np.broadcast_to(cols[:, None, :], values.shape).reshape(-1)
            return sp.csr_matrix((values.reshape(-1), (ri, ci)), shape=(n_rows, n_state))

        def shared(values: NDArray) -> sp.csr_matrix:
            n_rows = values.shape[0] * values.shape[1]
            dense = np.zeros((n_rows, n_state))
            dense[:, n_state - lay.n_global :] = values.reshape(n_rows, -1)
            return sp.csr_matrix(dense)

        parts = [lay.const]
        for kind, *vals in self.blocks:
            if kind == "shared":
                parts.append(shared(vals[0][None]))
                continue
            if kind == "frame":
                part = rows_on(vals[0], lay.frame_cols)
                extra = vals[1:]
            else:
                part = rows_on(vals[0], lay.frame_cols[:-1]) + rows_on(vals[1], lay.frame_cols[1:])
                extra = vals[2:]
            parts.append(part + shared(extra[0]) if extra else part)
        return sp.vstack(parts, format="csr")

    def toarray(self) -> NDArray:
        return self.tosparse().toarray()

    def normal_equations(self, r: NDArray) -> tuple[BandedNormal, NDArray]:
        """J^T J (as a band, frame order, bordered by the shared unknowns) and J^T r (state order)."""
        lay = self.layout
        n, p, s = lay.n, lay.p, lay.n_global
        order, inverse, const_band, const_fs, const_ss = lay.band_parts()
        ab = const_band.copy()
        n0 = lay.const.shape[0]
        g = lay.const.T @ r[:n0]
        gb = np.zeros((n, p))  # per-frame parts of J^T r, frame order
        diag = np.zeros((n, p, p))  # J^T J blocks of each frame with itself
        off = np.zeros((n - 1, p, p)) if n > 1 else None  # of frame t with frame t - 1
        fs = np.zeros((n, p, s))  # of each frame with the shared unknowns
        ss = const_ss.copy()
        gs = np.zeros(s)
        at = n0
        for kind, *vals in self.blocks:
            rows = _n_rows((kind, *vals))
            if kind == "shared":
                ss += vals[0].T @ vals[0]
                gs += vals[0].T @ r[at : at + rows]
                at += rows
                continue
            rk = r[at : at + rows].reshape(vals[0].shape[:2])[..., None]
            at += rows
            shared = vals[1 if kind == "frame" else 2 :]
            if kind == "frame":
                vt = np.swapaxes(vals[0], 1, 2)
                diag += vt @ vals[0]
                gb += (vt @ rk)[..., 0]
                if shared:
                    fs += vt @ shared[0]
            else:
                a, b = vals[:2]
                at_, bt = np.swapaxes(a, 1, 2), np.swapaxes(b, 1, 2)
                diag[:-1] += at_ @ a
                diag[1:] += bt @ b
                assert off is not None
                off += bt @ a
                gb[:-1] += (at_ @ rk)[..., 0]
                gb[1:] += (bt @ rk)[..., 0]
                if shared:
                    fs[:-1] += at_ @ shared[0]
                    fs[1:] += bt @ shared[0]
            if shared:
                gt = np.swapaxes(shared[0], 1, 2)
                ss += np.einsum("nsr,nrt->st", gt, shared[0])
                gs += np.einsum("nsr,nr->s", gt, rk[..., 0])
        pl, ql = np.tril_indices(p)
        ab[(pl - ql)[None, :], (p * np.arange(n))[:, None] + ql[None, :]] += diag[:, pl, ql]
        if off is not None and off.any():
            pf, qf = np.divmod(np.arange(p * p), p)  # the whole block lies below the diagonal
            ab[(p + pf - qf)[None, :], (p * np.arange(n - 1))[:, None] + qf[None, :]] += off.reshape(n - 1, -1)
        g = np.asarray(g, float).copy()
        g[order] += gb.reshape(-1)
        if s:
            g[len(order) :] += gs
            return BandedNormal(ab, order, inverse, const_fs + fs.reshape(n * p, s), ss), g
        return BandedNormal(ab, order, inverse), g


def _n_rows(block: tuple) -> int:
    return block[1].shape[0] if block[0] == "shared" else block[1].shape[0] * block[1].shape[1]


@dataclass
class BandedNormal:
    """A symmetric positive-definite matrix stored as its lower band in frame order, optionally
    bordered by S shared unknowns (the last of the state): ``border`` (N_f, S) in band order,
    ``corner`` (S, S)."""

    band: NDArray
    order: NDArray
    inverse: NDArray
    border: NDArray | None = None
    corner: NDArray | None = None

    def diagonal(self) -> NDArray:
        d = self.band[0][self.inverse[: len(self.order)]]
        return d if self.corner is None else np.concatenate([d, np.diag(self.corner)])

    def solve(self, damping: NDArray, b: NDArray) -> NDArray:
        """(H + diag(damping))^-1 b, in state order."""
        nf = len(self.order)
        ab = self.band.copy()
        ab[0] += damping[self.order]
        if self.border is None or self.corner is None:
            return solveh_banded(ab, b[self.order], lower=True)[self.inverse[:nf]]
        # Schur complement of the band: one factorisation for b and the border's columns
        both = solveh_banded(ab, np.column_stack([b[self.order], self.border]), lower=True)
        x_b, y = both[:, 0], both[:, 1:]
        schur = self.corner + np.diag(damping[nf:]) - self.border.T @ y
        x_s = np.linalg.solve(schur, b[nf:] - self.border.T @ x_b)
        x_f = x_b - y @ x_s
        out = np.empty(nf + len(x_s))
        out[self.order] = x_f
        out[nf:] = x_s
        return out
