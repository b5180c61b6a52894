"""A small Levenberg-Marquardt solver (dense, sparse or structured Jacobians) with a per-iteration log."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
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
    fun: Callable[[NDArray, bool], tuple[NDArray, Any]],
    x0: NDArray,
    options: LMOptions = LMOptions(),
) -> LMResult:
    """Minimise ``|r(x)|^2``; ``fun(x, True)`` returns (r, J), ``fun(x, False)`` returns (r, None).

    J may be a dense array, a scipy sparse matrix (then the normal equations are solved
    sparse, by SuperLU), or an object with ``normal_equations(r) -> (H, J^T r)`` whose H has ``diagonal()`` and
    ``solve(damping, b)`` (e.g. :class:`banded.FrameBlockJacobian`).
    """
    x = np.array(x0, dtype=float)
    r, jac = fun(x, True)
    cost = float(r @ r)
    history = [cost]
    lam = options.initial_damping
    iterations = 0
    for _ in range(options.max_iterations):
        assert jac is not None
        structured = hasattr(jac, "normal_equations")
        sparse = sp.issparse(jac)
        if structured:  # the Jacobian assembles its own normal equations (e.g. as a band)
            h, g = jac.normal_equations(r)
        else:
            h = (jac.T @ jac).tocsc() if sparse else jac.T @ jac
            g = jac.T @ r
        diag = h.diagonal().copy()
        diag[diag < 1e-12] = 1e-12
        accepted = False
        for _ in range(8):
            try:
                if structured:
                    step = -h.solve(lam * diag, g)
                elif sparse:
                    step = -spsolve(h + lam * sp.diags(diag), g)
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
