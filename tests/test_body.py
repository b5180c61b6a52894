"""The body's ellipsoids: sizes from the bones, placement derivatives, and ray hits."""

from __future__ import annotations

import numpy as np
import pytest

from eigenmotion.body import BodyVolume
from eigenmotion.cameras import Camera
from eigenmotion.kinematics import pose_body
from eigenmotion.retarget import canonical_skeleton
from eigenmotion.shape import with_offsets
from tests.test_tracking import toy_model

EPS = 1e-6


def _posed():
    model = toy_model()
    skel = model.skeleton
    mu = np.array([0.1, 0.4])
    g = np.array([[0.1, 1.0, 0.2, 0.3, 0.1, -0.05], [0.12, 1.01, 0.25, 0.35, 0.12, -0.04]])
    angles = model.pose(mu, np.array([0.3, -0.2, 0.1])).pose
    return skel, g, angles


def test_the_canonical_body_gets_every_part_sized_from_its_bones():
    skel = canonical_skeleton()
    vol = BodyVolume.from_skeleton(skel, stature=1.75)
    assert vol.n_parts == 15 and "head" in vol.names
    thigh = vol.radii[vol.names.index("l_thigh")]
    # half the 0.42 m thigh (with overlap) along the bone, 7 cm across
    np.testing.assert_allclose(thigh, [0.21 * 1.1, 0.07, 0.07])
    fat = BodyVolume.from_skeleton(skel, girth=1.3, stature=1.75)
    np.testing.assert_allclose(fat.radii[:, 1:], 1.3 * vol.radii[:, 1:])
    np.testing.assert_allclose(fat.radii[:, 0][:-1], vol.radii[:, 0][:-1])  # lengths follow the bones
    for axes in vol.axes:
        np.testing.assert_allclose(axes.T @ axes, np.eye(3), atol=1e-12)
    with pytest.raises(ValueError, match="girth"):
        BodyVolume.from_skeleton(skel, girth=0.0)


def test_placement_derivatives_match_finite_differences():
    skel, g, angles = _posed()
    vol = BodyVolume.from_skeleton(skel)
    body = pose_body(skel, g[:, :3], g[:, 3:], angles, with_jacobian=True, with_offsets=True)
    placed = vol.place(body)
    assert placed.d_centres is not None and placed.d_axes is not None
    x = np.concatenate([g, angles], axis=1)
    for k in range(x.shape[1]):
        xp, xm = x.copy(), x.copy()
        xp[:, k] += EPS
        xm[:, k] -= EPS
        p = vol.place(pose_body(skel, xp[:, :3], xp[:, 3:6], xp[:, 6:]))
        m = vol.place(pose_body(skel, xm[:, :3], xm[:, 3:6], xm[:, 6:]))
        np.testing.assert_allclose(placed.d_centres[..., k], (p.centres - m.centres) / (2 * EPS), atol=1e-7)
        np.testing.assert_allclose(placed.d_axes[..., k], (p.axes - m.axes) / (2 * EPS), atol=1e-7)
    for c in range(0, 3 * (skel.n_joints - 1), 5):  # offsets: the volume's placement, sizes held
        op, om = skel.offsets.copy(), skel.offsets.copy()
        op[1 + c // 3, c % 3] += EPS
        om[1 + c // 3, c % 3] -= EPS
        cp = vol.place(pose_body(with_offsets(skel, op), g[:, :3], g[:, 3:], angles)).centres
        cm = vol.place(pose_body(with_offsets(skel, om), g[:, :3], g[:, 3:], angles)).centres
        np.testing.assert_allclose(placed.d_centres[..., body.n_pose + c], (cp - cm) / (2 * EPS), atol=1e-7)


def test_rays_hit_the_nearest_surface_and_miss_beside_the_body():
    skel, g, angles = _posed()
    vol = BodyVolume.from_skeleton(skel)
    placed = vol.place(pose_body(skel, g[:, :3], g[:, 3:], angles))
    cam = Camera.look_at([4.0, 1.0, 0.2], [0.1, 1.0, 0.2], 600)
    rng = np.random.default_rng(2)
    pix = np.column_stack([rng.uniform(200, 440, 400), rng.uniform(60, 420, 400)])
    rays = np.linalg.solve(cam.K, np.column_stack([pix, np.ones(len(pix))]).T).T @ cam.R_cam_world
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    origin = np.broadcast_to(cam.center_world, rays.shape)
    depth, part = placed.ray_hits(np.stack([origin] * 2), np.stack([rays] * 2))
    assert (part >= 0).sum() > 20 and (part < 0).sum() > 20  # the sample sees body and background
    # brute force: march along each ray in 1 mm steps, test every ellipsoid's inside
    s = np.arange(2.5, 5.0, 0.001)
    pts = origin[0] + s[:, None, None] * rays[None]  # (S, n, 3)
    rel = pts[:, :, None, :] - placed.centres[0][None, None]
    y = np.einsum("kac,snka->snkc", placed.axes[0], rel) / vol.radii
    inside = (np.sum(y * y, -1) <= 1.0).any(-1)  # (S, n)
    first = np.where(inside.any(0), s[np.argmax(inside, axis=0)], np.inf)
    hit = np.isfinite(first)
    np.testing.assert_array_equal(np.isfinite(depth[0]), hit)
    np.testing.assert_allclose(depth[0][hit], first[hit], atol=0.0011)
