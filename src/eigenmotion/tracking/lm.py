"""A small dense Levenberg-Marquardt solver with a per-iteration log."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import solveh_banded
from scipy.sparse.linalg import spsolve


@dataclass(frozen=True)
class LMOptions:
    """Iteration limit, initial damping and convergence tolerance on the relative cost decrease."""

    max_iterations: int = 10
    initial_damping: float = 1e-3
    tolerance: float = 1e-9


@dataclass
class LMResult:
    """Solution ``x``, final ``cost`` (sum of squared residuals), iterations and cost history."""

    x: NDArray
    cost: float
    iterations: int
    history: list[float] = field(default_factory=list)


def levenberg_marquardt(
    fun: Callable[[NDArray, bool], tuple[NDArray, NDArray | None]],
    x0: NDArray,
    options: LMOptions = LMOptions(),
    solve: Callable[[sp.spmatrix, NDArray], NDArray] | None = None,
) -> LMResult:
    """Minimise ``|r(x)|^2``; ``fun(x, True)`` returns (r, J), ``fun(x, False)`` returns (r, None).

    J may be a dense array or a scipy sparse matrix (then the normal equations are solved
    sparse, by ``solve(A, b)`` when given, e.g. :func:`banded_solver`, else by SuperLU).
    """
    x = np.array(x0, dtype=float)
    r, jac = fun(x, True)
    cost = float(r @ r)
    history = [cost]
    lam = options.initial_damping
    iterations = 0
    for _ in range(options.max_iterations):
        assert jac is not None
        sparse = sp.issparse(jac)
        h = (jac.T @ jac).tocsc() if sparse else jac.T @ jac
        g = jac.T @ r
        diag = h.diagonal().copy()
        diag[diag < 1e-12] = 1e-12
        accepted = False
        for _ in range(8):
            try:
                if sparse:
                    damped = h + lam * sp.diags(diag)
                    step = -(solve(damped, g) if solve is not None else spsolve(damped, g))
                else:
                    step = -np.linalg.solve(h + lam * np.diag(diag), g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            x_new = x + step
            r_new, _ = fun(x_new, False)
            cost_new = float(r_new @ r_new)
            if np.isfinite(cost_new) and cost_new < cost:
                accepted = True
                break
            lam *= 10.0
        if not accepted:
            break
        decrease = (cost - cost_new) / max(cost, 1e-300)
        x = x_new
        iterations += 1
        lam = max(lam / 10.0, 1e-12)
        r, jac = fun(x, True)
        cost = float(r @ r)
        history.append(cost)
        if decrease < options.tolerance:
            break
    return LMResult(x, cost, iterations, history)


def banded_solver(order: NDArray) -> Callable[[sp.spmatrix, NDArray], NDArray]:
    """A solver of symmetric positive-definite systems that are banded once their unknowns are
    put in ``order`` (e.g. frame by frame, when every term couples a frame with a few
    neighbours only): Cholesky of the band (LAPACK), far cheaper than a general sparse LU."""
    order = np.asarray(order)
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))

    def solve(a: sp.spmatrix, b: NDArray) -> NDArray:
        csr = sp.csr_matrix(a)
        csr.sum_duplicates()  # a no-op for the canonical matrices LM builds
        rows = np.repeat(np.arange(csr.shape[0]), np.diff(csr.indptr))
        i, j = inverse[rows], inverse[csr.indices]
        low = i >= j
        i, j, v = i[low], j[low], csr.data[low]
        band = int((i - j).max()) if len(i) else 0
        ab = np.zeros((band + 1, a.shape[0]))
        ab[i - j, j] = v
        x = solveh_banded(ab, b[order], lower=True)
        return x[inverse]

    return solve
