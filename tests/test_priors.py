"""Eq. 10's priors: the rows the window and the sequence share, and what the window asks of a state."""

from __future__ import annotations

import numpy as np
import pytest

from eigenmotion.cameras import Camera
from eigenmotion.tracking import (
    JointProjectionTerm,
    LinearPrior,
    PriorWeights,
    Tracker,
    TrackerOptions,
    WindowLayout,
    WindowPrior,
    window_prior,
)
from tests.test_tracking import toy_model

FPS = 30.0


def test_difference_rows_lean_on_the_history():
    lin = LinearPrior(3)
    lin.difference(3, 1, 0, 2.0, 2, history=np.array([[1.0], [2.0]]))
    a, b = lin.dense()
    # x0 - 2*2 + 1, x1 - 2 x0 + 2, x2 - 2 x1 + x0; all times 2
    np.testing.assert_allclose(a, 2.0 * np.array([[1, 0, 0], [-2, 1, 0], [1, -2, 1]]))
    np.testing.assert_allclose(b, 2.0 * np.array([3.0, -2.0, 0.0]))
    lin = LinearPrior(3)
    lin.difference(3, 1, 0, 1.0, 2)  # no history: rows only where both neighbours are unknowns
    a, _ = lin.dense()
    np.testing.assert_allclose(a, [[1, -2, 1]])
    sp_a, _ = lin.sparse()
    np.testing.assert_allclose(sp_a.toarray(), a)


def test_a_steady_state_costs_nothing_and_a_jolt_costs_its_weight():
    model = toy_model()
    opts = TrackerOptions(components=None)
    w = PriorWeights.of(model, opts, FPS)
    lay = WindowLayout(model.n_components, 3)
    rate = w.cadence_rate
    hist_mu = np.array([0.1, 0.1 + rate])
    hist_g = np.array([[0.0, 1.0, 0.0, 0, 0, 0], [0.0, 1.0, 0.04, 0, 0, 0]])
    alpha = np.zeros(model.n_components)
    a, b = window_prior(w, lay, hist_mu, hist_g, alpha, np.ones(3))
    mu = hist_mu[-1] + rate * np.arange(1, 4)
    g = np.array([[0.0, 1.0, 0.04 * k, 0, 0, 0] for k in (2, 3, 4)])
    s = lay.pack(alpha, mu, g)
    np.testing.assert_allclose(a @ s - b, 0.0, atol=1e-9)
    jolt = s.copy()
    jolt[lay.g_of(1)][2] += 0.01  # the root 1 cm forward in the middle frame
    r = a @ jolt - b
    # the window's second differences at frames 1 (coefficient -2) and 2 (+1) see it
    np.testing.assert_allclose(np.sort(np.abs(r[np.abs(r) > 1e-9])), w.g[2] * 0.01 * np.array([1, 2]))


def test_sequence_and_window_share_the_weights():
    model = toy_model()
    tr = Tracker(model, options=TrackerOptions(components=None))
    w = tr.weights(FPS)
    np.testing.assert_allclose(w.style_sd, tr.style_sd)
    assert tr.cadence(FPS)[0] == pytest.approx(w.cadence_rate)
    np.testing.assert_allclose(w.with_root_accel(5.0, FPS).g[:3], FPS**2 / 5.0)
    np.testing.assert_allclose(w.with_root_accel(5.0, FPS).g[3:], w.g[3:])


def test_tracking_more_frames_than_observed_is_a_clear_error():
    model = toy_model()
    cam = Camera.look_at([6, 1, 0], [0, 1, 0], 600)
    term = JointProjectionTerm(cam, np.full((5, 19, 2), 300.0), np.arange(19))
    with pytest.raises(ValueError, match="holds 5 frames, fewer than the 8"):
        Tracker(model).track([term], 8, FPS)
    with pytest.raises(ValueError, match="at least one observation term"):
        Tracker(model).track([], 8, FPS)


@pytest.mark.parametrize("h, with_alpha_hat", [(0, False), (1, True), (2, True), (2, False)])
def test_a_shared_window_structure_gives_the_window_prior(h, with_alpha_hat):
    model = toy_model()
    w = PriorWeights.of(model, TrackerOptions(components=None), FPS)
    lay = WindowLayout(model.n_components, 3)
    rng = np.random.default_rng(h)
    hist_mu, hist_g = rng.normal(size=h), rng.normal(size=(h, 6))
    alpha_hat = rng.normal(size=model.n_components) if with_alpha_hat else None
    activity = rng.random(3)
    a, b = WindowPrior.build(w, lay, h, with_alpha_hat).rows(hist_mu, hist_g, alpha_hat, activity)
    a_ref, b_ref = window_prior(w, lay, hist_mu, hist_g, alpha_hat, activity)
    np.testing.assert_array_equal(a, a_ref)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=1e-9)
