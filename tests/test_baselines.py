"""Baselines and the fused / global tracking paths against their references."""

from __future__ import annotations

import numpy as np

from eigenmotion.baselines import ParticleOptions, track_no_prior, track_particles
from eigenmotion.cameras import Camera
from eigenmotion.kinematics import forward
from eigenmotion.tracking import JointProjectionTerm, Tracker, TrackerOptions
from eigenmotion.tracking.refine import fit_global
from tests.test_tracking import toy_model


def _scene(n=30, fps=30.0):
    model = toy_model()
    alpha = np.array([0.4, -0.2, 0.1])
    mu = 0.1 + np.arange(n) / fps
    g = np.zeros((n, 6))
    g[:, 1] = 1.0
    g[:, 2] = 1.1 * np.arange(n) / fps
    truth = forward(model.skeleton, g[:, :3], g[:, 3:], model.pose(mu, alpha).pose)
    cam = Camera.look_at([6, 1, 0.5], [0, 1, 0.5], 600)
    return model, truth, cam, JointProjectionTerm(cam, cam.project(truth), np.arange(19)), mu, g


def test_fused_window_equals_composable_window():
    model, _, _, term, _, _ = _scene()
    tr = Tracker(model, options=TrackerOptions(components=None))
    frames = np.arange(4, 7)
    history = (np.array([0.2, 0.23]), np.zeros((2, 6)), np.zeros(3))
    s = np.concatenate([[0.3, 0.1, -0.2], [0.25, 0.28, 0.31], np.tile([0, 1, 0.2, 0.1, 0.02, 0.0], 3)])
    general = tr.window_energy([term], frames, 30.0, *history, compiled=False)
    compiled = tr.window_energy([term], frames, 30.0, *history)
    assert compiled.compiled and not general.compiled
    r1, j1 = general(s, True)
    r2, j2 = compiled(s, True)
    np.testing.assert_allclose(r1, r2, atol=1e-10)
    np.testing.assert_allclose(j1, j2, atol=1e-9)


def test_global_fit_does_not_increase_reprojection_error():
    model, truth, cam, term, _, _ = _scene()
    tr = Tracker(model)
    res = tr.track([term], len(truth), 30.0)
    glob = fit_global(tr, [term], res)
    assert np.ptp(glob.alpha, axis=0).max() == 0.0  # one style for the sequence
    e0 = np.linalg.norm(cam.project(res.joints3d) - term.keypoints, axis=-1).mean()
    e1 = np.linalg.norm(cam.project(glob.joints3d) - term.keypoints, axis=-1).mean()
    assert e1 <= e0  # measured: 0.0203 px tracked, 0.0027 px after the global fit


def test_no_prior_baseline_fits_noise_free_2d():
    model, truth, cam, term, mu, g = _scene()
    x0 = np.concatenate([g[0], model.pose(mu[:1], np.zeros(3)).pose[0]])
    res = track_no_prior(model.skeleton, [term], x0, len(truth), 30.0)
    reproj = np.linalg.norm(cam.project(res.joints3d) - term.keypoints, axis=-1)
    assert reproj.mean() < 2.0


def test_particle_filters_run_seeded_and_follow_the_subject():
    model, truth, _, term, mu, g = _scene(n=15)
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(5)
        res = track_particles(
            model,
            model.skeleton,
            [term],
            len(truth),
            30.0,
            mu[0],
            g[0],
            1 / 30.0,
            rng,
            ParticleOptions(particles=200, layers=3),
        )
        runs.append(res.joints3d)
    np.testing.assert_array_equal(runs[0], runs[1])
    err = np.linalg.norm(runs[0] - truth, axis=-1).mean()
    assert err < 0.15  # metres: it follows the walker, less precisely than LM


def test_tracking_from_3d_joint_points():
    """The composable path with a non-projection term (e.g. triangulated joints)."""
    from eigenmotion.tracking import Joint3DTerm

    model, truth, _, _, _, _ = _scene(n=20)
    noisy = truth + np.random.default_rng(2).normal(size=truth.shape) * 0.005
    noisy[3, 5] = np.nan  # a missing joint
    term = Joint3DTerm(noisy, np.arange(19))
    res = Tracker(model, options=TrackerOptions(components=None)).track([term], len(truth), 30.0)
    assert np.linalg.norm(res.joints3d - truth, axis=-1).mean() < 0.02
