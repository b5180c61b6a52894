"""The optical-flow term: surface points of the body at t - 1 matched into frame t."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter

from eigenmotion.body import BodyVolume
from eigenmotion.kinematics import pose_body
from eigenmotion.tracking import JointProjectionTerm, Tracker, TrackerOptions, UsesEstimate
from eigenmotion.tracking.terms.flow import FlowTerm
from tests.test_silhouette import _camera, _walk
from tests.test_tracking import toy_model


def render_textured(cam, volume, skel, g, angles, seed=0):
    """Frames whose body texture is fixed in each ellipsoid's own coordinates, over a fixed
    textured background; and the masks."""
    vs, us = np.mgrid[0 : cam.height, 0 : cam.width]
    rays = cam.world_rays(np.column_stack([us.ravel() + 0.5, vs.ravel() + 0.5]))
    placed = volume.place(pose_body(skel, g[:, :3], g[:, 3:], angles))
    n = len(g)
    origins = np.broadcast_to(cam.center_world, (n, len(rays), 3))
    depth, part = placed.ray_hits(origins, np.broadcast_to(rays, (n,) + rays.shape))
    rng = np.random.default_rng(seed)
    back = gaussian_filter(rng.normal(size=(cam.height, cam.width)), 2.0) * 50 + 110
    frames = np.repeat(back[None], n, axis=0).reshape(n, -1)
    hit = np.isfinite(depth)
    pts = origins + np.where(hit, depth, 0.0)[..., None] * rays
    y = placed.sphere_coordinates(pts, np.maximum(part, 0))
    tex = 128 + 45 * np.sin(4 * y[..., 0] + 3 * part) * np.cos(3.5 * y[..., 1]) + 30 * np.sin(5 * y[..., 2] + part)
    frames[hit] = tex[hit]
    return frames.reshape(n, cam.height, cam.width), hit.reshape(n, cam.height, cam.width)


def _scene(n=12):
    model = toy_model()
    skel = model.skeleton
    mu, g, angles = _walk(model, n=n)
    cam = _camera(size=(320, 240), focal=420.0)
    vol = BodyVolume.from_skeleton(skel)
    frames, masks = render_textured(cam, vol, skel, g, angles)
    return model, skel, mu, g, angles, cam, vol, frames, masks


def test_matched_points_land_where_the_true_body_takes_them():
    _, skel, _, g, angles, cam, vol, frames, _ = _scene()
    term = FlowTerm(cam, frames, vol)
    assert isinstance(term, UsesEstimate) and not term.observed(np.arange(3)).any()
    t = np.arange(1, 12)
    previous = pose_body(skel, g[t - 1, :3], g[t - 1, 3:], angles[t - 1])
    corr = term.at_estimate(t, previous)
    assert corr.valid.sum(1).min() > 30  # matches kept in every frame
    r, _ = corr.residuals(t, pose_body(skel, g[t, :3], g[t, 3:], angles[t]))
    err = np.linalg.norm(r.reshape(len(t), -1, 2), axis=-1)[corr.valid] / np.sqrt(corr.weight)
    # measured: median 0.28 px, 90 % 1.06 px (Huber-weighted), against 2.52 px of image motion
    assert np.median(err) < 0.5 and np.percentile(err, 90) < 1.5
    # at the pose of t - 1 the points have not moved: the residuals are the image motion
    r_still, _ = corr.residuals(t, previous)
    still = np.linalg.norm(r_still.reshape(len(t), -1, 2), axis=-1)[corr.valid] / np.sqrt(corr.weight)
    assert np.median(still) > 3 * np.median(err)


def test_flow_residuals_match_finite_differences():
    _, skel, _, g, angles, cam, vol, frames, _ = _scene(n=4)
    t = np.arange(1, 4)
    corr = FlowTerm(cam, frames, vol, huber_px=None).at_estimate(
        t, pose_body(skel, g[t - 1, :3], g[t - 1, 3:], angles[t - 1])
    )
    x = np.concatenate([g[t] + 0.01, angles[t] + 0.02], axis=1)
    _, jac = corr.residuals(t, pose_body(skel, x[:, :3], x[:, 3:6], x[:, 6:], with_jacobian=True, with_offsets=True))
    assert jac is not None
    eps = 1e-6
    for k in range(0, x.shape[1], 2):
        xp, xm = x.copy(), x.copy()
        xp[:, k] += eps
        xm[:, k] -= eps
        rp, _ = corr.residuals(t, pose_body(skel, xp[:, :3], xp[:, 3:6], xp[:, 6:]))
        rm, _ = corr.residuals(t, pose_body(skel, xm[:, :3], xm[:, 3:6], xm[:, 6:]))
        np.testing.assert_allclose(jac[..., k], (rp - rm) / (2 * eps), atol=1e-5 * (1 + np.abs(jac).max()))


def test_flow_carries_the_online_window_through_hidden_limbs():
    """Knees, ankles, elbows and wrists hidden for a third of a second: the flow of the body's
    texture keeps the window on them. (The refinement, whose correspondences come from the
    window's estimate and keep its error, gains nothing: see the README.)"""
    n = 20
    model, skel, mu, g, angles, cam, vol, frames, _ = _scene(n=n)
    truth = pose_body(skel, g[:, :3], g[:, 3:], angles).positions
    kp = cam.project(truth) + np.random.default_rng(3).normal(size=(n, 19, 2)) * 2.0
    limbs = ("l_wrist", "r_wrist", "l_ankle", "r_ankle", "l_knee", "r_knee", "l_elbow", "r_elbow")
    kp[5:15, [skel.index(nm) for nm in limbs]] = np.nan
    joints = JointProjectionTerm(cam, kp, np.arange(19), weight=1 / 4)
    tr = Tracker(model, options=TrackerOptions(components=None))
    errs = {}
    for name, terms in (("joints", [joints]), ("joints+flow", [joints, FlowTerm(cam, frames, vol)])):
        res = tr.track(terms, n, 30.0, mu0=mu + 0.05, g0=g[0] + [0.05, 0, -0.05, 0.1, 0, 0])
        errs[name] = np.linalg.norm(res.joints3d - truth, axis=-1).mean()
    # measured: joints alone 33.2 mm, with the flow 24.6 mm
    assert errs["joints+flow"] < 0.85 * errs["joints"], errs
