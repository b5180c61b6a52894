"""The multi-view 2D joint term: the protocol and its capabilities, residuals equal to the
cameras' own terms stacked, Jacobians against finite differences through the window and the
refinement, the cues read off triangulated joints, and tracking a walk seen by 2 and 4 cameras."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from eigenmotion import data
from eigenmotion.cameras import Camera
from eigenmotion.evaluation.protocol import synthetic_sequence, virtual_camera
from eigenmotion.kinematics import forward, pose_body
from eigenmotion.pipelines import learn
from eigenmotion.shape import at_stature
from eigenmotion.tracking import (
    BodyFit,
    CompiledWindow,
    JointObservations,
    MultiViewJointTerm,
    ObservationTerm,
    RefineOptions,
    SeenByCameras,
    Tracker,
    TrackerOptions,
    cues,
    refine,
)
from eigenmotion.tracking.pipeline import track_calibrated
from eigenmotion.tracking.refine import sequence_energy
from tests.conftest import residual_jacobian_fd
from tests.test_refine import _walk, assert_energy_jacobian
from tests.test_shape import _prior
from tests.test_tracking import toy_model

ALPHA = np.array([0.4, -0.2, 0.1])


def _rig():
    """Three cameras around a walk along z at x = 0, one of them with lens distortion."""
    a = Camera.look_at([6, 1, 0.6], [0, 1, 0.6], 600)
    b = Camera.look_at([-4, 1.8, 4], [0, 1, 0.6], 700)
    c = Camera.look_at([3, 2.5, -4], [0, 1, 0.6], 650)
    c = Camera(c.K, c.R_cam_world, c.t_cam_world, c.width, c.height, dist=[-0.15, 0.05, 0.002, -0.001, 0.0])
    return (a, b, c)


def _observed(n=8, noise=1.0, seed=2, skeleton=None):
    """The toy walk (on ``skeleton``, default the model's) seen by the three cameras, with
    noise, confidences, a missing joint and a camera that misses the person in frame 4."""
    model, truth, _, mu, g = _walk(n=n)
    if skeleton is not None:
        truth = forward(skeleton, g[:, :3], g[:, 3:], model.pose(mu, ALPHA).pose)
    cams = _rig()
    rng = np.random.default_rng(seed)
    kp = np.stack([c.project(truth) for c in cams]) + rng.normal(size=(3, n, 19, 2)) * noise
    conf = rng.uniform(0.3, 1.0, size=kp.shape[:3])
    kp[0, 3, 5] = np.nan  # a missing joint
    kp[1, 4] = np.nan  # a camera that misses the person in a frame
    conf[1, 4] = 0.0
    return model, truth, cams, kp, conf, mu, g


def test_the_term_speaks_the_protocol_with_its_capabilities():
    _, _, cams, kp, conf, *_ = _observed()
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf)
    assert isinstance(term, ObservationTerm)
    assert isinstance(term, SeenByCameras) and term.cameras == cams
    assert isinstance(term, JointObservations)
    assert not isinstance(term, CompiledWindow)  # the general path
    assert term.n_frames == 8 and term.subset(np.array([1, 4])).n_frames == 2
    with pytest.raises(ValueError, match="keypoints must have shape"):
        MultiViewJointTerm(cams, kp[:2], np.arange(19))
    with pytest.raises(ValueError, match="confidence must have shape"):
        MultiViewJointTerm(cams, kp, np.arange(19), conf[:, :3])


@pytest.mark.parametrize("huber", [None, 3.0])
def test_residuals_are_the_cameras_own_terms_stacked(huber):
    model, _truth, cams, kp, conf, mu, g = _observed(noise=4.0)
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf, weight=1.0, huber_px=huber)
    frames = np.arange(2, 6)
    body = pose_body(model.skeleton, g[frames, :3], g[frames, 3:], model.pose(mu[frames], ALPHA).pose, True)
    r, j = term.residuals(frames, body)
    parts = [term.view(c).residuals(frames, body) for c in range(3)]
    np.testing.assert_allclose(r, np.concatenate([p[0] for p in parts], axis=1), atol=1e-12)
    np.testing.assert_allclose(j, np.concatenate([p[1] for p in parts], axis=1), atol=1e-12)
    np.testing.assert_array_equal(
        term.observed(frames), np.concatenate([term.view(c).observed(frames) for c in range(3)], axis=1)
    )
    assert not term.observed(frames)[2, 38 : 2 * 38].any()  # camera 1 sees nothing in frame 4
    # by default the cameras together weigh as one: weight 1 / C
    default = MultiViewJointTerm(cams, kp, np.arange(19), conf, huber_px=huber).residuals(frames, body)[0]
    np.testing.assert_allclose(default, r / np.sqrt(3), atol=1e-12)


def test_huber_loss_down_weights_far_residuals():
    model, _truth, cams, kp, _, mu, g = _observed(noise=0.0)
    kp[2, 1, 7] += [80.0, 0.0]  # one gross outlier
    frames = np.array([1])
    body = pose_body(model.skeleton, g[frames, :3], g[frames, 3:], model.pose(mu[frames], ALPHA).pose)
    plain = MultiViewJointTerm(cams, kp, np.arange(19), weight=1.0).residuals(frames, body)[0]
    robust = MultiViewJointTerm(cams, kp, np.arange(19), weight=1.0, huber_px=5.0).residuals(frames, body)[0]
    k = 2 * (2 * 19 + 7)
    model_err = np.linalg.norm(plain[0, k : k + 2])
    assert model_err > 70
    np.testing.assert_allclose(np.linalg.norm(robust[0, k : k + 2]), np.sqrt(5.0 * model_err), rtol=1e-9)
    small = np.abs(plain[0]) < 5.0 / np.sqrt(2)
    np.testing.assert_allclose(robust[0, small], plain[0, small])


def test_window_energy_with_the_term_matches_finite_differences():
    model, _, cams, kp, conf, mu, g = _observed()
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf)
    tracker = Tracker(model, options=TrackerOptions(components=None))
    frames = np.arange(3, 6)  # frame 4: one camera sees nothing
    energy = tracker.window_energy([term], frames, 30.0, mu[1:3], g[1:3], ALPHA)
    assert not energy.compiled
    s = energy.layout.pack(ALPHA + 0.05, mu[frames] + 0.01, g[frames] + 0.02)
    _, jac = energy(s, True)
    assert jac is not None
    num = residual_jacobian_fd(energy, s)
    np.testing.assert_allclose(jac, num, atol=1e-5 * np.abs(jac).max())


@pytest.mark.parametrize("with_body", [False, True])
def test_sequence_energy_with_the_term_matches_finite_differences(with_body):
    prior = _prior()
    model, _, cams, kp, conf, mu, g = _observed()
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf)
    skel = prior.skeleton(1.7) if with_body else model.skeleton
    tracker = Tracker(model, skel, options=TrackerOptions(components=None))
    start = tracker.track([term], 8, 30.0, mu0=mu, g0=g)
    body = BodyFit(prior, 1.75) if with_body else None
    num = assert_energy_jacobian(sequence_energy(tracker, [term], start, RefineOptions(), body=body))
    if with_body:
        assert np.abs(num[:, -3 * 18 :]).max() > 0  # the offsets move the projections


def test_the_cues_read_triangulated_joints():
    model, truth, cams, kp, conf, *_ = _observed(noise=0.0)
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf)
    tracks = term.tracks()
    assert tracks.shape == (8, 19, 3)
    ok = np.isfinite(tracks).all(-1)
    assert not ok[3, 5] or np.allclose(tracks[3, 5], truth[3, 5], atol=1e-6)  # seen by two cameras still
    np.testing.assert_allclose(tracks[ok], truth[ok], atol=1e-6)
    np.testing.assert_allclose(term.heights(), tracks[..., 1])
    np.testing.assert_array_equal(term.metres_per_unit(truth), np.ones((8, 19)))
    skel = model.skeleton
    hips = [skel.index("l_hip"), skel.index("r_hip")]
    np.testing.assert_allclose(term.locate(skel, 2), truth[2, hips].mean(0), atol=1e-6)
    np.testing.assert_allclose(cues.root_guess(skel, [term], 2), truth[2, hips].mean(0), atol=1e-6)
    # the feet's speed in m/s, straight from the world: the walk's 1.1 m/s in a planted-foot-free toy
    speed = cues.foot_speed(skel, [term], truth, 30.0)
    assert speed.shape == (8, 4) and np.nanmax(speed) > 0.5
    # one camera alone in a frame: the guess falls back to it, as one camera places the person
    alone = kp.copy()
    alone[1:, 6] = np.nan
    one = MultiViewJointTerm(cams, alone, np.arange(19))
    assert np.isnan(one.tracks()[6]).all()
    guess = one.locate(skel, 6)
    assert guess is not None and np.linalg.norm(guess - truth[6, 0]) < 0.5
    alone[:, 6] = np.nan
    assert MultiViewJointTerm(cams, alone, np.arange(19)).locate(skel, 6) is None


def test_leaving_a_camera_out():
    _, _, cams, kp, conf, *_ = _observed()
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf, huber_px=4.0)
    rest = term.without(1)
    assert rest.cameras == (cams[0], cams[2]) and rest.keypoints.shape[0] == 2
    np.testing.assert_array_equal(rest.confidence, conf[[0, 2]])
    assert rest.huber_px == 4.0 and rest.weight is None


# --------------------------------------------------------------------- a real walk, 2 and 4 cameras
@pytest.fixture(scope="module")
def small_walk_model():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, _ = learn([data.trial(n).path for n in ("07_01", "08_01", "02_01")], "walk")
    return model


def test_a_walk_seen_by_two_and_four_cameras_is_recovered_in_3d(small_walk_model):
    """CMU 07_02 (not in the model's training walks) at 30 fps, 1 px noise, the subject's own
    skeleton. Measured (mean 3D joint error): the side camera alone: window 25.9 mm, refined
    13.1 mm; 2 cameras (side and front): window 14.8; 4 cameras, camera 2 seeing nothing in
    frames 10-24 and camera 3 missing a tenth of the joints: window 11.1, refined 4.6 (4.7
    over the gap), no restart."""
    seq = synthetic_sequence(data.trial("07_02").path, every=4)
    truth = seq.truth
    cams = [virtual_camera(truth, v) for v in (90.0, 0.0, 225.0, 135.0)]
    rng = np.random.default_rng(0)
    kp = np.stack([c.project(truth) for c in cams]) + rng.normal(size=(4, *truth.shape[:2], 2))
    kp[1, 10:25] = np.nan
    kp[2][rng.random(truth.shape[:2]) < 0.1] = np.nan
    tracker = Tracker(small_walk_model, seq.truth_canonical.skeleton)

    def error(result, frames=slice(None)):
        return float(np.linalg.norm(result.joints3d[frames] - truth[frames], axis=-1).mean())

    two = MultiViewJointTerm((cams[0], cams[1]), kp[:2], np.arange(19))
    window2 = tracker.track([two], seq.n_frames, seq.fps)
    assert error(window2) < 0.020
    four = MultiViewJointTerm(tuple(cams), kp, np.arange(19))
    window4 = tracker.track([four], seq.n_frames, seq.fps)
    refined4 = refine(tracker, [four], window4)
    assert error(window4) < 0.018
    assert error(refined4) < 0.008
    assert error(refined4, slice(10, 25)) < 0.009
    assert not window4.reinitialised


def test_calibrated_cameras_give_the_persons_height():
    """The toy walk of a 1.85 m person seen by three cameras, the body estimated from a prior
    of 1.69 m people without the person's height: the cameras fix it. Measured: 1.848 m, 3.6 mm."""
    prior = _prior()
    model = toy_model()
    tall = at_stature(model.skeleton, 1.85)
    _, truth, cams, kp, conf, *_ = _observed(n=16, noise=0.5, skeleton=tall)
    term = MultiViewJointTerm(cams, kp, np.arange(19), conf)
    out = track_calibrated(model, [term], 16, 30.0, body=BodyFit(prior))
    assert abs(prior.mean_stature - 1.85) > 0.15
    assert out.body_estimated and not out.up_to_scale and out.camera is cams[0]
    assert abs(out.stature - 1.85) < 0.02, out.stature
    assert "from the cameras" in out.notes[0]
    assert np.linalg.norm(out.result.joints3d - truth, axis=-1).mean() < 0.012
