"""The whole-sequence refinement: its sparse Jacobian, its noise weighting, and what it recovers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from eigenmotion.cameras import Camera
from eigenmotion.kinematics import forward, pose_body
from eigenmotion.tracking import JointProjectionTerm, RefineOptions, Tracker, TrackerOptions, TrackResult, refine
from eigenmotion.tracking.refine import contact_gate, noise_scales, sequence_energy
from tests.conftest import residual_jacobian_fd
from tests.test_tracking import toy_model


def _with_contact(model):
    """The toy model with a foot contact: the left foot planted in the first half of the
    cycle, the right one in the second (toy values, smooth edges)."""
    mu = np.arange(model.n_samples) / model.n_samples
    left = np.clip(1.5 - 6 * np.abs(mu - 0.25), 0, 1)
    right = np.clip(1.5 - 6 * np.abs(mu - 0.75), 0, 1)
    contact = np.stack([left, left, right, right], axis=1)
    return replace(model, contact=np.broadcast_to(contact, (3, *contact.shape)).copy())


def _walk(n=24, fps=30.0, off_model=0.0, seed=0, contact=False):
    """A model motion walking across a side camera, optionally pushed off the model's subspace."""
    model = _with_contact(toy_model()) if contact else toy_model()
    skel = model.skeleton
    mu = 0.15 + np.arange(n) / fps
    g = np.zeros((n, 6))
    g[:, 1] = 1.0
    g[:, 2] = 1.1 * np.arange(n) / fps
    angles = model.pose(mu, np.array([0.4, -0.2, 0.1])).pose
    if off_model:
        # a smooth per-joint deviation the three eigen-motions cannot express
        rng = np.random.default_rng(seed)
        amp = rng.normal(size=skel.n_dofs) * off_model
        angles = angles + amp * np.sin(2 * np.pi * np.arange(n) / n)[:, None]
    truth = forward(skel, g[:, :3], g[:, 3:], angles)
    cam = Camera.look_at([6, 1, 0.6], [0, 1, 0.6], 600)
    return model, truth, cam, mu, g


@pytest.mark.parametrize(
    "options, contact",
    [
        (RefineOptions(), True),
        (RefineOptions(sigma_contact_speed=None), False),
        (RefineOptions(global_style=True, residual_sd=None), True),
    ],
)
def test_sequence_energy_jacobian_matches_finite_differences(options, contact):
    model, truth, cam, mu, g = _walk(n=8, contact=contact)
    kp = cam.project(truth) + np.random.default_rng(2).normal(size=(8, 19, 2))
    kp[3, 5] = np.nan
    term = JointProjectionTerm(cam, kp, np.arange(19))
    tracker = Tracker(model, options=TrackerOptions(components=None))
    start = tracker.track([term], 8, 30.0, mu0=mu, g0=g)
    assert_energy_jacobian(sequence_energy(tracker, [term], start, options))


def assert_energy_jacobian(energy) -> np.ndarray:
    """The energy's analytic Jacobian (as a dense array) equals central finite differences near
    its start; returns the numerical one."""
    s = energy.s0 + np.random.default_rng(3).normal(size=len(energy.s0)) * 0.01
    _, jac = energy.fun(s, True)
    assert jac is not None
    jac = jac.toarray()
    num = residual_jacobian_fd(energy.fun, s)
    np.testing.assert_allclose(jac, num, atol=1e-4 * np.abs(jac).max())
    return num


def test_noise_scales_estimate_the_observation_noise():
    model, truth, cam, mu, g = _walk()
    pos = pose_body(model.skeleton, g[:, :3], g[:, 3:], model.pose(mu, np.array([0.4, -0.2, 0.1])).pose)
    np.testing.assert_allclose(pos.positions, truth)
    rng = np.random.default_rng(4)
    noisy = JointProjectionTerm(cam, cam.project(truth) + rng.normal(size=(len(truth), 19, 2)) * 2.0, np.arange(19))
    exact = JointProjectionTerm(cam, cam.project(truth), np.arange(19))
    frames = np.arange(len(truth))
    s_noisy, s_exact = noise_scales([noisy, exact], frames, pos, floor=0.3)
    assert s_noisy == pytest.approx(0.5, rel=0.1)  # 1 / (2 px)
    assert s_exact == pytest.approx(1 / 0.3)  # noise-free: the floor


def test_refinement_recovers_poses_off_the_model():
    """2D of a motion outside the model's subspace: the residual angles fit what the model
    cannot, and the 3D error drops below the sliding window's."""
    model, truth, cam, _, _ = _walk(n=40, off_model=0.08, seed=1)
    term = JointProjectionTerm(cam, cam.project(truth), np.arange(19))
    tracker = Tracker(model, options=TrackerOptions(components=None))
    online = tracker.track([term], len(truth), 30.0)
    refined = refine(tracker, [term], online)
    e_online = np.linalg.norm(online.joints3d - truth, axis=-1).mean()
    e_refined = np.linalg.norm(refined.joints3d - truth, axis=-1).mean()
    assert e_refined < 0.8 * e_online
    reproj = np.linalg.norm(cam.project(refined.joints3d) - term.keypoints, axis=-1).mean()
    assert reproj < np.linalg.norm(cam.project(online.joints3d) - term.keypoints, axis=-1).mean()
    # the model part alone is what the window found, give or take: the residual is small
    model_pose = model.pose(refined.mu, refined.alpha).pose
    assert np.abs(refined.angles - model_pose).max() < 0.5


def test_refinement_on_the_model_keeps_poses_on_the_model():
    model, truth, cam, _, _ = _walk()
    term = JointProjectionTerm(cam, cam.project(truth), np.arange(19))
    tracker = Tracker(model, options=TrackerOptions(components=None))
    refined = refine(tracker, [term], tracker.track([term], len(truth), 30.0), RefineOptions(residual_sd=None))
    np.testing.assert_allclose(refined.angles, model.pose(refined.mu, refined.alpha).pose, atol=1e-12)
    assert np.linalg.norm(refined.joints3d - truth, axis=-1).mean() < 0.02


def test_long_sequences_are_refined_in_chunks_without_seams():
    model, truth, cam, _, _ = _walk(n=60, off_model=0.08, seed=1)
    term = JointProjectionTerm(cam, cam.project(truth), np.arange(19))
    tracker = Tracker(model, options=TrackerOptions(components=None))
    online = tracker.track([term], len(truth), 30.0)
    whole = refine(tracker, [term], online)
    chunked = refine(tracker, [term], online, RefineOptions(chunk_frames=20, chunk_overlap=6))
    e_whole = np.linalg.norm(whole.joints3d - truth, axis=-1).mean()
    e_chunked = np.linalg.norm(chunked.joints3d - truth, axis=-1).mean()
    e_online = np.linalg.norm(online.joints3d - truth, axis=-1).mean()
    assert e_chunked < 0.8 * e_online and e_chunked < 1.3 * e_whole
    # no seams: the largest frame-to-frame joint step stays that of the whole-sequence solve
    step = lambda r: np.linalg.norm(np.diff(r.joints3d, axis=0), axis=-1).max()  # noqa: E731
    assert step(chunked) < 1.5 * step(whole)


def test_frame_block_normal_equations_equal_the_dense_ones():
    """J kept in blocks (constant rows, per-frame rows, rows on pairs of frames, the unknowns
    stored out of frame order): its banded J^T J, J^T r and damped solve equal the dense ones."""
    import scipy.sparse as sp

    from eigenmotion.tracking.banded import FrameBlockJacobian, FrameLayout

    rng = np.random.default_rng(5)
    n, p = 7, 4
    cols = rng.permutation(n * p).reshape(n, p)
    const = np.zeros((3 * (n - 2), n * p))  # second differences of one unknown per frame
    for t in range(2, n):
        const[3 * (t - 2) + np.arange(3), cols[t - np.arange(3), 1]] = [1.0, -2.0, 1.0]
    const[0] += rng.normal(size=n * p)  # and a dense row
    blocks = [
        ("frame", rng.normal(size=(n, 5, p))),
        ("pair", rng.normal(size=(n - 1, 3, p)), rng.normal(size=(n - 1, 3, p))),
    ]
    jac = FrameBlockJacobian(FrameLayout(cols, sp.csr_matrix(const)), blocks)
    dense = jac.toarray()
    assert dense.shape == jac.shape
    r = rng.normal(size=dense.shape[0])
    h, g = jac.normal_equations(r)
    np.testing.assert_allclose(g, dense.T @ r, rtol=1e-10, atol=1e-12)
    full = dense.T @ dense
    np.testing.assert_allclose(h.diagonal(), np.diag(full), rtol=1e-10)
    damping = np.abs(rng.normal(size=n * p)) + 0.1
    b = rng.normal(size=n * p)
    np.testing.assert_allclose(h.solve(damping, b), np.linalg.solve(full + np.diag(damping), b), rtol=1e-8, atol=1e-10)
    # the rows on a pair are A on frame t-1 and B on frame t
    a_rows = dense[const.shape[0] + 5 * n :][:3]
    np.testing.assert_allclose(a_rows[:, cols[0]], blocks[1][1][0])
    np.testing.assert_allclose(a_rows[:, cols[1]], blocks[1][2][0])


def test_contact_prior_keeps_planted_feet_still():
    """With noisy 2D, a strong contact prior makes the feet nearly still where the model says
    they are planted; without it they jitter with the noise."""
    model, truth, cam, mu, g = _walk(n=30, contact=True)
    kp = cam.project(truth) + np.random.default_rng(5).normal(size=truth.shape[:2] + (2,)) * 2.0
    term = JointProjectionTerm(cam, kp, np.arange(19))
    tracker = Tracker(model, options=TrackerOptions(components=None))
    online = tracker.track([term], len(truth), 30.0, mu0=mu, g0=g)
    feet = [tracker.skel.index(j) for j in ("l_ankle", "l_toe", "r_ankle", "r_toe")]

    def planted_speed(res):
        p = model.contact_probability(res.mu)
        planted = np.minimum(p[1:], p[:-1]) > 0.99
        v = np.linalg.norm(np.diff(res.joints3d[:, feet], axis=0), axis=-1) * 30.0
        return v[planted].mean()

    free = refine(tracker, [term], online, RefineOptions(sigma_contact_speed=None))
    # the toy's feet do move at "planted" phases: the gate must not release them here
    held = refine(tracker, [term], online, RefineOptions(sigma_contact_speed=0.01, contact_release=(1e3, 2e3)))
    assert planted_speed(held) < 0.3 * planted_speed(free)


def test_contact_gate_releases_feet_the_images_show_moving():
    """The gate is 1 for a foot point still in the image, 0 for one moving at walking-swing
    speed (3 m/s at the depth of the body), and 1 where the point is not observed."""
    model, truth, cam, mu, g = _walk(n=30, contact=True)
    tracker = Tracker(model, options=TrackerOptions(components=None))
    kp = cam.project(truth)
    la, ra = tracker.skel.index("l_ankle"), tracker.skel.index("r_ankle")
    kp[:, la] = kp[0, la]  # the left ankle still
    depth = cam.to_camera(truth[:, ra])[:, 2].mean()
    kp[:, ra] = kp[0, ra] + np.arange(30)[:, None] * [3.0 / 30.0 * cam.K[0, 0] / depth, 0.0]  # 3 m/s
    kp[:, tracker.skel.index("l_toe")] = np.nan
    term = JointProjectionTerm(cam, kp, np.arange(19))
    start = replace(tracker.track([term], 30, 30.0, mu0=mu, g0=g), joints3d=truth)  # depths: the true ones
    gate = contact_gate(tracker, [term], start, RefineOptions())
    inner = slice(5, -5)  # the quarter-second baseline is shortened at the ends
    assert np.all(gate[:, 0] == 1.0) and np.all(gate[inner, 2] == 0.0) and np.all(gate[:, 1] == 1.0)


@pytest.mark.parametrize("prior_rate, ratio", [(30.0, 1.0), (None, 4.0)])
def test_prior_weight_per_second_does_not_depend_on_the_frame_rate(prior_rate, ratio):
    """The same smooth motion at 30 and 120 frames/s: with ``prior_rate`` the priors' total
    energy is the same (per second); counted per frame it is four times larger at 120."""
    model = toy_model()
    tracker = Tracker(model, options=TrackerOptions(components=None))
    costs = []
    for fps in (30.0, 120.0):
        t = np.arange(round(2 * fps)) / fps
        mu = 0.1 + 0.9 * t + 0.05 * np.sin(2 * np.pi * t)
        g = np.zeros((len(t), 6))
        g[:, 1] = 1.0 + 0.02 * np.sin(4 * np.pi * t)
        g[:, 2] = 1.2 * t
        g[:, 4] = 0.1 * np.sin(2 * np.pi * t)
        alpha = np.tile([0.4, -0.2, 0.1], (len(t), 1))
        angles = model.pose(mu, alpha).pose + 0.03 * np.sin(2 * np.pi * t)[:, None]
        start = TrackResult(
            alpha,
            mu,
            g,
            angles,
            forward(model.skeleton, g[:, :3], g[:, 3:], angles),
            np.zeros(len(t)),
            np.zeros(len(t), int),
            model.skeleton,
            fps,
        )
        energy = sequence_energy(tracker, [], start, RefineOptions(prior_rate=prior_rate))
        r, _ = energy.fun(energy.s0, False)
        costs.append(float(r @ r))
    assert costs[1] / costs[0] == pytest.approx(ratio, rel=0.1)


def test_first_round_goes_without_the_residual_smoothness():
    """The continuation: round one without the residual's smoothness prior, round two with it."""
    model, truth, cam, _, _ = _walk(n=30, off_model=0.08, seed=1)
    term = JointProjectionTerm(cam, cam.project(truth), np.arange(19))
    tracker = Tracker(model, options=TrackerOptions(components=None))
    online = tracker.track([term], len(truth), 30.0)
    both = refine(tracker, [term], online, RefineOptions(noise_rounds=2))
    first = refine(tracker, [term], online, RefineOptions(noise_rounds=1, sigma_residual_accel=None))
    second = refine(tracker, [term], first, RefineOptions(noise_rounds=1))
    np.testing.assert_allclose(both.angles, second.angles, atol=1e-9)
    plain = refine(tracker, [term], online, RefineOptions(noise_rounds=2, loose_first_round=False))
    assert not np.allclose(plain.angles, both.angles, atol=1e-6)
