"""Silhouettes: lines of sight, their distance from the body, and the silhouette term."""

from __future__ import annotations

import numpy as np
import pytest

from eigenmotion.body import BodyVolume
from eigenmotion.body.sight import line_distances
from eigenmotion.cameras import Camera
from eigenmotion.kinematics import pose_body
from eigenmotion.tracking import JointProjectionTerm, Tracker, TrackerOptions
from eigenmotion.tracking.terms.silhouette import SilhouetteTerm
from tests.test_tracking import toy_model

ALPHA = np.array([0.4, -0.2, 0.1])


def _camera(distorted=False, size=(160, 120), focal=150.0):
    cam = Camera.look_at([5.0, 1.0, 0.8], [0.0, 0.9, 0.8], focal, *size)
    if distorted:
        cam = Camera(cam.K, cam.R_cam_world, cam.t_cam_world, cam.width, cam.height, dist=[-0.2, 0.05, 0.001, -0.002])
    return cam


def _walk(model, n=30, fps=30.0):
    mu = 0.15 + np.arange(n) / fps
    g = np.zeros((n, 6))
    g[:, 1] = 1.0
    g[:, 2] = 0.2 + 1.1 * np.arange(n) / fps
    return mu, g, model.pose(mu, ALPHA).pose


def render_masks(cam, volume, skel, g, angles):
    """Masks by casting every pixel's line of sight at the body."""
    vs, us = np.mgrid[0 : cam.height, 0 : cam.width]
    rays = cam.world_rays(np.column_stack([us.ravel() + 0.5, vs.ravel() + 0.5]))
    placed = volume.place(pose_body(skel, g[:, :3], g[:, 3:], angles))
    n = len(g)
    depth, _ = placed.ray_hits(
        np.broadcast_to(cam.center_world, (n, len(rays), 3)), np.broadcast_to(rays, (n,) + rays.shape)
    )
    return np.isfinite(depth).reshape(n, cam.height, cam.width)


@pytest.mark.parametrize("distorted", [False, True])
def test_pixel_rays_project_back_to_their_pixels(distorted):
    cam = _camera(distorted)
    pix = np.random.default_rng(0).uniform([0, 0], [cam.width, cam.height], size=(50, 2))
    rays = cam.world_rays(pix)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0)
    np.testing.assert_allclose(cam.project(cam.center_world + 3.0 * rays), pix, atol=1e-6)


def test_line_distance_is_exact_for_spheres_and_an_upper_bound_for_ellipsoids():
    model = toy_model()
    skel = model.skeleton
    _, g, angles = _walk(model, n=1)
    vol = BodyVolume.from_skeleton(skel)
    placed = vol.place(pose_body(skel, g[:, :3], g[:, 3:], angles))
    rng = np.random.default_rng(1)
    origins = np.broadcast_to([5.0, 1.0, 0.8], (1, 200, 3))
    dirs = placed.centres[0, rng.integers(0, vol.n_parts, 200)] + rng.normal(size=(200, 3)) * 0.15 - origins[0]
    dirs = (dirs / np.linalg.norm(dirs, axis=1, keepdims=True))[None]
    d = line_distances(placed, origins, dirs)  # (1, 200, K)
    depth, _ = placed.ray_hits(origins, dirs)
    np.testing.assert_array_equal(d.min(-1) == 0.0, np.isfinite(depth))
    # brute force: the nearest surface point to each line, over a dense sample of each surface
    u = rng.normal(size=(4000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    surf = placed.centres[0][:, None] + np.einsum("kac,knc->kna", placed.axes[0], u[None] * vol.radii[:, None])
    rel = surf[None] - origins[0, :, None, None]  # (200, K, N, 3)
    along = np.einsum("lkna,la->lkn", rel, dirs[0])
    true = np.linalg.norm(rel - along[..., None] * dirs[0][:, None, None], axis=-1).min(-1)  # (200, K)
    miss = d[0] > 0
    assert np.all(d[0][miss] >= true[miss] - 2e-3)  # an upper bound (up to the sampling)
    assert np.median((d[0] - true)[miss]) < 0.02  # and a close one


def test_silhouette_residuals_match_finite_differences():
    model = toy_model()
    skel = model.skeleton
    _, g, angles = _walk(model, n=3)
    cam = _camera(distorted=True)
    vol = BodyVolume.from_skeleton(skel)
    masks = render_masks(cam, vol, skel, g, angles)
    term = SilhouetteTerm(cam, masks, vol, samples=80)
    # a pose off the masks: lines of sight miss, body points fall outside
    g2 = g + [0.03, -0.02, 0.05, 0.08, 0.02, -0.03]
    x = np.concatenate([g2, angles + 0.05], axis=1)
    body = pose_body(skel, x[:, :3], x[:, 3:6], x[:, 6:], with_jacobian=True)
    r, jac = term.residuals(np.arange(3), body)
    assert jac is not None and (r > 0).sum() > 20
    eps = 1e-6
    for k in range(0, x.shape[1], 3):
        xp, xm = x.copy(), x.copy()
        xp[:, k] += eps
        xm[:, k] -= eps
        rp, _ = term.residuals(np.arange(3), pose_body(skel, xp[:, :3], xp[:, 3:6], xp[:, 6:]))
        rm, _ = term.residuals(np.arange(3), pose_body(skel, xm[:, :3], xm[:, 3:6], xm[:, 6:]))
        num = (rp - rm) / (2 * eps)
        # the argmin part and the bilinear cell may switch within eps: compare where they do not
        smooth = np.abs(num - jac[..., k]) < 1e-3 * (1 + np.abs(num))
        assert smooth.mean() > 0.98, k
    r0, _ = term.residuals(np.arange(3), pose_body(skel, g[:, :3], g[:, 3:], angles))
    assert np.sqrt(np.mean(r0**2)) < 0.2 * np.sqrt(np.mean(r**2))  # the true pose nearly explains the masks


def test_bad_masks_are_clear_errors_and_empty_frames_unobserved():
    model = toy_model()
    cam = _camera()
    vol = BodyVolume.from_skeleton(model.skeleton)
    with pytest.raises(ValueError, match="160 x 120"):
        SilhouetteTerm(cam, np.zeros((2, 100, 100), bool), vol)
    with pytest.raises(ValueError, match="boolean"):
        SilhouetteTerm(cam, np.full((2, 120, 160), 0.5), vol)
    masks = np.zeros((3, 120, 160), bool)
    masks[1, 40:80, 60:90] = True
    masks[2] = True
    term = SilhouetteTerm(cam, masks, vol)
    obs = term.observed(np.arange(3))
    assert not obs[0].any() and obs[1].any() and not obs[2].any()


def test_silhouettes_help_where_few_noisy_joints_leave_the_pose_open():
    model = toy_model()
    skel = model.skeleton
    n = 20
    mu, g, angles = _walk(model, n=n)
    truth = pose_body(skel, g[:, :3], g[:, 3:], angles).positions
    cam = _camera(size=(200, 150), focal=190.0)
    vol = BodyVolume.from_skeleton(skel)
    masks = render_masks(cam, vol, skel, g, angles)
    few = np.array([skel.index(n) for n in ("pelvis", "head", "l_wrist", "r_wrist", "l_ankle", "r_ankle")])
    kp = cam.project(truth[:, few]) + np.random.default_rng(3).normal(size=(n, len(few), 2)) * 2.0
    joints = JointProjectionTerm(cam, kp, few, weight=1 / 9)
    sil = SilhouetteTerm(cam, masks, vol)
    tr = Tracker(model, options=TrackerOptions(components=None))
    errs = {}
    for name, terms in (("joints", [joints]), ("joints+silhouette", [joints, sil])):
        res = tr.track(terms, n, 30.0, mu0=mu + 0.05, g0=g[0] + [0.05, 0, -0.05, 0.1, 0, 0])
        errs[name] = np.linalg.norm(res.joints3d - truth, axis=-1).mean()
    # measured: joints alone 150 mm, with the silhouette 34 mm (the window)
    assert errs["joints+silhouette"] < 0.5 * errs["joints"], errs


def test_silhouettes_alone_start_and_track_a_walk():
    """No joints at all: the start search begins where the mask says the person is."""
    model = toy_model()
    skel = model.skeleton
    n = 20
    _, g, angles = _walk(model, n=n)
    truth = pose_body(skel, g[:, :3], g[:, 3:], angles).positions
    cam = _camera(size=(200, 150), focal=190.0)
    vol = BodyVolume.from_skeleton(skel)
    sil = SilhouetteTerm(cam, render_masks(cam, vol, skel, g, angles), vol)
    guess = sil.locate(skel, 0)
    assert guess is not None and np.linalg.norm(guess - g[0, :3]) < 0.3
    res = Tracker(model, options=TrackerOptions(components=None)).track([sil], n, 30.0)
    err = np.linalg.norm(res.joints3d - truth, axis=-1).mean()
    # measured: 17.7 mm, no restarts (refined: 18.4)
    assert err < 0.06, err


def test_the_compiled_silhouette_equals_its_reference():
    model = toy_model()
    skel = model.skeleton
    _, g, angles = _walk(model, n=3)
    cam = _camera()
    vol = BodyVolume.from_skeleton(skel)
    term = SilhouetteTerm(cam, render_masks(cam, vol, skel, g, angles), vol, samples=80)
    g2 = g + [0.03, -0.02, 0.05, 0.08, 0.02, -0.03]
    for with_jacobian in (True, False):
        body = pose_body(skel, g2[:, :3], g2[:, 3:], angles + 0.05, with_jacobian=with_jacobian, with_offsets=True)
        r1, j1 = term.residuals(np.arange(3), body)
        r2, j2 = term.residuals_reference(np.arange(3), body)
        np.testing.assert_allclose(r1, r2, atol=1e-9)
        assert (r1 > 0).sum() > 20
        if with_jacobian:
            np.testing.assert_allclose(j1, j2, atol=1e-7)
        else:
            assert j1 is None and j2 is None
