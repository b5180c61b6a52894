"""Body proportions: the prior, the stature, the offsets' derivatives, the bordered band solve,
and their estimation in the whole-sequence refinement."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest
import scipy.sparse as sp

from eigenmotion.kinematics import forward, forward_with_frames, offset_jacobian
from eigenmotion.retarget.canonical import canonical_skeleton
from eigenmotion.shape import BodyPrior, check_height, stature, stature_gradient, with_offsets
from eigenmotion.tracking import BodyFit, JointProjectionTerm, RefineOptions, Tracker, TrackerOptions
from eigenmotion.tracking.banded import FrameBlockJacobian, FrameLayout
from eigenmotion.tracking.refine import refine, sequence_energy
from tests.test_refine import _walk, assert_energy_jacobian


def _prior(seed=0, n=6) -> BodyPrior:
    """A prior from randomly perturbed template bodies of different heights."""
    rng = np.random.default_rng(seed)
    base = canonical_skeleton()
    skels = [
        with_offsets(base, base.offsets * rng.uniform(0.9, 1.1) * (1 + 0.03 * rng.normal(size=(19, 1))))
        for _ in range(n)
    ]
    return BodyPrior.from_skeletons(skels, [f"s{k}" for k in range(n)])


def test_stature_is_linear_in_the_lengths_and_ignores_offset_directions():
    skel = canonical_skeleton()
    h = stature(skel)
    assert 1.5 < h < 1.9
    # turning an offset (a direction is not a body property) keeps the stature
    off = skel.offsets.copy()
    off[2] = np.linalg.norm(off[2]) * np.array([0.0, -0.8, 0.6])
    assert stature(with_offsets(skel, off)) == pytest.approx(h)
    # scaling every bone scales the stature without its allowance
    assert stature(with_offsets(skel, skel.offsets * 1.1)) - 0.1 == pytest.approx(1.1 * (h - 0.1))


def test_prior_mean_skeleton_has_the_asked_height_and_round_trips(tmp_path):
    prior = _prior()
    for h in (1.5, 1.8):
        assert stature(prior.skeleton(h)) == pytest.approx(h)
    off = prior.offsets(1.7)
    grad = stature_gradient(off)
    d = np.random.default_rng(5).normal(size=off.shape) * 1e-6
    d[0] = 0
    assert stature(off + d) - stature(off - d) == pytest.approx(2 * np.sum(grad * d), rel=1e-5)
    loaded = BodyPrior.load(prior.save(tmp_path / "p.npz"))
    np.testing.assert_allclose(loaded.cov, prior.cov)
    assert loaded.subjects == prior.subjects
    w = prior.whitening()
    inv = np.linalg.inv(prior.cov)
    np.testing.assert_allclose(w.T @ w, inv, rtol=1e-6, atol=1e-8 * np.abs(inv).max())


def test_bad_heights_and_files_are_refused(tmp_path):
    for bad in (0.0, -1.0, np.nan, 5.0):
        with pytest.raises(ValueError, match="height"):
            check_height(bad)
    (tmp_path / "x.npz").write_bytes(b"not a file")
    with pytest.raises(ValueError, match="body prior"):
        BodyPrior.load(tmp_path / "x.npz")
    with pytest.raises(ValueError, match="two skeletons"):
        BodyPrior.from_skeletons([canonical_skeleton()])


def test_offset_jacobian_matches_finite_differences():
    skel = canonical_skeleton()
    rng = np.random.default_rng(1)
    g = rng.normal(size=(3, 6)) * 0.3
    angles = rng.normal(size=(3, skel.n_dofs)) * 0.3
    _, frames = forward_with_frames(skel, g[:, :3], g[:, 3:], angles)
    jac = offset_jacobian(skel, frames)
    num = np.zeros_like(jac)
    for k in range(3 * (skel.n_joints - 1)):
        d = np.zeros((skel.n_joints, 3))
        d[1 + k // 3, k % 3] = 1e-6
        plus = forward(with_offsets(skel, skel.offsets + d), g[:, :3], g[:, 3:], angles)
        minus = forward(with_offsets(skel, skel.offsets - d), g[:, :3], g[:, 3:], angles)
        num[..., k] = (plus - minus) / 2e-6
    np.testing.assert_allclose(jac, num, atol=1e-8)


def test_bordered_band_solve_matches_a_dense_solve():
    """Frame unknowns (a band) plus shared unknowns (the border): the Schur complement solve
    equals the dense one, for unknowns stored out of frame order."""
    rng = np.random.default_rng(2)
    n, p, s_ = 5, 3, 2
    n_state = n * p + s_
    perm = rng.permutation(n * p)
    frame_cols = perm.reshape(n, p)
    const = sp.csr_matrix(np.eye(n_state) * 0.5)  # e.g. priors on every unknown
    layout = FrameLayout(frame_cols, const, s_)
    frame_block = ("frame", rng.normal(size=(n, 4, p)), rng.normal(size=(n, 4, s_)))
    pair_block = (
        "pair",
        rng.normal(size=(n - 1, 2, p)),
        rng.normal(size=(n - 1, 2, p)),
        rng.normal(size=(n - 1, 2, s_)),
    )
    shared_block = ("shared", rng.normal(size=(3, s_)))
    jac = FrameBlockJacobian(layout, [frame_block, shared_block, pair_block])
    dense = jac.toarray()
    r = rng.normal(size=dense.shape[0])
    h, g = jac.normal_equations(r)
    np.testing.assert_allclose(g, dense.T @ r)
    np.testing.assert_allclose(h.diagonal(), np.diag(dense.T @ dense))
    damping = rng.random(n_state)
    x = h.solve(damping, g)
    np.testing.assert_allclose(x, np.linalg.solve(dense.T @ dense + np.diag(damping), g), rtol=1e-8)


@pytest.mark.parametrize("contact", [True, False])
def test_sequence_energy_with_the_body_matches_finite_differences(contact):
    model, truth, cam, mu, g = _walk(n=8, contact=contact)
    kp = cam.project(truth) + np.random.default_rng(2).normal(size=(8, 19, 2))
    term = JointProjectionTerm(cam, kp, np.arange(19))
    prior = _prior()
    tracker = Tracker(model, prior.skeleton(1.7), options=TrackerOptions(components=None))
    start = tracker.track([term], 8, 30.0, mu0=mu, g0=g)
    energy = sequence_energy(tracker, [term], start, RefineOptions(), body=BodyFit(prior, 1.75))
    n_shape = 3 * 18
    assert len(energy.s0) == 8 * (3 + 1 + 6 + model.skeleton.n_dofs) + n_shape
    num = assert_energy_jacobian(energy)
    assert np.abs(num[:, -n_shape:]).max() > 0  # the offsets do move the residuals


class _SeenFrames(JointProjectionTerm):
    """A 2D-joint term that remembers which frames each of its subsets was cut from."""

    cuts: ClassVar[list] = []

    def subset(self, frames):
        _SeenFrames.cuts.append(np.asarray(frames).copy())
        return super().subset(frames)


def test_a_long_sequence_has_its_body_estimated_from_frames_spread_over_the_whole_sequence():
    n = 50
    model, truth, cam, mu, g = _walk(n=n)
    term = _SeenFrames(cam, cam.project(truth), np.arange(19))
    prior = _prior()
    tracker = Tracker(model, prior.skeleton(1.7), options=TrackerOptions(components=None))
    start = tracker.track([term], n, 30.0, mu0=mu, g0=g)
    _SeenFrames.cuts = []
    options = RefineOptions(chunk_frames=20, chunk_overlap=6, noise_rounds=1)
    height = stature(model.skeleton)  # the walker's own
    out = refine(tracker, [term], start, options, body=BodyFit(prior, height))
    (cut,) = _SeenFrames.cuts  # one subset: the frames the body is estimated on
    assert len(cut) <= 20 and cut[0] == 0 and cut[-1] >= n - 3  # every third frame, first to last
    np.testing.assert_array_equal(np.diff(cut), 3)
    # then every frame is refined with that body, which is the result's
    assert out.skeleton is not tracker.skel and out.joints3d.shape == truth.shape
    assert stature(out.skeleton) == pytest.approx(height, abs=0.01)
    before = np.linalg.norm(start.joints3d - truth, axis=-1).mean()
    assert np.linalg.norm(out.joints3d - truth, axis=-1).mean() < before


def _tilted_camera(pitch_deg=-15.0, roll_deg=4.0, height=2.2):
    """A camera at ``height`` looking at the walk, pitched and rolled."""
    from scipy.spatial.transform import Rotation

    from eigenmotion.cameras import Camera

    base = Camera.look_at([6.0, height, 0.6], [0.0, height, 0.6], 600)
    turn = Rotation.from_euler("xz", [pitch_deg, roll_deg], degrees=True).as_matrix()
    r = turn @ base.R_cam_world  # rotate the camera about its own axes
    return Camera(base.K, r, -r @ base.center_world)


def test_ground_from_a_walking_body_gives_up_and_camera_height():
    from eigenmotion.shape.ground import camera_from_ground, ground_from_body

    _, truth, _, _, _ = _walk(n=40)
    truth = truth.copy()
    truth[..., 1] += 0.03 - truth[..., 1].min()  # the lowest toe point on the floor
    cam = _tilted_camera()
    up, h = ground_from_body(cam.to_camera(truth))
    true_up = cam.R_cam_world @ [0.0, 1.0, 0.0]
    assert np.degrees(np.arccos(np.clip(up @ true_up, -1, 1))) < 3.0
    assert h == pytest.approx(2.2, abs=0.06)
    est = camera_from_ground(cam, up, h)
    assert est.center_world[1] == pytest.approx(h)
    # the estimated camera sees the points where the true one does (same intrinsics, same rays)
    world = est.R_cam_world.T @ (cam.to_camera(truth[0]) - est.t_cam_world).T
    np.testing.assert_allclose(est.project(world.T), cam.project(truth[0]), atol=1e-6)


def test_tracking_with_intrinsics_only_estimates_the_pose_and_keeps_the_person_upright():
    from eigenmotion.cameras import Camera
    from eigenmotion.tracking.pipeline import track_observations

    model, truth, _, _, _ = _walk(n=30)
    truth = truth.copy()
    truth[..., 1] += 0.03 - truth[..., 1].min()
    cam = _tilted_camera()
    kp = cam.project(truth)
    intrinsics = Camera(cam.K, np.eye(3), np.zeros(3), cam.width, cam.height, posed=False)
    out = track_observations(
        model,
        lambda c: [JointProjectionTerm(c, kp, np.arange(19))],
        len(kp),
        30.0,
        intrinsics,
        estimate_pose=True,
        skeleton=model.skeleton,
        options=TrackerOptions(components=None),
    )
    assert out.camera_estimated and out.camera.posed
    assert out.camera.center_world[1] == pytest.approx(2.2, abs=0.15)
    err = np.linalg.norm(out.camera.to_camera(out.result.joints3d) - cam.to_camera(truth), axis=-1).mean()
    assert err < 0.05
    axis = out.result.joints3d[:, 12] - out.result.joints3d[:, 0]  # pelvis -> head, in the estimated world
    assert np.all(axis[:, 1] / np.linalg.norm(axis, axis=1) > 0.9)
    assert any("camera pose estimated" in n for n in out.notes)


def test_camera_files_without_a_pose_are_marked_as_intrinsics_only(tmp_path):
    import json

    from eigenmotion.io import read_camera

    k = [[800, 0, 320], [0, 800, 240], [0, 0, 1]]
    (tmp_path / "k.json").write_text(json.dumps({"K": k, "width": 640, "height": 480}))
    (tmp_path / "full.json").write_text(json.dumps({"K": k, "R": np.eye(3).tolist(), "t": [0, 0, 4]}))
    assert not read_camera(tmp_path / "k.json").posed
    assert read_camera(tmp_path / "full.json").posed


def test_a_fast_sequence_has_its_body_estimated_at_the_estimation_rate_then_every_frame_tracked():
    from eigenmotion.tracking.pipeline import estimation_step, track_observations

    assert estimation_step(120.0, 1000) == 4 and estimation_step(30.0, 1000) == 1 and estimation_step(60.0, 200) == 2
    assert estimation_step(120.0, 100) == 1  # too few frames at a lower rate
    n = 240
    model, truth, cam, _, _ = _walk(n=n, fps=120.0)
    kp = cam.project(truth)
    height = stature(model.skeleton)

    def make_terms(camera):
        return [JointProjectionTerm(camera, kp, np.arange(19))]

    out = track_observations(
        model, make_terms, n, 120.0, cam, body=BodyFit(_prior(), height), options=TrackerOptions(components=None)
    )
    assert out.body_estimated and any("every 4th frame" in note for note in out.notes)
    assert out.result.joints3d.shape == truth.shape and out.result.fps == 120.0
    assert stature(out.result.skeleton) == pytest.approx(height, abs=0.01)
    assert np.linalg.norm(out.result.joints3d - truth, axis=-1).mean() < 0.03
