"""A small Levenberg-Marquardt solver (dense, sparse or structured Jacobians) with a per-iteration log."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import spsolve

#: Why :func:`levenberg_marquardt` stopped, by :attr:`LMResult.status`.
MESSAGES = {
    -1: "the starting cost is not finite",
    0: "iteration limit reached",
    1: "converged: the relative cost decrease fell below the tolerance",
    2: "no step lowered the cost (damping exhausted)",
}


@dataclass(frozen=True)
class LMOptions:
    """Levenberg-Marquardt settings.

    Attributes
    ----------
    max_iterations : accepted steps at most
    initial_damping : lambda of the first step (relative to J^T J's diagonal)
    tolerance : stop when the relative cost decrease of a step falls below this
    """

    max_iterations: int = 10
    initial_damping: float = 1e-3
    tolerance: float = 1e-9


@dataclass(frozen=True)
class LMResult:
    """What :func:`levenberg_marquardt` found and why it stopped (after scipy's ``OptimizeResult``).

    Attributes
    ----------
    x : the last accepted iterate (``x0`` when no step was accepted)
    cost : the sum of squared residuals at ``x`` (twice scipy's ``least_squares`` cost)
    iterations : the number of accepted steps
    history : the cost at ``x0``, then after each accepted step (``iterations + 1`` values)
    status : why it stopped: -1 starting cost not finite, 0 iteration limit, 1 converged, 2 no step lowered the cost
    nfev : residual evaluations: every call of ``fun``, with or without the Jacobian
    njev : Jacobian evaluations: the calls ``fun(x, True)``
    message : ``status`` in words (:data:`MESSAGES`)
    success : ``status > 0`` (as in scipy): stopped by the tolerance, or at a point no step could improve
    """

    x: NDArray
    cost: float
    iterations: int
    history: list[float] = field(default_factory=list)
    status: int = 0
    nfev: int = 0
    njev: int = 0

    @property
    def message(self) -> str:
        return MESSAGES[self.status]

    @property
    def success(self) -> bool:
        return self.status > 0


def levenberg_marquardt(
    fun: Callable[[NDArray, bool], tuple[NDArray, Any]],
    x0: NDArray,
    options: LMOptions = LMOptions(),
) -> LMResult:
    """Minimise ``|r(x)|^2``; ``fun(x, True)`` returns (r, J), ``fun(x, False)`` returns (r, None).

    J may be a dense array, a scipy sparse matrix (then the normal equations are solved
    sparse, by SuperLU), or an object with ``normal_equations(r) -> (H, J^T r)`` whose H has ``diagonal()`` and
    ``solve(damping, b)`` (e.g. :class:`banded.FrameBlockJacobian`).

    A step is accepted when it lowers the cost; the damping is raised tenfold (at most 8 times)
    until one does, and lowered tenfold after it. The solver stops after ``max_iterations``
    accepted steps (status 0), when a step lowered the cost by less than ``tolerance`` of it
    (status 1), or when no step lowered it (status 2; -1 when the starting cost is not finite).
    Status 2 is a minimum to the solver's precision, or a Jacobian that does not match ``r``.
    """
    x = np.array(x0, dtype=float)
    r, jac = fun(x, True)
    nfev = njev = 1
    cost = float(r @ r)
    history = [cost]
    if np.isnan(cost):  # no cost compares lower than NaN: no step could be accepted
        return LMResult(x, cost, 0, history, status=-1, nfev=nfev, njev=njev)
    lam = options.initial_damping
    iterations = 0
    status = 0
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
            nfev += 1
            cost_new = float(r_new @ r_new)
            if np.isfinite(cost_new) and cost_new < cost:
                accepted = True
                break
            lam *= 10.0
        if not accepted:
            status = 2 if iterations or np.isfinite(cost) else -1
            break
        decrease = (cost - cost_new) / max(cost, 1e-300)
        x = x_new
        iterations += 1
        lam = max(lam / 10.0, 1e-12)
        r, jac = fun(x, True)
        nfev += 1
        njev += 1
        cost = float(r @ r)
        history.append(cost)
        if decrease < options.tolerance:
            status = 1
            break
    return LMResult(x, cost, iterations, history, status=status, nfev=nfev, njev=njev)
