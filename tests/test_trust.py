"""Outside the model: each trust score on constructed cases, the smoothing, and that the flags
only read the tracking result."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from eigenmotion.cameras import Camera
from eigenmotion.kinematics import forward
from eigenmotion.tracking import CALIBRATION, JointProjectionTerm, Tracker, TrackerOptions, TrackResult, outside_model
from eigenmotion.tracking.trust import (
    SCORES,
    TrustThresholds,
    angle_score,
    centred_mean,
    classify,
    majority,
    phase_score,
    residual_score,
    restart_score,
    style_score,
)
from tests.test_tracking import toy_model

FPS = 30.0


def _tracker():
    return Tracker(toy_model(), options=TrackerOptions(components=None))


def _result(tracker, n=60, alpha=None, mu=None, delta=None, reinit=()):
    """A TrackResult of the toy model walking on the spot: style ``alpha`` (n, m), phase at the
    model's cadence unless given, joint-angle residual ``delta`` (n, D) on top of the model's pose."""
    model = tracker.model
    alpha = np.zeros((n, tracker.m)) if alpha is None else alpha
    mu = np.arange(n) / (model.mean_duration() * FPS) if mu is None else mu
    g = np.zeros((n, 6))
    g[:, 1] = 1.0
    angles = model.pose(mu, alpha).pose + (0.0 if delta is None else delta)
    joints = forward(tracker.skel, g[:, :3], g[:, 3:], angles)
    return TrackResult(alpha, mu, g, angles, joints, np.zeros(n), np.zeros(n, int), tracker.skel, FPS, list(reinit))


def _camera():
    return Camera.look_at([6, 1, 0.0], [0, 1, 0.0], 600)


def test_style_score_is_standard_normal_under_the_prior_and_flags_a_style_far_outside():
    tracker = _tracker()
    rng = np.random.default_rng(0)
    prior = rng.normal(size=(4000, tracker.m)) * tracker.style_sd
    z = style_score(tracker, prior)
    assert abs(z.mean()) < 0.1 and abs(z.std() - 1.0) < 0.1  # Wilson-Hilferty: about N(0, 1)
    typical = style_score(tracker, 0.8 * prior[:60])  # a training-like style (a little shrunk by the prior)
    far = style_score(tracker, np.tile(8.0 * tracker.style_sd, (60, 1)))  # 8 sd on every component
    assert np.mean(typical > CALIBRATION.style) < 0.05
    assert np.all(far > CALIBRATION.style)
    n = 60
    far_res = _result(tracker, n, alpha=np.tile(8.0 * tracker.style_sd, (n, 1)))
    flags = outside_model(
        tracker, [JointProjectionTerm(_camera(), _camera().project(far_res.joints3d), np.arange(19))], far_res
    )
    assert flags.outside_model.all() and flags.outside_model_fraction == 1.0
    assert flags.reasons()["style"] == 1.0


def test_phase_score_flags_a_stalled_and_a_too_fast_phase_not_the_cadence():
    tracker = _tracker()
    n = 60
    rate = tracker.cadence(FPS)[0]
    moving = np.ones(n)
    on_cadence = phase_score(tracker, rate * np.arange(n), moving, FPS, 0.5)
    stalled = phase_score(tracker, np.full(n, 0.3), moving, FPS, 0.5)
    fast = phase_score(tracker, 2.2 * rate * np.arange(n), moving, FPS, 0.5)
    assert np.allclose(on_cadence, 0.0, atol=1e-9)
    assert np.allclose(stalled, 1.0) and np.allclose(fast, 1.2)
    assert np.all(stalled > CALIBRATION.phase * 0 + 0.9)
    # a subject standing still (no leg activity) holds the phase: that is not outside the model
    standing = phase_score(tracker, np.full(n, 0.3), np.zeros(n), FPS, 0.5)
    assert np.allclose(standing, 0.0)
    # acyclic models have no cadence: no phase score
    acyclic = Tracker(toy_model(cyclic=False), options=TrackerOptions(components=None))
    assert np.all(phase_score(acyclic, np.full(n, 0.3), moving, FPS, 0.5) == 0)


def test_a_stalled_phase_is_flagged_over_half_a_second():
    tracker = _tracker()
    n = 90
    rate = tracker.cadence(FPS)[0]
    mu = rate * np.arange(n)
    mu[30:] = mu[30]  # stalls from frame 30 on while the legs keep moving
    res = _result(tracker, n, mu=mu)
    scores = {k: np.zeros(n) for k in SCORES}
    scores["phase"] = phase_score(tracker, res.mu, np.ones(n), FPS, 0.5)
    th = TrustThresholds(style=9.0, phase=0.5, residual=3.0, angles=3.0, restarts=8.0)
    flags = classify(scores, FPS, th).outside_model
    assert not flags[:20].any() and flags[40:].all()


def test_residual_score_flags_frames_that_fit_far_worse_than_the_rest():
    tracker = _tracker()
    n = 60
    res = _result(tracker, n)
    cam = _camera()
    rng = np.random.default_rng(1)
    kp = cam.project(res.joints3d) + rng.normal(size=(n, 19, 2)) * 1.0  # 1 px noise
    kp[20:40] += rng.normal(size=(20, 19, 2)) * 15.0  # a burst the fit does not follow
    kp[5, 3] = np.nan  # a missing joint is left out
    score = residual_score([JointProjectionTerm(cam, kp, np.arange(19))], res, 0.1)
    assert np.all(score[20:40] > 2 * CALIBRATION.residual)
    assert np.all(score[:18] < CALIBRATION.residual) and np.all(score[42:] < CALIBRATION.residual)
    clean = residual_score(
        [JointProjectionTerm(cam, cam.project(res.joints3d) + rng.normal(size=(n, 19, 2)), np.arange(19))], res, 0.1
    )
    assert np.mean(clean > CALIBRATION.residual) == 0  # the noise level follows the data


def test_angle_score_is_the_refinement_residual_in_prior_sds():
    tracker = _tracker()
    n = 40
    delta = np.zeros((n, tracker.skel.n_dofs))
    delta[10:30] = 0.2  # 0.2 rad on every angle: four times the prior sd of 0.05
    res = _result(tracker, n, delta=delta)
    score = angle_score(tracker, res, 0.05)
    assert np.allclose(score[10:30], 4.0) and np.allclose(score[:10], 0.0, atol=1e-9)
    assert np.all(score[10:30] > CALIBRATION.angles)


def test_restart_score_counts_restarts_per_second():
    tracker = _tracker()
    n = 90
    every = _result(tracker, n, reinit=range(30, 60))  # the window restarted at every frame for a second
    score = restart_score(every, 0.5)
    assert np.allclose(score[38:52], FPS) and np.all(score[:20] == 0)
    one = restart_score(_result(tracker, n, reinit=[45]), 0.5)
    assert one.max() < CALIBRATION.restarts  # one restart is not evidence
    assert np.all(score[38:52] > CALIBRATION.restarts)


def test_majority_vote_ignores_spikes_and_keeps_half_a_second():
    n = 60
    ev = np.zeros(n, bool)
    ev[[5, 6, 30]] = True  # isolated spikes
    assert not majority(ev, FPS, 0.5).any()
    ev[40:55] = True  # half a second of evidence
    flags = majority(ev, FPS, 0.5)
    assert flags[43:52].all() and not flags[:35].any()
    assert np.allclose(centred_mean(np.array([1.0, np.nan, 3.0]), 1), [1.0, 2.0, 3.0])


def test_flags_only_read_the_result_and_are_repeatable():
    tracker = _tracker()
    n = 40
    res = _result(tracker, n, reinit=[10])
    cam = _camera()
    term = JointProjectionTerm(cam, cam.project(res.joints3d), np.arange(19))
    before = copy.deepcopy(res)
    a = outside_model(tracker, [term], res)
    b = outside_model(tracker, [term], res)
    for name in ("alpha", "mu", "g", "angles", "joints3d", "cost"):
        assert np.array_equal(getattr(res, name), getattr(before, name))
    assert res.reinitialised == before.reinitialised
    assert np.array_equal(a.outside_model, b.outside_model) and not a.outside_model.any()
    assert set(a.scores) == set(SCORES) and all(len(v) == n for v in a.scores.values())


@pytest.mark.parametrize("name", SCORES)
def test_each_threshold_is_set(name):
    assert CALIBRATION.of(name) > 0
