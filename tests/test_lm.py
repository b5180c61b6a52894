"""The Levenberg-Marquardt solver on small known problems: answers, stop reasons, counts, Jacobian kinds."""

from __future__ import annotations

import dataclasses
from itertools import pairwise

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import least_squares

from eigenmotion.tracking.lm import MESSAGES, LMOptions, LMResult, levenberg_marquardt

T = np.linspace(0.0, 4.0, 30)
Y = 2.5 * np.exp(-1.3 * T) + 0.5 + 0.02 * np.random.default_rng(3).normal(size=T.size)
EXP_START = np.array([1.0, 0.5, 0.0])
ROSEN_START = np.array([-1.2, 1.0])


def expfit(x, jac):
    """y ~ a exp(-b t) + c on noisy samples: a minimum with non-zero residuals."""
    e = np.exp(-x[1] * T)
    r = x[0] * e + x[2] - Y
    return r, (np.column_stack([e, -x[0] * T * e, np.ones_like(T)]) if jac else None)


def rosenbrock(x, jac):
    """Rosenbrock's function as residuals: minimum 0 at (1, 1)."""
    r = np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])
    return r, (np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]]) if jac else None)


class _Normal:
    """H = J^T J with the two methods the solver asks of a structured Jacobian's normal matrix."""

    def __init__(self, h, fail=0, log=None):
        self.h, self.fail, self.log = h, fail, log

    def diagonal(self):
        return np.diag(self.h).copy()

    def solve(self, damping, b):
        if self.log is not None:
            self.log.append((self, damping / np.maximum(self.diagonal(), 1e-12)))
        if self.fail:
            self.fail -= 1
            raise np.linalg.LinAlgError("not positive definite")
        return cho_solve(cho_factor(self.h + np.diag(damping)), b)


class _Structured:
    """A Jacobian that assembles its own normal equations (what the banded refinement hands in)."""

    def __init__(self, j, fail=0, log=None):
        self.j, self.fail, self.log = j, fail, log

    def normal_equations(self, r):
        return _Normal(self.j.T @ self.j, self.fail, self.log), self.j.T @ r


def as_kind(fun, kind, fail=0, log=None):
    def wrapped(x, jac):
        r, j = fun(x, jac)
        if j is None or kind == "dense":
            return r, j
        return r, (sp.csr_matrix(j) if kind == "sparse" else _Structured(j, fail, log))

    return wrapped


class Counting:
    """Counts the solver's calls with and without the Jacobian."""

    def __init__(self, fun):
        self.fun, self.with_jac, self.without = fun, 0, 0

    def __call__(self, x, jac):
        if jac:
            self.with_jac += 1
        else:
            self.without += 1
        return self.fun(x, jac)


def scipy_answer(fun, x0):
    sol = least_squares(
        lambda x: fun(x, False)[0], x0, jac=lambda x: fun(x, True)[1], method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15
    )
    assert sol.success
    return sol.x, 2.0 * sol.cost  # scipy's cost is half the sum of squares


@pytest.mark.parametrize("kind", ["dense", "sparse", "structured"])
def test_exponential_fit_matches_scipy(kind):
    res = levenberg_marquardt(as_kind(expfit, kind), EXP_START, LMOptions(max_iterations=100))
    x, cost = scipy_answer(expfit, EXP_START)
    assert res.status == 1 and res.success and res.message == MESSAGES[1]
    np.testing.assert_allclose(res.x, x, rtol=0, atol=1e-7)
    assert res.cost == pytest.approx(cost, rel=1e-10)
    assert res.cost == pytest.approx(float(expfit(res.x, False)[0] @ expfit(res.x, False)[0]), rel=1e-14)


@pytest.mark.parametrize("kind", ["dense", "sparse", "structured"])
def test_rosenbrock_reaches_its_minimum(kind):
    res = levenberg_marquardt(as_kind(rosenbrock, kind), ROSEN_START, LMOptions(max_iterations=100))
    x, _ = scipy_answer(rosenbrock, ROSEN_START)
    np.testing.assert_allclose(res.x, x, atol=1e-10)
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-10)
    assert res.cost < 1e-20
    # at a zero cost no step can lower it: that is how this one stops, and it is a success
    assert res.status == 2 and res.success and res.iterations < 100


@pytest.mark.parametrize("fun, x0", [(expfit, EXP_START), (rosenbrock, ROSEN_START)])
def test_dense_sparse_and_structured_jacobians_agree(fun, x0):
    opt = LMOptions(max_iterations=100)
    dense, sparse, structured = (
        levenberg_marquardt(as_kind(fun, k), x0, opt) for k in ("dense", "sparse", "structured")
    )
    for other in (sparse, structured):
        assert other.iterations == dense.iterations and other.status == dense.status
        np.testing.assert_allclose(other.x, dense.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(other.history, dense.history, rtol=1e-9, atol=1e-20)


@pytest.mark.parametrize("kind", ["dense", "sparse", "structured"])
@pytest.mark.parametrize("seed", range(4))
def test_cost_history_decreases(kind, seed):
    rng = np.random.default_rng(seed)
    for fun, x0 in ((expfit, EXP_START + rng.normal(size=3)), (rosenbrock, ROSEN_START + rng.normal(size=2))):
        res = levenberg_marquardt(as_kind(fun, kind), x0, LMOptions(max_iterations=50))
        h = np.array(res.history)
        assert len(h) == res.iterations + 1 and res.iterations > 0
        assert h[0] == pytest.approx(float(fun(x0, False)[0] @ fun(x0, False)[0]), rel=1e-14)
        assert h[-1] == res.cost
        assert np.all(np.diff(h) < 0)  # only steps that lower the cost are taken


def test_iteration_limit():
    res = levenberg_marquardt(rosenbrock, ROSEN_START, LMOptions(max_iterations=3))
    assert res.status == 0 and not res.success and res.message == MESSAGES[0]
    assert res.iterations == 3 and len(res.history) == 4
    none = levenberg_marquardt(rosenbrock, ROSEN_START, LMOptions(max_iterations=0))
    assert none.status == 0 and none.iterations == 0 and np.array_equal(none.x, ROSEN_START)


def test_tolerance_stop_reported_even_on_the_last_allowed_iteration():
    full = levenberg_marquardt(expfit, EXP_START, LMOptions(max_iterations=100))
    h = np.array(full.history)
    decrease = -np.diff(h) / h[:-1]
    assert full.status == 1 and decrease[-1] < 1e-9 and np.all(decrease[:-1] >= 1e-9)
    k = full.iterations
    last = levenberg_marquardt(expfit, EXP_START, LMOptions(max_iterations=k))
    assert last.status == 1 and last.history == full.history and np.array_equal(last.x, full.x)
    short = levenberg_marquardt(expfit, EXP_START, LMOptions(max_iterations=k - 1))
    assert short.status == 0 and short.history == full.history[:-1]
    # a looser tolerance stops earlier, on the first decrease below it
    loose = levenberg_marquardt(expfit, EXP_START, LMOptions(max_iterations=100, tolerance=1e-3))
    first = int(np.argmax(decrease < 1e-3)) + 1
    assert loose.status == 1 and loose.iterations == first and loose.history == full.history[: first + 1]


def test_no_step_lowers_the_cost_with_a_wrong_jacobian():
    def uphill(x, jac):  # J of the opposite sign: every damped step goes uphill
        r, j = expfit(x, jac)
        return r, (None if j is None else -j)

    fun = Counting(uphill)
    res = levenberg_marquardt(fun, EXP_START)
    assert res.status == 2 and res.success and res.message == MESSAGES[2]
    assert res.iterations == 0 and np.array_equal(res.x, EXP_START) and res.history == [res.cost]
    assert (res.nfev, res.njev) == (9, 1) == (fun.with_jac + fun.without, fun.with_jac)  # the start and 8 tries


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_non_finite_start():
    def nan_at_start(x, jac):
        r, j = expfit(x, jac)
        return np.r_[np.nan, r], (None if j is None else np.vstack([np.ones(3), j]))

    fun = Counting(nan_at_start)
    res = levenberg_marquardt(fun, EXP_START)
    assert res.status == -1 and not res.success and res.message == MESSAGES[-1]
    assert np.isnan(res.cost) and res.iterations == 0 and np.array_equal(res.x, EXP_START)
    assert (res.nfev, res.njev) == (1, 1) == (fun.with_jac + fun.without, fun.with_jac)

    def inf_everywhere(x, jac):
        return np.array([np.inf, x[0]]), (np.eye(2) if jac else None)

    res = levenberg_marquardt(inf_everywhere, np.ones(2))
    assert res.status == -1 and not res.success and res.cost == np.inf and res.iterations == 0


@pytest.mark.parametrize("kind", ["dense", "sparse", "structured"])
@pytest.mark.parametrize("fun, x0", [(expfit, EXP_START), (rosenbrock, ROSEN_START)])
def test_evaluations_are_counted(kind, fun, x0):
    counted = Counting(as_kind(fun, kind))
    res = levenberg_marquardt(counted, x0, LMOptions(max_iterations=100))
    assert res.nfev == counted.with_jac + counted.without and res.njev == counted.with_jac
    assert res.njev == res.iterations + 1  # the start, then once per accepted step
    assert counted.without >= res.iterations  # every accepted step was tried first


def test_failed_factorisations_raise_the_damping_without_an_evaluation():
    plain = levenberg_marquardt(as_kind(expfit, "structured"), EXP_START, LMOptions(max_iterations=1))
    log = []
    counted = Counting(as_kind(expfit, "structured", fail=2, log=log))  # each normal matrix fails twice first
    res = levenberg_marquardt(counted, EXP_START, LMOptions(max_iterations=1))
    assert res.iterations == 1 and res.cost < res.history[0]
    np.testing.assert_allclose([v[0] for _, v in log], [1e-3, 1e-2, 1e-1], rtol=1e-9)
    assert res.nfev == counted.with_jac + counted.without and res.njev == counted.with_jac == 2
    assert res.nfev <= plain.nfev  # the failed solves were not evaluated
    assert res.cost != plain.cost  # a hundredfold damping: another first step


def test_damping_schedule():
    """Damping lambda * diag(J^T J) (diagonal floored at 1e-12), lambda from ``initial_damping``,
    ten times more after each rejected step, ten times less after an accepted one: the schedule
    the tracker's results were tuned with."""
    log = []
    res = levenberg_marquardt(as_kind(rosenbrock, "structured", log=log), ROSEN_START, LMOptions(max_iterations=100))
    lam = [v[0] for _, v in log]
    for _, v in log:
        np.testing.assert_allclose(v, v[0], rtol=1e-12)  # the same lambda on every unknown
    assert lam[0] == pytest.approx(1e-3)
    expected, accepted = [1e-3], 0
    for (h_prev, _), (h, _) in pairwise(log):
        if h is h_prev:  # the same normal equations: the last step was rejected
            expected.append(10.0 * expected[-1])
        else:
            accepted += 1
            expected.append(max(expected[-1] / 10.0, 1e-12))
    np.testing.assert_allclose(lam, expected, rtol=1e-9)
    # new equations after each accepted step; stopped by status 2, the last ones were solved too
    assert res.status == 2 and accepted == res.iterations
    assert len(log) > res.iterations + 1  # some steps were rejected along the way


def test_result_is_frozen_and_built_positionally():
    res = LMResult(np.zeros(2), 1.0, 0, [1.0])
    assert (res.status, res.nfev, res.njev, res.message, res.success) == (0, 0, 0, MESSAGES[0], False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.cost = 2.0  # type: ignore[misc]
